#!/usr/bin/env bash
# Rebuild the replay viewer bundle that aerotow ships as package data (users need no npm):
# three.js (pinned in package-lock.json) + OrbitControls + viewer.js -> one minified IIFE.
set -euo pipefail
cd "$(dirname "$0")"
npm ci --no-audit --no-fund
out=../src/aerotow/report/assets
mkdir -p "$out"
npx esbuild viewer.js --bundle --minify --format=iife --target=es2020 --legal-comments=none \
  --outfile="$out/replay.min.js"
cp node_modules/three/LICENSE "$out/three.LICENSE"
echo "three $(node -p 'JSON.parse(require("fs").readFileSync("node_modules/three/package.json")).version') -> $out/replay.min.js ($(wc -c < "$out/replay.min.js") bytes)"
