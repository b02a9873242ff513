import { resolve } from "node:path";
import { defineConfig } from "vite";

// Two pages: the designer, and the PRT harness the consistency test drives.
export default defineConfig({
  base: "./",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    rollupOptions: {
      input: {
        main: resolve(__dirname, "index.html"),
        prt: resolve(__dirname, "harness/prt.html"),
      },
    },
  },
});
