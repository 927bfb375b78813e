// Copyright 2026 rotor_crack_monitor developers
// SPDX-License-Identifier: Apache-2.0
//
// Subscribe to a live Foxglove WebSocket server with @foxglove/ws-protocol's FoxgloveClient (the
// app's client) and decode the messages with @foxglove/rosmsg + @foxglove/rosmsg2-serialization
// from the advertised ros2msg schemas. Prints one JSON document on stdout once N messages of
// every topic arrived: {serverInfo, channels: {topic: channel}, messages: {topic: [decoded]}}.
//
//   node ws_client.mjs URL SUBPROTOCOL N TIMEOUT_S TOPIC...
//
// The subprotocol is given because foxglove-sdk servers speak "foxglove.sdk.v1" while this
// client's SUPPORTED_SUBPROTOCOL is "foxglove.websocket.v1"; the messages are the same.

import wsProtocol from "@foxglove/ws-protocol";   // CommonJS: no named ESM exports
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, subprotocol, nText, timeoutText, ...topics] = process.argv.slice(2);
const n = Number(nText);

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

const client = new FoxgloveClient({ ws: new WebSocket(url, [subprotocol]) });
const channels = {};
const bySubscription = new Map();
const messages = Object.fromEntries(topics.map((t) => [t, []]));
let serverInfo = null;

const timer = setTimeout(() => {
  const counts = Object.fromEntries(topics.map((t) => [t, messages[t].length]));
  process.stderr.write(`timeout: advertised ${JSON.stringify(Object.keys(channels))}, ` +
                       `received ${JSON.stringify(counts)}\n`);
  process.exit(3);
}, Number(timeoutText) * 1000);

client.on("error", (err) => {
  process.stderr.write(`client error: ${err}\n`);
});
client.on("serverInfo", (info) => {
  serverInfo = info;
});
client.on("advertise", (advertised) => {
  for (const channel of advertised) {
    if (!topics.includes(channel.topic) || channels[channel.topic]) {
      continue;
    }
    if (channel.encoding !== "cdr" || channel.schemaEncoding !== "ros2msg") {
      throw new Error(`${channel.topic}: ${channel.encoding}/${channel.schemaEncoding}`);
    }
    channels[channel.topic] = channel;
    const reader = new MessageReader(parse(channel.schema, { ros2: true }));
    // foxglove-sdk advertises a channel slightly before it can be subscribed (see
    // test_bridge.py); the app subscribes later than that, so wait a moment here too.
    setTimeout(() => {
      bySubscription.set(client.subscribe(channel.id), { topic: channel.topic, reader });
    }, 300);
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const sub = bySubscription.get(subscriptionId);
  if (!sub || messages[sub.topic].length >= n) {
    return;
  }
  const message = sub.reader.readMessage(data);
  messages[sub.topic].push({ logTime: timestamp.toString(),
                             trailingBytes: data.byteLength - sub.reader.lastReadByteLength(),
                             message: plain(message) });
  if (topics.every((t) => messages[t].length >= n)) {
    clearTimeout(timer);
    process.stdout.write(JSON.stringify({ serverInfo, channels, messages }));
    client.close();
    process.exit(0);
  }
});
