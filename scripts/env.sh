# Sourced by the scripts: puts the project's tools on PATH and keeps browsers out of $HOME.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="$ROOT/target/tools/node_modules/.bin:$HOME/.cargo/bin:$PATH"
export CHROMEDRIVER="${CHROMEDRIVER:-/usr/bin/chromedriver}"
export XDG_CACHE_HOME="${XDG_CACHE_HOME:-$ROOT/target/xdg-cache}"
export XDG_CONFIG_HOME="${XDG_CONFIG_HOME:-$ROOT/target/xdg-config}"
mkdir -p "$XDG_CACHE_HOME" "$XDG_CONFIG_HOME"

# Serves dist/ on a free port of 127.0.0.1 in the background, logging to $1, and returns once it
# answers: SERVER is its pid (the caller stops it) and URL its address. Fails, with the server
# stopped, if it does not answer within 10 s.
serve_dist() {
    local log="$1" port i
    port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
    python3 -m http.server "$port" --bind 127.0.0.1 --directory "$ROOT/dist" >"$log" 2>&1 &
    SERVER=$!
    URL="http://127.0.0.1:$port/"
    for i in $(seq 100); do
        python3 -c "import urllib.request; urllib.request.urlopen('$URL')" 2>/dev/null && return 0
        sleep 0.1
    done
    kill "$SERVER" 2>/dev/null || true
    echo "the local web server did not answer at $URL (its log: $log)" >&2
    return 1
}
