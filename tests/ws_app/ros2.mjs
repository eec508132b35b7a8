// Reads ROS 2 messages the way the Foxglove app does (its mcap-support parseChannel for
// schema encoding "ros2msg", message encoding "cdr"): the schema text parsed by
// @foxglove/rosmsg with {ros2: true}, each message read by @foxglove/rosmsg2-serialization's
// MessageReader. Input on stdin, one JSON line per message: {"schema": name, "text": schema
// text (first time only), "data": base64 CDR}. Output, one JSON line per message: the decoded
// message (64-bit integers as numbers; typed arrays as arrays, or {length, sum} past 4096),
// or {"error": reason}.
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import readline from "node:readline";

const readers = new Map();
const plain = (_key, value) => {
  if (typeof value === "bigint") return Number(value);
  if (ArrayBuffer.isView(value)) {
    if (value.length > 4096) {
      let sum = 0;
      for (const v of value) sum += Number(v);
      return { length: value.length, sum };
    }
    return Array.from(value, Number);
  }
  return value;
};

const lines = readline.createInterface({ input: process.stdin });
for await (const line of lines) {
  if (!line) continue;
  const item = JSON.parse(line);
  try {
    if (item.text !== undefined) {
      readers.set(item.schema, new MessageReader(parse(item.text, { ros2: true })));
    }
    const reader = readers.get(item.schema);
    if (!reader) throw new Error(`no schema ${item.schema}`);
    const message = reader.readMessage(Buffer.from(item.data, "base64"));
    process.stdout.write(JSON.stringify(message, plain) + "\n");
  } catch (err) {
    process.stdout.write(JSON.stringify({ error: String(err) }) + "\n");
  }
}
