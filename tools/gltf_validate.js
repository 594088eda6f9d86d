// The Khronos glTF validator on one file: prints its report as JSON on stdout.
// Usage: node tools/gltf_validate.js FILE.glb   (the validator from `make node-tools`, in .node/)
const path = require("path");
const fs = require("fs");
const root = process.env.HEADFORGE_NODE_DIR || path.join(__dirname, "..", ".node");
const validator = require(path.join(root, "node_modules", "gltf-validator"));
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, { maxIssues: 1000, uri: path.basename(file) })
  .then((report) => process.stdout.write(JSON.stringify(report) + "\n"))
  .catch((err) => { process.stderr.write(String(err) + "\n"); process.exit(1); });
