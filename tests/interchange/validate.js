// Validates glTF files with Khronos' glTF-Validator; prints one JSON line per file and exits 1 when any
// file has errors. Usage: node validate.js FILE.gltf|FILE.glb ...
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function check(file) {
  const data = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(data, {
    uri: file,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, d) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(d)));
      }),
  });
  const issues = report.issues;
  const messages = issues.messages.filter((m) => m.severity <= 1).map((m) => `${m.code} ${m.pointer || ''}: ${m.message}`);
  console.log(JSON.stringify({file, errors: issues.numErrors, warnings: issues.numWarnings, messages}));
  return issues.numErrors;
}

(async () => {
  let errors = 0;
  for (const f of process.argv.slice(2)) {
    try {
      errors += await check(f);
    } catch (e) {
      console.log(JSON.stringify({file: f, errors: 1, messages: [String(e)]}));
      errors += 1;
    }
  }
  process.exit(errors > 0 ? 1 : 0);
})();
