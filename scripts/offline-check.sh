#!/usr/bin/env bash
# Serves the built dist/ on 127.0.0.1 and runs scripts/offline-check.cjs against it: the viewer
# must start again from the service worker's cache with the server stopped and the network
# off. Run after
# `trunk build --release` (scripts/screenshot.sh builds it).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
[ -f dist/index.html ] || { echo "dist/index.html is missing: build the site first (scripts/screenshot.sh)" >&2; exit 1; }
mkdir -p target/screenshots
PORT="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
python3 -m http.server "$PORT" --bind 127.0.0.1 --directory dist >target/screenshots/offline-http.log 2>&1 &
SERVER=$!
trap 'kill "$SERVER" 2>/dev/null || true' EXIT
for i in $(seq 100); do
    python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$PORT/')" 2>/dev/null && break
    [ "$i" -lt 100 ] || { echo "the local web server did not answer on port $PORT" >&2; exit 1; }
    sleep 0.1
done
NODE_PATH="$PWD/target/tools/node_modules" timeout 600 node scripts/offline-check.cjs \
    "http://127.0.0.1:$PORT/" target/screenshots/viewer-offline.png "$SERVER"
