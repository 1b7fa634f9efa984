#!/usr/bin/env bash
# Builds the viewer's static site (trunk build --release, offline), serves dist/ on 127.0.0.1,
# takes headless Chromium screenshots of it in landscape (1280x800) and portrait (800x1280),
# and fails unless each shows a fused map (scripts/map_pixels.py says what counts and why).
# The PNGs stay in target/screenshots/; with --docs the landscape one is also copied to
# docs/screenshot.png for the README.
#
#   bash scripts/screenshot.sh [--docs] [--no-build]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh

DOCS=0
BUILD=1
for arg in "$@"; do
    case "$arg" in
        --docs) DOCS=1 ;;
        --no-build) BUILD=0 ;;
        *) echo "usage: $0 [--docs] [--no-build]" >&2; exit 2 ;;
    esac
done
# Virtual time lets the page run this long (loading wasm, then fusing the sample drill a
# slice per frame) without waiting for it in real time.
BUDGET_MS="${SCREENSHOT_BUDGET_MS:-30000}"
OUT="target/screenshots"
mkdir -p "$OUT"

say() { printf '\033[1m[screenshot]\033[0m %s\n' "$*"; }

if [ "$BUILD" = 1 ]; then
    say "trunk build --release"
    trunk build --release
fi
[ -f dist/index.html ] || { echo "dist/index.html is missing: run without --no-build" >&2; exit 1; }

serve_dist "$OUT/http.log"
PROFILE="$(mktemp -d)"
trap 'kill "$SERVER" 2>/dev/null || true; rm -rf "$PROFILE"' EXIT
say "serving dist/ at $URL"

shoot() {
    local name="$1" size="$2"
    rm -rf "$PROFILE"/*
    # Virtual time runs ahead of the clock; the timeout stops a browser that hangs regardless.
    timeout 300 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --user-data-dir="$PROFILE" --window-size="$size" --hide-scrollbars \
        --virtual-time-budget="$BUDGET_MS" --screenshot="$OUT/$name.png" "$URL" 2>"$OUT/$name.chromium.log" || {
        cat "$OUT/$name.chromium.log" >&2
        return 1
    }
    python3 scripts/map_pixels.py "$OUT/$name.png"
}

shoot viewer-landscape 1280,800
shoot viewer-portrait 800,1280
if [ "$DOCS" = 1 ]; then
    cp "$OUT/viewer-landscape.png" docs/screenshot.png
    say "copied to docs/screenshot.png"
fi
say "screenshots in $OUT/"
