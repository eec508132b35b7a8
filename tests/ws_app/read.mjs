// A reader of a live Foxglove WebSocket view through a client we did not write: Foxglove's own
// FoxgloveClient from @foxglove/ws-protocol, on the `ws` package's WebSocket.
//
//   node read.mjs ws://127.0.0.1:PORT [--count N] [--seconds S] [--topic T ...]
//
// It subscribes to every advertised channel (or only to the --topic ones) and prints one JSON
// line per event on stdout:
//   {"event":"serverInfo","name":…,"capabilities":[…],"subprotocol":…}
//   {"event":"advertise","id":…,"topic":…,"encoding":…,"schemaName":…,"schemaEncoding":…,
//    "schema":…}                      (schema exactly as the server sent it)
//   {"event":"message","topic":…,"receiveTime":<ns, an exact integer>,"data":"<base64>"}
//   {"event":"unadvertise","id":…}   {"event":"status","level":…,"message":…}
//   {"event":"error","message":…}    (the client could not parse something; it goes on)
//   {"event":"end","reason":"count"|"timeout"|"closed","counts":{topic: n}}
// It ends by itself once every subscribed channel (and every --topic named) has N messages, or
// after S seconds, or when the server closes the connection: exit 0 with the "end" line. If it
// cannot connect at all: one line on stderr, exit 1.

import wsProtocol from "@foxglove/ws-protocol"; // CommonJS for node: no named exports
import { WebSocket } from "ws";

const { FoxgloveClient } = wsProtocol;

function usage(why) {
  process.stderr.write(
    `read.mjs: ${why}; usage: node read.mjs ws://HOST:PORT [--count N] [--seconds S] ` +
      `[--topic T ...]\n`,
  );
  process.exit(2);
}

function parseArgs(argv) {
  const args = { url: undefined, count: 1, seconds: 10, topics: [] };
  for (let i = 0; i < argv.length; i++) {
    const arg = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) usage(`${arg} needs a value`);
      return argv[++i];
    };
    if (arg === "--count") args.count = Number(value());
    else if (arg === "--seconds") args.seconds = Number(value());
    else if (arg === "--topic") args.topics.push(value());
    else if (arg.startsWith("--")) usage(`unknown option ${arg}`);
    else if (args.url === undefined) args.url = arg;
    else usage(`unexpected argument ${arg}`);
  }
  if (args.url === undefined) usage("no URL");
  if (!Number.isInteger(args.count) || args.count < 0) usage("--count must be an integer >= 0");
  if (!(args.seconds > 0 && args.seconds <= 3600)) usage("--seconds must be in (0, 3600]");
  return args;
}

const args = parseArgs(process.argv.slice(2));
const wanted = new Set(args.topics); // empty: every channel
const counts = {}; // topic -> messages received, for every subscribed channel
const waiting = new Map(); // channel id -> topic, subscribed and still advertised
const topicBySubscription = new Map();
const subscribedChannels = new Set();
let opened = false;
let finished = false;

function emit(line) {
  process.stdout.write(line + "\n");
}

function finish(reason) {
  if (finished) return;
  if (!opened) cannotConnect(`no connection in ${args.seconds} s`);
  finished = true;
  clearTimeout(timer);
  emit(JSON.stringify({ event: "end", reason, counts }));
  // a closing handshake (the server logs a reset otherwise), but not waited for more than 1 s
  const exit = () => process.stdout.write("", () => process.exit(0));
  setTimeout(exit, 1000);
  if (ws.readyState === WebSocket.OPEN) {
    ws.once("close", exit);
    ws.close(1000, "done");
  } else {
    exit();
  }
}

function cannotConnect(why) {
  finished = true;
  process.stderr.write(`read.mjs: cannot connect to ${args.url}: ${why}\n`);
  process.exit(1);
}

function done() {
  if (waiting.size === 0) return false; // nothing subscribed yet
  for (const topic of wanted) if (!(topic in counts)) return false;
  for (const topic of waiting.values()) if (counts[topic] < args.count) return false;
  return true;
}

// FoxgloveClient.SUPPORTED_SUBPROTOCOL is "foxglove.websocket.v1" in @foxglove/ws-protocol 0.8.0;
// foxglove-sdk's server (0.30) accepts only "foxglove.sdk.v1", the same protocol under its newer
// name, and answers 400 to a handshake without it. Offer both: the server picks one.
const SDK_SUBPROTOCOL = "foxglove.sdk.v1";
const subprotocols = [FoxgloveClient.SUPPORTED_SUBPROTOCOL];
if (!subprotocols.includes(SDK_SUBPROTOCOL)) subprotocols.push(SDK_SUBPROTOCOL);
const ws = new WebSocket(args.url, subprotocols);
const client = new FoxgloveClient({ ws });
const timer = setTimeout(() => finish("timeout"), args.seconds * 1000);

client.on("open", () => {
  opened = true;
});

client.on("error", (error) => {
  if (finished) return;
  const message = error?.message ?? String(error);
  if (!opened) cannotConnect(message);
  emit(JSON.stringify({ event: "error", message }));
});

client.on("close", (event) => {
  if (finished) return;
  if (!opened) cannotConnect(`closed (${event?.code ?? "?"})`);
  finish("closed");
});

client.on("serverInfo", (info) => {
  emit(
    JSON.stringify({
      event: "serverInfo",
      name: info.name,
      capabilities: info.capabilities,
      subprotocol: ws.protocol,
    }),
  );
});

client.on("status", (status) => {
  emit(JSON.stringify({ event: "status", level: status.level, message: status.message }));
});

client.on("advertise", (channels) => {
  for (const channel of channels) {
    emit(
      JSON.stringify({
        event: "advertise",
        id: channel.id,
        topic: channel.topic,
        encoding: channel.encoding,
        schemaName: channel.schemaName,
        schemaEncoding: channel.schemaEncoding ?? null,
        schema: channel.schema,
      }),
    );
    if (subscribedChannels.has(channel.id)) continue;
    if (wanted.size > 0 && !wanted.has(channel.topic)) continue;
    subscribedChannels.add(channel.id);
    topicBySubscription.set(client.subscribe(channel.id), channel.topic);
    waiting.set(channel.id, channel.topic);
    counts[channel.topic] ??= 0;
  }
  if (done()) finish("count");
});

client.on("unadvertise", (ids) => {
  for (const id of ids) {
    emit(JSON.stringify({ event: "unadvertise", id }));
    waiting.delete(id);
  }
  if (done()) finish("count");
});

client.on("message", ({ subscriptionId, timestamp, data }) => {
  if (finished) return;
  const topic = topicBySubscription.get(subscriptionId);
  if (topic === undefined) return; // not ours: ignore, as a client should
  const bytes = Buffer.from(data.buffer, data.byteOffset, data.byteLength);
  // the receive time is a uint64 of nanoseconds: written as an exact JSON integer
  emit(
    `{"event":"message","topic":${JSON.stringify(topic)},` +
      `"receiveTime":${timestamp.toString()},"data":"${bytes.toString("base64")}"}`,
  );
  counts[topic] += 1;
  if (done()) finish("count");
});
