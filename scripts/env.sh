# Sourced by the scripts: puts the project's tools on PATH and keeps browsers out of $HOME.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="$ROOT/target/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"
export CHROMEDRIVER="${CHROMEDRIVER:-/usr/bin/chromedriver}"
export XDG_CACHE_HOME="${XDG_CACHE_HOME:-$ROOT/target/xdg-cache}"
export XDG_CONFIG_HOME="${XDG_CONFIG_HOME:-$ROOT/target/xdg-config}"
mkdir -p "$XDG_CACHE_HOME" "$XDG_CONFIG_HOME"
