#!/usr/bin/env node
// Checks interfaces/foxglove.idl against Foxglove's own schemas (npm @foxglove/schemas, whose
// OMG IDL generator writes the IDL Foxglove publishes): every type the file declares must exist
// there with the same fields, in the same order, of the same types (sequence or array alike),
// and every enum with the same enumerators and values. Annotations are not compared (the file
// is @final throughout and leaves out @default; see its header).
//
// Usage: node check_foxglove_idl.mjs [FOXGLOVE_IDL]   (default: the repository's)
// Prints one line per type and a summary; exits non-zero on any difference.
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { parseIDL } from "@foxglove/omgidl-parser";
import schemas from "@foxglove/schemas/internal.js";
import omgidl from "@foxglove/schemas/dist/internal/generateOmgIdl.js";

const { foxgloveMessageSchemas, foxgloveEnumSchemas } = schemas;
const { generateOmgIdl } = omgidl;
const path = process.argv[2] ??
  fileURLToPath(new URL("../../../interfaces/foxglove.idl", import.meta.url));

// Foxglove's IDL: every schema and enum, includes dropped, in one text.
const theirsText = [...Object.values(foxgloveEnumSchemas), ...Object.values(foxgloveMessageSchemas)]
  .map((s) => generateOmgIdl(s).replace(/^#include .*$/gm, ""))
  .join("\n");
const byName = (defs) => new Map(defs.map((d) => [d.name, d]));
const theirs = byName(parseIDL(theirsText));
const ours = byName(parseIDL(readFileSync(path, "utf8")));

const shape = (f) => ({
  name: f.name,
  type: f.type,
  isComplex: Boolean(f.isComplex),
  isArray: Boolean(f.isArray),
  arrayLength: f.arrayLength ?? null,
  arrayUpperBound: f.arrayUpperBound ?? null,
  value: f.isConstant ? f.value : undefined,
});

let bad = 0;
for (const [name, def] of ours) {
  const want = theirs.get(name);
  if (!want) {
    console.log(`MISSING ${name}: not one of Foxglove's schemas`);
    ++bad;
    continue;
  }
  if (def.aggregatedKind !== want.aggregatedKind) {
    console.log(`DIFFERS ${name}: a ${def.aggregatedKind}, Foxglove's is a ${want.aggregatedKind}`);
    ++bad;
    continue;
  }
  const a = JSON.stringify(def.definitions.map(shape));
  const b = JSON.stringify(want.definitions.map(shape));
  if (a !== b) {
    console.log(`DIFFERS ${name}:\n  ours   ${a}\n  theirs ${b}`);
    ++bad;
  } else {
    console.log(`same    ${name} (${def.definitions.length} ${def.aggregatedKind === "enum" ? "enumerators" : "fields"})`);
  }
}
for (const needed of ["foxglove::CompressedImage", "foxglove::SceneUpdate"]) {
  if (!ours.has(needed)) {
    console.log(`MISSING ${needed} in ${path}`);
    ++bad;
  }
}
console.log(`foxglove idl: ${ours.size} types, ${ours.size - bad} as Foxglove defines them, ${bad} not`);
process.exit(bad === 0 ? 0 : 1);
