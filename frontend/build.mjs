// Copy the static files next to the compiled scripts: dist/ is what the API serves.
import { cpSync } from "node:fs";

cpSync("public", "dist", { recursive: true });
