#!/usr/bin/env node
// A Foxglove WebSocket client (npm @foxglove/ws-protocol, the protocol's reference client) against
// `h2r bridge`: lists the channels, subscribes to the given topics for a while and counts what
// arrives, and publishes a Reminder (JSON, as Foxglove's Publish panel does).
//
// Usage: node bridge_client.mjs URL [--subscribe TOPIC]... [--seconds S] [--all]
//                                   [--reminder EPISODE_ID TEXT]
//   --all: subscribe to every channel (the benchmark's watcher), printing nothing per message.
// Prints one JSON line: {"channels": [{topic, schemaName, encoding}], "received": {topic:
// {"messages", "per_second", "bytes"}}, "reminder_sent": bool, "status": [...]} and exits 0, or
// non-zero when it cannot connect or the server reports an error.
import WebSocket from "ws";
import protocol from "@foxglove/ws-protocol";

const { FoxgloveClient } = protocol;

const args = process.argv.slice(2);
const url = args.shift();
let seconds = 2;
const topics = [];
let all = false;
let reminder = null;
while (args.length > 0) {
  const a = args.shift();
  if (a === "--subscribe") topics.push(args.shift());
  else if (a === "--seconds") seconds = Number(args.shift());
  else if (a === "--all") all = true;
  else if (a === "--reminder") reminder = { episode_id: args.shift(), text: args.shift() };
  else {
    console.error(`unknown argument ${a}`);
    process.exit(2);
  }
}

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const channels = new Map();
const bySubscription = new Map();
const received = {};
const status = [];
let errors = 0;
let started = false;

function finish(code) {
  const out = {};
  for (const [topic, r] of Object.entries(received)) {
    const span = r.messages > 1 ? Number(r.last - r.first) / 1e9 : 0;
    out[topic] = { messages: r.messages, bytes: r.bytes,
                   per_second: span > 0 ? (r.messages - 1) / span : 0 };
  }
  console.log(JSON.stringify({
    channels: [...channels.values()].map((c) => ({ topic: c.topic, schemaName: c.schemaName,
                                                   encoding: c.encoding })),
    received: out, reminder_sent: reminder !== null && started, status,
  }));
  client.close();
  process.exit(code);
}

client.on("error", (e) => { console.error(`error: ${e?.message ?? e}`); finish(1); });
client.on("status", (s) => { status.push(s); if (s.level >= 2) errors += 1; });
client.on("advertise", (list) => {
  for (const c of list) channels.set(c.id, c);
  if (started) return;
  started = true;
  for (const c of channels.values()) {
    if (all || topics.includes(c.topic)) {
      bySubscription.set(client.subscribe(c.id), c.topic);
      received[c.topic] = { messages: 0, bytes: 0, first: 0n, last: 0n };
    }
  }
  for (const t of topics) {
    if (![...channels.values()].some((c) => c.topic === t)) {
      console.error(`no channel ${t}`);
      finish(1);
    }
  }
  if (reminder) {
    const id = client.advertise({ topic: "h2r/Reminder", encoding: "json", schemaName: "h2r::Reminder" });
    // Give the server the advertisement before the message (both go in order on one socket).
    client.sendMessage(id, new TextEncoder().encode(JSON.stringify(reminder)));
  }
  setTimeout(() => finish(errors === 0 ? 0 : 1), seconds * 1000);
});
client.on("message", ({ subscriptionId, data }) => {
  const topic = bySubscription.get(subscriptionId);
  const r = received[topic];
  if (!r) return;
  const now = process.hrtime.bigint();
  if (r.messages === 0) r.first = now;
  r.last = now;
  r.messages += 1;
  r.bytes += data.byteLength;
});
// Stopped from outside (the benchmark's watcher): report what arrived.
process.on("SIGTERM", () => finish(errors === 0 ? 0 : 1));
setTimeout(() => { if (!started) { console.error("no advertise from the server in 15 s"); finish(1); } }, 15000);
