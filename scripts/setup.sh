#!/usr/bin/env bash
# Installs what building and testing rescuemap needs on a Debian machine with rustup, using only
# the package registries: the wasm target, Chromium, ChromeDriver, npm, Python and GNU time
# (Debian), wasm-bindgen-cli and Trunk (crates.io, pinned), wasm-opt (npm's binaryen; Debian's
# is broken). Each step is skipped when what it installs is already there at the right version.
set -euo pipefail
cd "$(dirname "$0")/.."

WASM_BINDGEN_VERSION=0.2.130   # must equal the wasm-bindgen version in Cargo.lock
TRUNK_VERSION=0.21.14          # newer Trunk needs a newer rustc than 1.95
BINARYEN_VERSION=132.0.0
PLAYWRIGHT_VERSION=1.64.1

say() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
    say "adding the wasm32-unknown-unknown target"
    rustup target add wasm32-unknown-unknown
fi
rustup component list --installed | grep -q '^clippy' || rustup component add clippy
rustup component list --installed | grep -q '^rustfmt' || rustup component add rustfmt

# Debian packages, each only when its command is missing: Chromium and ChromeDriver for the
# browser tests, npm (with Node.js) for wasm-opt and the offline check, Python for the scripts'
# local web server, GNU time for the benchmarks' memory peak.
PACKAGES=()
command -v chromium >/dev/null || PACKAGES+=(chromium)
command -v chromedriver >/dev/null || PACKAGES+=(chromium-driver)
command -v npm >/dev/null && command -v node >/dev/null || PACKAGES+=(nodejs npm)
command -v python3 >/dev/null || PACKAGES+=(python3)
[ -x /usr/bin/time ] || PACKAGES+=(time)
if [ ${#PACKAGES[@]} -gt 0 ]; then
    say "installing ${PACKAGES[*]} (Debian)"
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${PACKAGES[@]}" >/dev/null
fi

if [ "$(wasm-bindgen --version 2>/dev/null | awk '{print $2}')" != "$WASM_BINDGEN_VERSION" ]; then
    say "installing wasm-bindgen-cli $WASM_BINDGEN_VERSION (a few minutes)"
    # Not --locked: its lock file pins a crate version the registry no longer has.
    cargo install --force wasm-bindgen-cli@"$WASM_BINDGEN_VERSION"
fi

if [ "$(trunk --version 2>/dev/null | awk '{print $2}')" != "$TRUNK_VERSION" ]; then
    say "installing Trunk $TRUNK_VERSION (about 8 minutes)"
    cargo install --locked --force trunk@"$TRUNK_VERSION"
fi

TOOLS="$PWD/target/tools"
if [ ! -x "$TOOLS/node_modules/.bin/wasm-opt" ] || [ ! -d "$TOOLS/node_modules/playwright-core" ]; then
    say "installing wasm-opt (binaryen $BINARYEN_VERSION) and playwright-core $PLAYWRIGHT_VERSION from npm"
    mkdir -p "$TOOLS"
    # playwright-core drives Debian's Chromium for the offline check; it downloads no browser.
    npm install --silent --no-audit --no-fund --prefix "$TOOLS" \
        binaryen@"$BINARYEN_VERSION" playwright-core@"$PLAYWRIGHT_VERSION" >/dev/null
fi

say "fetching crates"
# As the tests build: from Cargo.lock, which a failed fetch must not rewrite.
cargo fetch --locked
say "ready"
