// Copyright 2026 rotor_crack_monitor developers
// SPDX-License-Identifier: Apache-2.0
//
// Read an .mcap file the way the Foxglove app does: @mcap/core's indexed reader (with
// @mcap/support's decompression handlers), the ros2msg schemas parsed by @foxglove/rosmsg and
// every CDR message decoded by @foxglove/rosmsg2-serialization. Prints one JSON document on
// stdout: {profile, library, channels: [...], messages: [{topic, schemaName, logTime,
// trailingBytes, message}]} with typed arrays as arrays and bigints as decimal strings;
// trailingBytes = bytes after the decoded message (Fast CDR pads to 4: 0..3 is padding).
//
//   node read_bag.mjs FILE.mcap

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

function plain(value) {
  if (typeof value === "bigint") {
    return value.toString();
  }
  if (ArrayBuffer.isView(value)) {
    return Array.from(value, plain);
  }
  if (Array.isArray(value)) {
    return value.map(plain);
  }
  if (value !== null && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, plain(v)]));
  }
  return value;
}

const path = process.argv[2];
const handle = await open(path, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const buffer = new Uint8Array(Number(size));
    const { bytesRead } = await handle.read(buffer, 0, Number(size), Number(offset));
    if (bytesRead !== Number(size)) {
      throw new Error(`short read at ${offset}: ${bytesRead} of ${size} bytes`);
    }
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: await loadDecompressHandlers(),
});
const readers = new Map();
const channels = [];
for (const channel of reader.channelsById.values()) {
  const schema = reader.schemasById.get(channel.schemaId);
  if (schema.encoding !== "ros2msg" || channel.messageEncoding !== "cdr") {
    throw new Error(`${channel.topic}: ${schema.encoding}/${channel.messageEncoding}, not ros2msg/cdr`);
  }
  const text = new TextDecoder().decode(schema.data);
  readers.set(channel.id, new MessageReader(parse(text, { ros2: true })));
  channels.push({ id: channel.id, topic: channel.topic, schemaName: schema.name,
                  metadata: Object.fromEntries(channel.metadata) });
}
const messages = [];
for await (const record of reader.readMessages()) {
  const channel = reader.channelsById.get(record.channelId);
  const msgReader = readers.get(record.channelId);
  const message = msgReader.readMessage(record.data);
  messages.push({
    topic: channel.topic,
    schemaName: reader.schemasById.get(channel.schemaId).name,
    logTime: record.logTime.toString(),
    trailingBytes: record.data.byteLength - msgReader.lastReadByteLength(),
    message: plain(message),
  });
}
await handle.close();
const stats = reader.statistics;
process.stdout.write(JSON.stringify({
  profile: reader.header.profile,
  library: reader.header.library,
  messageCount: stats ? stats.messageCount.toString() : null,
  channels,
  messages,
}));
