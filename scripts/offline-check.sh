#!/usr/bin/env bash
# Serves the built dist/ on 127.0.0.1 and runs scripts/offline-check.cjs against it: the viewer
# must start again from the service worker's cache with the server stopped and the network
# off; and a browser without WebAssembly SIMD must be told so. Run after
# `trunk build --release` (scripts/screenshot.sh builds it).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
[ -f dist/index.html ] || { echo "dist/index.html is missing: build the site first (scripts/screenshot.sh)" >&2; exit 1; }
mkdir -p target/screenshots
serve_dist target/screenshots/offline-http.log
trap 'kill "$SERVER" 2>/dev/null || true' EXIT
NODE_PATH="$PWD/target/tools/node_modules" timeout 600 node scripts/offline-check.cjs \
    "$URL" target/screenshots/viewer-offline.png "$SERVER"
