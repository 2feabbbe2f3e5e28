// Validate glTF / GLB files with the Khronos glTF validator.
// Usage: node validate.mjs FILE...   Prints one JSON report per file (an array),
// exits 0 when no file has an error, 1 when one has, 2 on a usage or read failure.
import { readFile } from "node:fs/promises";
import { basename } from "node:path";
import validator from "gltf-validator";

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node validate.mjs FILE...");
  process.exit(2);
}
const reports = [];
for (const file of files) {
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(file));
  } catch (err) {
    console.error(`${file}: ${err.message}`);
    process.exit(2);
  }
  const report = await validator.validateBytes(bytes, { uri: basename(file), maxIssues: 200 });
  reports.push(report);
}
console.log(JSON.stringify(reports, null, 1));
process.exit(reports.some((r) => r.issues.numErrors > 0) ? 1 : 0);
