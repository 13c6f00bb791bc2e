// Validates a .glb with the Khronos glTF validator (npm gltf-validator, the official validator
// compiled to JavaScript): prints every message and exits 1 when there is an error or a
// warning (infos and hints are printed, not failures). Usage: node gltf_validate.js FILE.glb
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");
const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator
  .validateBytes(bytes, { uri: path.basename(file), maxIssues: 1000 })
  .then((report) => {
    const issues = report.issues;
    for (const m of issues.messages)
      console.log(`${["error", "warning", "info", "hint"][m.severity]} ${m.code} ${m.pointer || ""}: ${m.message}`);
    console.log(`gltf-validator ${report.validatorVersion}: ${file}: ${issues.numErrors} errors, ` +
                `${issues.numWarnings} warnings, ${issues.numInfos} infos, ${issues.numHints} hints; ` +
                `extensions used: ${(report.info.extensionsUsed || []).join(", ") || "none"}`);
    process.exit(issues.numErrors || issues.numWarnings ? 1 : 0);
  })
  .catch((e) => {
    console.error(`gltf-validator: ${file}: ${e}`);
    process.exit(1);
  });
