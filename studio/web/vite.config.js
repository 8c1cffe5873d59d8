import { defineConfig } from 'vite';
import react from '@vitejs/plugin-react';

// The page is served by `matgraph serve` from dist/; relative asset paths keep it independent of the URL.
export default defineConfig({
  plugins: [react()],
  base: './',
  build: { outDir: 'dist', emptyOutDir: true, chunkSizeWarningLimit: 1024 },
});
