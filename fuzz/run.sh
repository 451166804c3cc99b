#!/usr/bin/env bash
# Fuzzes every input parser for SECONDS each (default 600), two at a time; any panic saves
# its input under fuzz/crashes/TARGET/ and fails the script. Usage: fuzz/run.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-600}"
cargo build --release --example fuzz_inputs --features lithos/fuzz
bin=target/release/examples/fuzz_inputs
# a mutated case may ask for millions of particles: keep each fuzzer to a gigabyte
export LITHOS_MAX_MEMORY_GB=1
status=0
for pair in "case gmsh" "particles bonds"; do
    pids=()
    for t in $pair; do
        "$bin" "$t" "$secs" & pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p" || status=1; done
done
exit $status
