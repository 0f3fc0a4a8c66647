// Copies the browser files of the npm packages the GUI uses into web/vendor/ (run by `npm ci`).
import { copyFileSync, mkdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
const vendor = join(root, "web", "vendor");
const FILES = [
  ["node_modules/uplot/dist/uPlot.esm.js", "uPlot.esm.js"],
  ["node_modules/uplot/dist/uPlot.min.css", "uPlot.min.css"],
  ["node_modules/uplot/LICENSE", "uPlot.LICENSE"],
];

mkdirSync(vendor, { recursive: true });
for (const [from, to] of FILES) copyFileSync(join(root, from), join(vendor, to));
console.log(`vendored ${FILES.length} files into web/vendor/`);
