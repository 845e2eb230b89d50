// Runs the Khronos glTF-Validator (npm `gltf-validator`) on one .glb / .gltf file and prints one
// JSON line: {"errors":N,"warnings":N,"infos":N,"hints":N,"messages":[{code,severity,message,pointer}]}
// (severity: 0 error, 1 warning, 2 info, 3 hint). Exit status: 0 when it ran (the caller decides),
// 2 when the validator could not run (missing file, package not installed).
//
// Usage: node crates/export/tests/validate.mjs FILE
// The package lives in crates/export/tests/node_modules: `npm ci --no-audit --no-fund` in
// crates/export/tests installs it (pure JavaScript, no network at run time).
import { readFile } from 'node:fs/promises';
import { basename } from 'node:path';

const file = process.argv[2];
if (!file) {
  console.error('usage: node validate.mjs FILE');
  process.exit(2);
}
let validator;
try {
  validator = await import('gltf-validator');
} catch (e) {
  console.error(`gltf-validator is not installed (run npm ci in crates/export/tests): ${e.message}`);
  process.exit(2);
}
let bytes;
try {
  bytes = await readFile(file);
} catch (e) {
  console.error(`cannot read ${file}: ${e.message}`);
  process.exit(2);
}
const report = await (validator.default ?? validator).validateBytes(new Uint8Array(bytes), {
  uri: basename(file),
  maxIssues: 0,
});
const i = report.issues;
console.log(JSON.stringify({
  errors: i.numErrors,
  warnings: i.numWarnings,
  infos: i.numInfos,
  hints: i.numHints,
  messages: i.messages.map(({ code, severity, message, pointer }) => ({ code, severity, message, pointer })),
}));
