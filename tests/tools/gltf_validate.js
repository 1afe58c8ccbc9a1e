// The Khronos glTF validator (npm `gltf-validator`) on one file: prints its summary as one
// JSON line ({"errors", "warnings", "infos", "hints", "messages": [the first errors]}) and
// exits 1 when it reports an error. Usage: node gltf_validate.js FILE.glb
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator
  .validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  })
  .then((report) => {
    const i = report.issues;
    const errors = i.messages.filter((m) => m.severity === 0).slice(0, 10);
    console.log(JSON.stringify({ errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos,
      hints: i.numHints, messages: errors }));
    process.exit(i.numErrors > 0 ? 1 : 0);
  })
  .catch((e) => {
    console.error(`${file}: ${e}`);
    process.exit(2);
  });
