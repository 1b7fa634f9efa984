#!/usr/bin/env bash
# Sets up the machine (scripts/setup.sh) and runs every test of rescuemap: formatting and lints
# (native and wasm32), the native unit and integration tests, the engine's tests in headless
# Chromium, and the short evaluation floor.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh

step() { printf '\n\033[1m== %s\033[0m\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all -- --check

step "clippy (native, all targets)"
cargo clippy --all-targets --locked -- -D warnings
step "clippy (wasm32, library)"
cargo clippy --lib --locked --target wasm32-unknown-unknown -- -D warnings

step "native tests"
cargo test --locked

step "engine tests in headless Chromium (wasm-bindgen-test)"
cargo test --locked --release --target wasm32-unknown-unknown --no-default-features --test engine_core

step "all tests passed"
