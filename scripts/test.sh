#!/usr/bin/env bash
# Sets up the machine (scripts/setup.sh) and runs every test of rescuemap: formatting and lints
# (native and wasm32), the native unit and integration tests (engine, formats on the real logs,
# simulator, the accuracy floor, the viewer driven by egui_kittest), the engine's and the
# viewer's tests in headless Chromium, and a screenshot of the built site that must show a map.
set -euo pipefail
cd "$(dirname "$0")/.."

# A clean build of everything below takes about NEED_GB of disk under target/. A linker that runs
# out of room midway dies of a bus error (signal 7) rather than saying so: say it first.
NEED_GB=8
mkdir -p target
FREE_GB=$(( $(df -Pk target | awk 'NR == 2 {print $4}') / 1024 / 1024 ))
if [ "$FREE_GB" -lt "$NEED_GB" ]; then
    printf '\033[1m[test] warning:\033[0m %s GB free under %s; a clean build needs about %s GB\n' \
        "$FREE_GB" "$(pwd)/target" "$NEED_GB" >&2
fi

bash scripts/setup.sh
source scripts/env.sh

step() { printf '\n\033[1m== %s\033[0m\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all -- --check

step "clippy (native, all targets)"
cargo clippy --all-targets --locked -- -D warnings
step "clippy (wasm32, library and viewer)"
cargo clippy --lib --bins --locked --target wasm32-unknown-unknown -- -D warnings

step "native tests"
# The format tests read real third-party logs where they are kept, beside the checkout (never
# copied into it): ../shared/data/real, whose SOURCES.md says what each file is.
if [ ! -f ../shared/data/real/SOURCES.md ]; then
    echo "the tests read real logs from $(cd .. && pwd)/shared/data/real, which is missing" >&2
    exit 1
fi
cargo test --locked

# The runner gives a whole test binary 20 s by default, which a busy 2-core machine can pass
# while reading and fusing a drill in the browser.
export WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-900}"

step "engine tests in headless Chromium (wasm-bindgen-test)"
cargo test --locked --release --target wasm32-unknown-unknown --no-default-features --test engine_core

step "viewer test in headless Chromium (wasm-bindgen-test)"
cargo test --locked --release --target wasm32-unknown-unknown --test browser_app

step "site build and screenshot (trunk build --release, headless Chromium)"
bash scripts/screenshot.sh

step "the site works offline after the first visit, and tells a browser without SIMD so (headless Chromium)"
bash scripts/offline-check.sh

step "all tests passed"
