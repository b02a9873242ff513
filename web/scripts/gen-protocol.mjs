// Generates src/protocol.gen.ts from the one definition of the messages,
// envpaint/server/protocol.schema.json. `--check` fails if the file is out of date.
import { readFileSync, writeFileSync } from "node:fs";
import { compile } from "json-schema-to-typescript";

const schemaPath = new URL("../../envpaint/server/protocol.schema.json", import.meta.url);
const outPath = new URL("../src/protocol.gen.ts", import.meta.url);
const schema = JSON.parse(readFileSync(schemaPath, "utf8"));
const banner = "// Generated from envpaint/server/protocol.schema.json by scripts/gen-protocol.mjs.\n// Do not edit: run `npm run gen:protocol`.";
const ts = await compile(schema, "EnvpaintProtocol", {
  bannerComment: banner,
  additionalProperties: false,
  unreachableDefinitions: true,
  style: { singleQuote: false },
});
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
