// Generates src/protocol.gen.ts from the one definition of the messages,
// envpaint/server/protocol.schema.json (materials: envpaint/schema/project.schema.json, by its
// $id, read from disk). Besides the types: PROTOCOL_VERSION (x-protocol-version) and, from each
// client message's x- annotations, PRECOMPUTING (the requests that may be answered by confirm).
// `--check` fails if the file is out of date.
import { readFileSync, writeFileSync } from "node:fs";
import { compile } from "json-schema-to-typescript";

const schemaPath = new URL("../../envpaint/server/protocol.schema.json", import.meta.url);
const projectPath = new URL("../../envpaint/schema/project.schema.json", import.meta.url);
const outPath = new URL("../src/protocol.gen.ts", import.meta.url);
const schema = JSON.parse(readFileSync(schemaPath, "utf8"));
const project = JSON.parse(readFileSync(projectPath, "utf8"));
// A material's fields are checked per type by the project schema's allOf (if type is ... then
// ...), which TypeScript types cannot express: the page sees { type, [field]: unknown }.
project.$defs.material.additionalProperties = true;
const banner = "// Generated from envpaint/server/protocol.schema.json by scripts/gen-protocol.mjs.\n// Do not edit: run `npm run gen:protocol`.";
const local = {
  order: 1,
  canRead: (file) => file.url.startsWith(project.$id),
  read: () => JSON.stringify(project),
};
const types = await compile(schema, "EnvpaintProtocol", {
  bannerComment: banner,
  additionalProperties: false,
  unreachableDefinitions: true,
  style: { singleQuote: false },
  $refOptions: { resolve: { envpaint: local, http: false, file: false } },
});

const defs = schema.$defs;
const clients = defs.ClientMessage.oneOf.map((r) => defs[r.$ref.split("/").pop()]);
const kinds = (pred) => clients.filter(pred).map((d) => d.properties.type.const);
const constants = [
  "",
  "/** The protocol version (x-protocol-version) that hello and welcome carry. */",
  `export const PROTOCOL_VERSION = ${JSON.stringify(schema["x-protocol-version"])};`,
  "",
  "/** Requests that may precompute (x-precomputes): the server may answer them with confirm. */",
  `export const PRECOMPUTING: readonly string[] = ${JSON.stringify(kinds((d) => d["x-precomputes"]))};`,
  "",
].join("\n");
const ts = types + constants;

if (process.argv.includes("--check")) {
  let current = "";
  try { current = readFileSync(outPath, "utf8"); } catch { /* missing */ }
  if (current !== ts) {
    console.error("src/protocol.gen.ts is out of date: run `npm run gen:protocol`");
    process.exit(1);
  }
} else {
  writeFileSync(outPath, ts);
}
