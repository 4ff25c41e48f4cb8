// Built once by `./cranio setup` into dist/, which craniod serves; nothing is fetched at run time.
export default {
  root: '.',
  build: { outDir: 'dist', emptyOutDir: true, chunkSizeWarningLimit: 1200 },
};
