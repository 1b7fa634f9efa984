#!/usr/bin/env bash
# Regenerates sample-logs/: the four shipped scenarios simulated with seed 1 and packed as
# .rmap bundles, and the first two minutes of campus-indoor as a drill folder (the format's
# plain-text form, small enough to read). The viewer embeds sample-logs/field-b.rmap.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --no-default-features --locked
B=target/release/rescuemap
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for s in field-a field-b campus-indoor field-a-emergency; do
    "$B" simulate "scenarios/$s.json" --out "$T/$s" --seed 1
    "$B" pack "$T/$s" --out "sample-logs/$s.rmap"
done
rm -rf sample-logs/campus-indoor-2min
"$B" simulate scenarios/campus-indoor.json --out sample-logs/campus-indoor-2min --seed 1 --duration 120
ls -l sample-logs/*.rmap
du -sh sample-logs/campus-indoor-2min
