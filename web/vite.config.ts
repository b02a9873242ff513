import { resolve } from "node:path";
import { defineConfig } from "vite";

// Two pages: the designer, and the PRT harness the consistency test drives.
export default defineConfig({
  base: "./",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1024, // three.js alone is ~600 kB; the page is served locally
    rollupOptions: {
      input: {
        main: resolve(import.meta.dirname, "index.html"),
        prt: resolve(import.meta.dirname, "harness/prt.html"),
      },
    },
  },
});
