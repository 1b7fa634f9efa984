#!/usr/bin/env bash
# Starts the map viewer on the embedded sample drill: sets the machine up (scripts/setup.sh),
# then serves a release build with Trunk on 127.0.0.1 (rebuilt when the sources change).
#
#   bash scripts/view.sh            # http://127.0.0.1:8080/
#   PORT=9000 bash scripts/view.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh
PORT="${PORT:-8080}"
printf '\n\033[1mrescuemap viewer: http://127.0.0.1:%s/\033[0m (the first build takes a few minutes; Ctrl-C stops)\n\n' "$PORT"
exec trunk serve --release --open=false --address 127.0.0.1 --port "$PORT"
