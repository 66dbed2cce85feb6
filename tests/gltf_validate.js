// Validate glTF files with the Khronos validator; print one JSON report per file.
// usage: node gltf_validate.js FILE... (gltf-validator found through NODE_PATH)
const fs = require("fs");
const validator = require("gltf-validator");

async function main() {
  const reports = [];
  for (const file of process.argv.slice(2)) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      maxIssues: 100,
      externalResourceFunction: () => Promise.reject(new Error("no external resources")),
    });
    reports.push({ file, issues: report.issues });
  }
  process.stdout.write(JSON.stringify(reports));
}

main().catch((err) => {
  process.stderr.write(String(err) + "\n");
  process.exit(1);
});
