// The dashboard bundle: dist/ is what the API serves at /.
import { defineConfig } from "vitest/config";

export default defineConfig({
  esbuild: { jsx: "automatic", jsxImportSource: "preact" },
  build: { outDir: "dist", emptyOutDir: true, chunkSizeWarningLimit: 1000 },
  test: { include: ["tests/**/*.test.ts"], environment: "node" },
});
