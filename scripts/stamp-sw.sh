#!/usr/bin/env bash
# Trunk post_build hook (Trunk.toml): stamps the service worker in the staging folder with the
# release's cache name (crate version + the first 12 hex digits of a SHA-256 over the built
# files) and the list of files to keep offline.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${TRUNK_STAGING_DIR:?run by trunk as a post_build hook}"
version="$(sed -n 's/^version *= *"\(.*\)"/\1/p' "$ROOT/Cargo.toml" | head -n 1)"
mapfile -t files < <(find . -type f ! -name sw.js -printf '%P\n' | LC_ALL=C sort)
hash="$(for f in "${files[@]}"; do printf '%s\n' "$f"; sha256sum < "$f"; done | sha256sum | cut -c1-12)"
list="[\"./\""
for f in "${files[@]}"; do list="$list, \"./$f\""; done
list="$list]"
tmp="$(mktemp)"
sed -e "s|__CACHE_VERSION__|${version}-${hash}|" -e "s|__PRECACHE_FILES__|${list}|" sw.js > "$tmp"
mv "$tmp" sw.js
chmod 644 sw.js
echo "[stamp-sw] cache version ${version}-${hash}, ${#files[@]} files"
