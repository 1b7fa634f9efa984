#!/usr/bin/env bash
# Runs every benchmark of docs/performance.md and prints its tables: the native benchmarks
# (benches/engine.rs: criterion, then the tables), the peak memory of the heavy drill in a
# process of its own, and the same drills in headless Chromium (tests/browser_perf.rs), with the
# viewer's frames while it ingests the heavy one (tests/browser_viewer.rs).
#
#   scripts/bench.sh            # everything (11 min here on 2026-12-24, an hour on slower machines)
#   scripts/bench.sh native     # benches/engine.rs, the memory peak and benches/viewer.rs
#   scripts/bench.sh browser    # tests/browser_perf.rs and tests/browser_viewer.rs only
#   scripts/bench.sh ratio [N]  # the standard drill natively, in headless Chromium and natively
#                               # again, N times (default 5), and each pair's wasm ÷ native per
#                               # method (native: the mean of the two tables around the browser)
#   scripts/bench.sh viewer [N] [WASM...]
#                               # tests/browser_viewer.rs N times (default 3), with the CPU that
#                               # headless Chromium's GPU process and pages take a frame while the
#                               # viewer ingests (Linux /proc); given builds of that test (.wasm
#                               # files, as cargo test --no-run names them), runs them in turn
#
# Timings are wall-clock: run it on a quiet machine, and compare medians. This machine's speed
# changes within minutes, so the wasm ratio is taken from runs side by side (ratio), not from a
# native run and a browser run ten minutes apart.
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

if [[ "$what" == ratio ]]; then
    pairs="${2:-5}"
    native=(cargo bench --no-default-features --bench engine)
    browser=(cargo test --release --target wasm32-unknown-unknown --no-default-features --test browser_perf)
    "${native[@]}" --no-run
    "${browser[@]}" --no-run
    export WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-900}"
    # The median of the native table's seven runs and of the browser's three, per method. The
    # browser's runs are bracketed by a native table before and one after, whose mean is the
    # pair's native figure: a stretch of the machine that begins or ends within the pair then
    # weighs on both halves alike.
    median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
    table() { RESCUEMAP_BENCH=standard-table "${native[@]}" 2>/dev/null; }
    # A method's median seconds in a table's output: figure TABLE METHOD.
    figure() { awk -F' *[|] *' -v m="$2" '$2 == m { print $3 }' <<<"$1"; }
    printf '\n| pair | UTC | method | native s (before, after) | wasm s | wasm ÷ native |\n| --- | --- | --- | --- | --- | --- |\n'
    for i in $(seq "$pairs"); do
        at="$(date -u +%H:%M)"
        n1="$(table)"
        b="$("${browser[@]}" -- --nocapture b_standard 2>&1)"
        n2="$(table)"
        for method in adaptive empirical previous logodds; do
            before="$(figure "$n1" "$method")"
            after="$(figure "$n2" "$method")"
            ws="$(awk -v m="$method" '$1 == "standard" && $2 == m":" { print $4 }' <<<"$b" | median)"
            if [[ -z "$before" || -z "$after" || -z "$ws" ]]; then
                echo "pair $i: no $method figure (native: '$before', '$after', wasm: '$ws')" >&2
                exit 1
            fi
            awk -v i="$i" -v at="$at" -v m="$method" -v a="$before" -v c="$after" -v w="$ws" \
                'BEGIN { n = (a + c) / 2; printf "| %s | %s | %s | %.3f (%.3f, %.3f) | %.3f | %.2f |\n", i, at, m, n, a, c, w, w / n }'
        done
    done
fi

if [[ "$what" == viewer ]]; then
    runs="${2:-3}"
    builds=("${@:3}")
    export WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-900}"
    if [[ ${#builds[@]} == 0 ]]; then
        built="$(cargo test --release --target wasm32-unknown-unknown --test browser_viewer --no-run 2>&1)"
        builds=("$(sed -n 's/.*Executable tests\/browser_viewer.rs (\(.*\.wasm\)).*/\1/p' <<<"$built" | tail -1)")
        [[ -n "${builds[0]}" ]] || { echo "$built" >&2; exit 1; }
    fi
    # The first number of the report line that begins with $2: field OUTPUT PREFIX PATTERN.
    field() { grep "^$2" <<<"$1" | grep -o "$3" | head -1 | grep -o '[0-9][0-9.]*' | head -1; }
    ingest="viewer ingesting heavy ("
    mkdir -p target
    printf '\n| run | UTC | build | ingesting fps | ingest s | frames over 33.3 ms | GPU process ms a frame | pages ms a frame |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n'
    for i in $(seq "$runs"); do
        for wasm in "${builds[@]}"; do
            at="$(date -u +%H:%M:%S)"
            python3 scripts/browser_cpu.py >target/browser-cpu.txt &
            sampler=$!
            out="$(wasm-bindgen-test-runner "$wasm" --nocapture 2>&1)" || { kill "$sampler"; echo "$out" >&2; exit 1; }
            kill -TERM "$sampler"
            wait "$sampler"
            frames="$(field "$out" "$ingest" 'scans): [0-9]* frames')"
            span="$(grep -o 'from [0-9.]* to [0-9.]* s (Unix time)' <<<"$out" | awk '{ print $2, $4 }')"
            # The CPU the browser took from the ingest's first frame to its last, a frame.
            awk -v i="$i" -v at="$at" -v b="$(basename "$wasm")" -v f="$frames" -v span="$span" \
                -v fps="$(field "$out" "$ingest" '[0-9.]* frames per second')" \
                -v secs="$(field "$out" "$ingest" 'frames in [0-9.]* s')" \
                -v over="$(field "$out" "$ingest" '[0-9]* frames over')" \
                'BEGIN { split(span, t, " ") }
                 $1 <= t[1] { g0 = $2; r0 = $3 }
                 $1 <= t[2] { g1 = $2; r1 = $3 }
                 END { printf "| %s | %s | %s | %s | %s | %s | %.1f | %.1f |\n", i, at, b, fps, secs, over, (g1 - g0) * 1e3 / f, (r1 - r0) * 1e3 / f }' \
                target/browser-cpu.txt
        done
    done
fi

if [[ "$what" == all || "$what" == browser ]]; then
    printf '\n== headless Chromium (tests/browser_perf.rs)\n'
    WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-7200}" \
        cargo test --release --target wasm32-unknown-unknown --no-default-features --test browser_perf -- --nocapture
    printf '\n== the viewer in headless Chromium, reading and ingesting the heavy drill (tests/browser_viewer.rs)\n'
    WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-7200}" \
        cargo test --release --target wasm32-unknown-unknown --test browser_viewer -- --nocapture
fi
