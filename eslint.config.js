// ESLint (flat config) over the browser GUI's ES modules, web/js/, served to the browser as they
// are (no bundler): `make lint` runs `npx eslint web/js`.
import js from "@eslint/js";
import globals from "globals";

export default [
  { ignores: ["web/vendor/", "node_modules/", ".venv/", "build/"] },
  js.configs.recommended,
  {
    files: ["web/js/**/*.js"],
    languageOptions: { ecmaVersion: "latest", sourceType: "module", globals: globals.browser },
  },
  {
    files: ["web/tools/**/*.mjs", "eslint.config.js"],
    languageOptions: { ecmaVersion: "latest", sourceType: "module", globals: globals.node },
  },
];
