// Copyright 2026 rotor_crack_monitor developers
// SPDX-License-Identifier: Apache-2.0
//
// Run one TypeScript user script of the layout on given input events, as the app does: the
// source transpiled by the TypeScript compiler (type-only imports elided), its default export
// called once per event, in order. A message's `data` arrives as a Float64Array, as
// @foxglove/rosmsg2-serialization decodes a float64[]. Prints JSON on stdout: [output, ...].
//
//   node run_script.mjs SPEC.json WORKDIR
//
// SPEC.json: {source: sourceCode, events: [{topic, message}]}

import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { pathToFileURL } from "node:url";

import ts from "typescript";

const [specPath, workDir] = process.argv.slice(2);
const spec = JSON.parse(readFileSync(specPath, "utf8"));
const js = ts.transpileModule(spec.source, {
  compilerOptions: { target: ts.ScriptTarget.ES2022, module: ts.ModuleKind.ESNext },
}).outputText;
mkdirSync(workDir, { recursive: true });
const file = join(workDir, "script.mjs");
writeFileSync(file, js);
const script = (await import(pathToFileURL(file).href)).default;
const outputs = spec.events.map((event) => {
  const message = { ...event.message, data: Float64Array.from(event.message.data) };
  return script({ topic: event.topic, receiveTime: { sec: 0, nsec: 0 }, message });
});
process.stdout.write(JSON.stringify(outputs));
