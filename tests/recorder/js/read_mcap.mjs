#!/usr/bin/env node
// Reads H2R recordings with the reference MCAP TypeScript libraries (@mcap/core, @mcap/nodejs,
// @mcap/support) and decodes every message with the OMG IDL schema stored in the file
// (@foxglove/omgidl-parser + @foxglove/omgidl-serialization): no code of ours on the read path.
//
// Usage: node read_mcap.mjs [--expect EXPECT.json] [--show] FILE...
//
// For each file it checks, with CRC validation on:
//   * the summary CRC (McapIndexedReader.Initialize) and every chunk CRC (readMessages);
//   * the data section CRC stored in Data End, recomputed over the file's bytes;
//   * a linear pass with McapStreamReader (chunk CRCs again) sees the same messages as the
//     indexed reader (which only reaches messages in chunks) and as the Statistics record;
//   * every message decodes from its channel's schema (encoding "omgidl", message encoding "cdr").
// and prints one JSON line: {"file", "messages", "channels": {topic: count}, "decode_errors"}.
// --expect EXPECT.json: {"topics": {topic: [partial decoded message, ...]}} — the first messages
// of each topic (in log-time order) must match these values field by field (objects may omit
// fields; typed arrays compare as arrays; 64-bit integers compare by decimal value).
//   "expect_decode_failure": [topic, ...] names topics whose every message must FAIL to decode
//   (a known decoder gap, see tests/recorder/js/README.md); their failures are then not errors.
// --show: also prints the first decoded message of each topic to stderr.
// Exits non-zero on any error (any decode error unless expected as above).
import { open } from "node:fs/promises";
import { readFileSync } from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";
import { crc32Init, crc32Update, crc32Final } from "@foxglove/crc";

const textDecoder = new TextDecoder();

function toPlain(value) {
  if (typeof value === "bigint") return value.toString();
  if (ArrayBuffer.isView(value)) return Array.from(value, toPlain);
  if (Array.isArray(value)) return value.map(toPlain);
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) out[k] = toPlain(v);
    return out;
  }
  return value;
}

// Returns a list of mismatch descriptions between expected (partial) and actual (plain).
function compare(expected, actual, path, out) {
  if (Array.isArray(expected)) {
    if (!Array.isArray(actual)) return out.push(`${path}: expected an array, got ${JSON.stringify(actual)}`);
    if (expected.length !== actual.length) {
      return out.push(`${path}: expected ${expected.length} elements, got ${actual.length}`);
    }
    expected.forEach((e, i) => compare(e, actual[i], `${path}[${i}]`, out));
  } else if (expected !== null && typeof expected === "object") {
    if (actual === null || typeof actual !== "object") {
      return out.push(`${path}: expected an object, got ${JSON.stringify(actual)}`);
    }
    for (const [k, v] of Object.entries(expected)) compare(v, actual[k], `${path}.${k}`, out);
  } else if (typeof expected === "number" && typeof actual === "number") {
    const tol = 1e-9 * Math.max(1, Math.abs(expected));
    if (!(Math.abs(expected - actual) <= tol)) out.push(`${path}: expected ${expected}, got ${actual}`);
  } else if (String(expected) !== String(actual)) {
    out.push(`${path}: expected ${JSON.stringify(expected)}, got ${JSON.stringify(actual)}`);
  }
}

// Walks the data section record by record and recomputes the CRC stored in Data End.
async function checkDataSectionCrc(handle, size) {
  const magicLength = 8n;
  let pos = magicLength;
  const header = Buffer.alloc(9);
  while (pos + 9n <= size) {
    await handle.read(header, 0, 9, Number(pos));
    const opcode = header[0];
    const length = header.readBigUInt64LE(1);
    if (opcode === 0x0f) {
      const crcBytes = Buffer.alloc(4);
      await handle.read(crcBytes, 0, 4, Number(pos + 9n));
      const stored = crcBytes.readUInt32LE(0);
      if (stored === 0) return { checked: false };
      let crc = crc32Init();
      const block = Buffer.alloc(1 << 20);
      for (let at = 0n; at < pos; ) {
        const n = Number(pos - at < BigInt(block.length) ? pos - at : BigInt(block.length));
        const { bytesRead } = await handle.read(block, 0, n, Number(at));
        if (bytesRead !== n) throw new Error(`short read at ${at}`);
        crc = crc32Update(crc, block.subarray(0, n));
        at += BigInt(n);
      }
      const computed = crc32Final(crc);
      if (computed !== stored) {
        throw new Error(`data section CRC ${computed} does not match Data End's ${stored}`);
      }
      return { checked: true };
    }
    pos += 9n + length;
  }
  throw new Error("no Data End record found in the data section");
}

function makeDecoders(schemasById, channelsById) {
  const decoders = new Map();
  for (const [id, channel] of channelsById) {
    const schema = schemasById.get(channel.schemaId);
    if (!schema) throw new Error(`channel ${channel.topic} has no schema`);
    if (schema.encoding !== "omgidl") throw new Error(`schema ${schema.name}: encoding ${schema.encoding}, expected omgidl`);
    if (channel.messageEncoding !== "cdr") throw new Error(`channel ${channel.topic}: message encoding ${channel.messageEncoding}, expected cdr`);
    const definitions = parseIDL(textDecoder.decode(schema.data));
    decoders.set(id, new MessageReader(schema.name, definitions));
  }
  return decoders;
}

async function readFile(file, expect, show, decompressHandlers) {
  const handle = await open(file, "r");
  try {
    const readable = new FileHandleReadable(handle);
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const size = await readable.size();
    const dataCrc = await checkDataSectionCrc(handle, size);
    const decoders = makeDecoders(reader.schemasById, reader.channelsById);

    // Pass 1, linear: McapStreamReader over the whole file (chunk CRCs checked), decoding every
    // message. Messages outside chunks are only reachable this way.
    const errors = [];
    const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    stream.append(readFileSync(file));
    const streamChannels = new Map();
    const linear = [];
    for (let record; (record = stream.nextRecord()); ) {
      if (record.type === "Channel") streamChannels.set(record.id, record);
      if (record.type === "Message") linear.push(record);
    }
    if (!stream.done()) errors.push("McapStreamReader: file ended before the footer");

    const channels = {};
    const decoded = {};
    let decodeErrors = 0;
    const failedByTopic = {};
    const firstDecodeError = {};
    const decodeErrorDetails = [];
    const expectedFailures = new Set(expect?.expect_decode_failure ?? []);
    const decodeAll = (messages) => {
      for (const message of messages) {
        const topic = reader.channelsById.get(message.channelId)?.topic;
        if (topic === undefined) {
          errors.push(`message on channel ${message.channelId}, which the summary lacks`);
          continue;
        }
        channels[topic] = (channels[topic] ?? 0) + 1;
        try {
          const value = decoders.get(message.channelId).readMessage(message.data);
          (decoded[topic] ??= []);
          if (decoded[topic].length < 8) decoded[topic].push(toPlain(value));
        } catch (err) {
          decodeErrors += 1;
          failedByTopic[topic] = (failedByTopic[topic] ?? 0) + 1;
          if (!expectedFailures.has(topic) && decodeErrorDetails.length < 10) {
            decodeErrorDetails.push(`${topic} message ${channels[topic]}: ${err.message}`);
          }
          if (!(topic in firstDecodeError)) firstDecodeError[topic] = err.message;
        }
      }
    };
    // Decode in log-time order (stable: file order among equal times).
    decodeAll([...linear].sort((a, b) => (a.logTime < b.logTime ? -1 : a.logTime > b.logTime ? 1 : 0)));
    const messages = linear.length;

    // Pass 2, indexed: McapIndexedReader through the chunk indexes (chunk CRCs checked) must see
    // the same messages (only messages in chunks can be indexed).
    if (reader.chunkIndexes.length > 0) {
      let indexed = 0;
      let last = 0n;
      for await (const message of reader.readMessages({ validateCrcs: true })) {
        indexed += 1;
        if (message.logTime < last && errors.length < 10) {
          errors.push(`McapIndexedReader message ${indexed} is out of log-time order`);
        }
        last = message.logTime;
      }
      if (indexed !== messages) {
        errors.push(`McapIndexedReader saw ${indexed} messages, McapStreamReader ${messages}`);
      }
    }
    const stats = reader.statistics;
    if (stats && stats.messageCount !== BigInt(messages)) {
      errors.push(`Statistics say ${stats.messageCount} messages, read ${messages}`);
    }

    if (show) {
      for (const [topic, values] of Object.entries(decoded)) {
        process.stderr.write(`${topic}: ${JSON.stringify(values[0])}\n`);
      }
    }
    // Topics the caller expects the decoder to reject (a known decoder gap): every message of
    // them must fail to decode, and those failures are not errors.
    let unexpectedDecodeErrors = decodeErrors;
    for (const topic of expectedFailures) {
      const failed = failedByTopic[topic] ?? 0;
      if (failed !== (channels[topic] ?? 0) || failed === 0) {
        errors.push(`${topic}: expected every message to fail to decode, ${failed} of ${channels[topic] ?? 0} did`);
      }
      unexpectedDecodeErrors -= failed;
    }
    if (unexpectedDecodeErrors > 0) errors.push(...decodeErrorDetails);
    if (expect) {
      for (const [topic, wanted] of Object.entries(expect.topics ?? {})) {
        if (expectedFailures.has(topic)) continue;
        const got = decoded[topic] ?? [];
        if (got.length < wanted.length) {
          errors.push(`${topic}: expected ${wanted.length} messages to check, decoded ${got.length}`);
          continue;
        }
        const mismatches = [];
        wanted.forEach((w, i) => compare(w, got[i], `${topic}[${i}]`, mismatches));
        errors.push(...mismatches.slice(0, 20));
      }
    }
    return {
      result: {
        file, messages, channels, decode_errors: decodeErrors,
        ...(decodeErrors > 0 ? { first_decode_error: firstDecodeError } : {}),
        data_crc_checked: dataCrc.checked, summary_crc_checked: reader.footer.summaryCrc !== 0,
      },
      errors,
    };
  } finally {
    await handle.close();
  }
}

async function main() {
  const args = process.argv.slice(2);
  let expect;
  let show = false;
  const files = [];
  for (let i = 0; i < args.length; ++i) {
    if (args[i] === "--expect") expect = JSON.parse(readFileSync(args[++i], "utf8"));
    else if (args[i] === "--show") show = true;
    else files.push(args[i]);
  }
  if (files.length === 0) {
    process.stderr.write("usage: node read_mcap.mjs [--expect EXPECT.json] [--show] FILE...\n");
    process.exit(2);
  }
  const decompressHandlers = await loadDecompressHandlers();
  let failed = false;
  for (const file of files) {
    try {
      const { result, errors } = await readFile(file, expect, show, decompressHandlers);
      if (errors.length > 0) {
        failed = true;
        result.errors = errors;
      }
      process.stdout.write(JSON.stringify(result) + "\n");
    } catch (err) {
      failed = true;
      process.stdout.write(JSON.stringify({ file, error: String(err?.message ?? err) }) + "\n");
    }
  }
  process.exit(failed ? 1 : 0);
}

await main();
