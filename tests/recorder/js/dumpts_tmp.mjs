import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers } from "@mcap/support";
const decompressHandlers = await loadDecompressHandlers();
const fh = await open(process.argv[2], "r");
const r = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(fh), decompressHandlers });
const out = [];
for await (const m of r.readMessages()) {
  out.push(`${r.channelsById.get(m.channelId).topic} ${m.logTime} ${m.publishTime} ${m.data.length}`);
}
console.log(out.join("\n"));
await fh.close();
