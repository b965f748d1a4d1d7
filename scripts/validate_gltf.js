// Validate a glTF/GLB file with the Khronos glTF-Validator (npm package gltf-validator).
//   node scripts/validate_gltf.js FILE.glb      (NODE_PATH pointing at its node_modules)
// Prints the validator's issue counts and messages; exit status 1 when it reports errors.
const fs = require("fs");
const validator = require("gltf-validator");
const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), { maxIssues: 50 })
  .then((r) => {
    const i = r.issues;
    console.log(`${file}: errors=${i.numErrors} warnings=${i.numWarnings} infos=${i.numInfos} hints=${i.numHints}`);
    for (const m of i.messages) console.log(`  ${m.severity} ${m.code} ${m.pointer || ""} ${m.message}`);
    process.exit(i.numErrors > 0 ? 1 : 0);
  })
  .catch((e) => { console.error(`${file}: validator failed: ${e}`); process.exit(2); });
