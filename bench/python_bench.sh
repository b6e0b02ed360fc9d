#!/usr/bin/env bash
# Python package against the Rust library, interleaved: ROUNDS rounds of (Rust law bench, Python stiffness,
# Rust in-process analysis, Python analysis), one core for the per-state costs (the Rust bench is serial).
# Needs the extension installed in the active environment (cd python && maturin develop --release).
# Usage: bench/python_bench.sh [ROUNDS]   (prints the raw lines; BENCHMARKS.md has the summary)
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
cargo build --release -p section-service --no-default-features --example nonlinear_bench --bin section-service
bin="${CARGO_TARGET_DIR:-target}/release"
for r in $(seq "$rounds"); do
    echo "# round $r"
    "$bin/examples/nonlinear_bench" | grep -E '^\| trapeze \| forces'
    RAYON_NUM_THREADS=1 python bench/python_bench.py --what stiffness --runs 11
    python bench/python_bench.py --what stiffness --runs 11 | sed 's/"what": "/"what": "2 threads: /'
    "$bin/section-service" bench --sizes 10 --runs 101 | grep -E '^\| 10x10'
    python bench/python_bench.py --what analyze --runs 101
done
