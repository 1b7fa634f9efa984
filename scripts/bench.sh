#!/usr/bin/env bash
# Runs every benchmark of docs/performance.md and prints its tables: the native benchmarks
# (benches/engine.rs: criterion, then the tables), the peak memory of the heavy drill in a
# process of its own, and the same drills in headless Chromium (tests/browser_perf.rs).
#
#   scripts/bench.sh            # everything (about an hour on 2 cores)
#   scripts/bench.sh native     # benches/engine.rs, the memory peak and benches/viewer.rs
#   scripts/bench.sh browser    # tests/browser_perf.rs only
#
# Timings are wall-clock: run it on a quiet machine, and compare medians.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/env.sh
what="${1:-all}"

if [[ "$what" == all || "$what" == native ]]; then
    printf '\n== native benchmarks (cargo bench --no-default-features --bench engine)\n'
    cargo bench --no-default-features --bench engine
    printf '\n== peak memory of the heavy drill, in a process of its own\n'
    # Built first, so that the peak GNU time reports is the benchmark's, not the compiler's.
    cargo bench --no-default-features --bench engine --no-run
    RESCUEMAP_BENCH=memory /usr/bin/time -f 'whole process (GNU time): %M KB peak resident' \
        cargo bench --no-default-features --bench engine
    printf '\n== the viewer ingesting the heavy drill (cargo bench --bench viewer)\n'
    cargo bench --bench viewer
fi

if [[ "$what" == all || "$what" == browser ]]; then
    printf '\n== headless Chromium (tests/browser_perf.rs)\n'
    WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-7200}" \
        cargo test --release --target wasm32-unknown-unknown --no-default-features --test browser_perf -- --nocapture
fi
