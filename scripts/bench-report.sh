#!/usr/bin/env bash
# Regenerates every number, table and plot of docs/benchmarks.md (issue 6):
#
#   scripts/bench-report.sh            # everything, about 25 minutes
#
# 1. the machine and its load            -> docs/bench/machine.txt
# 2. one rhs / Jacobian evaluation        -> docs/bench/rhs.txt
#    (cargo bench -p railwear-model --bench rhs)
# 3. the paper_e4 group (criterion)       -> docs/bench/paper_e4.md, .csv, .log
#    (cargo bench --bench solvers -- paper_e4)
# 3b. the flexible track's groups        -> docs/bench/flexible_e4.md, flexible_scaling.md, .log
#    (cargo bench --bench solvers -- flexible_e4 / flexible_scaling; about 20 minutes)
# 4. the work-precision sweep, E3 and E4  -> docs/work_precision.csv, docs/work_precision_e{3,4}.png
# 5. the speed sweep, 0.5 to 30 m/s       -> docs/speed_sweep.csv, docs/speed_sweep.png
# 6. `railwear reproduce`, 3 runs         -> docs/bench/reproduce.md (hyperfine, else `time`)
#
# Each step's full output goes to docs/bench/*.log. The machine is shared: run it when
# `uptime` shows a load average below about 1.5, and quote the load in docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
CARGO=${CARGO:-cargo}
OUT=docs/bench
mkdir -p "$OUT"
TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
export CARGO_TARGET_DIR=$TARGET_DIR

machine() {
    {
        echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
        echo "cpu: $(lscpu | sed -n 's/^Model name: *//p')"
        echo "cores: $(nproc)"
        echo "uptime: $(uptime)"
        echo "rustc: $(rustc --version)"
    }
}

echo "== machine"
machine | tee "$OUT/machine.txt"

echo "== build (not timed)"
$CARGO bench -p railwear-model --bench rhs --no-run >/dev/null 2>&1
$CARGO bench --bench solvers --bench work_precision --bench speed_sweep --no-run >/dev/null 2>&1
$CARGO build --release -p railwear-cli >/dev/null 2>&1

echo "== rhs and Jacobian (crates/model/benches/rhs.rs)"
$CARGO bench -p railwear-model --bench rhs 2>&1 | tee "$OUT/rhs.log" |
    grep -E '^(rhs|jacobian)[a-z_]* +time:' | tee "$OUT/rhs.txt"

echo "== paper_e4 (benches/solvers.rs)"
$CARGO bench --bench solvers -- paper_e4 2>&1 | tee "$OUT/paper_e4.log" |
    grep -E '^paper_e4|time:|Headline|Note on' || true
cp "$TARGET_DIR/criterion/paper_e4/summary.md" "$OUT/paper_e4.md"
cp "$TARGET_DIR/criterion/paper_e4/summary.csv" "$OUT/paper_e4.csv"

echo "== flexible_e4 and flexible_scaling (benches/groups/flexible_e4.rs)"
$CARGO bench --bench solvers -- flexible_e4 2>&1 | tee "$OUT/flexible_e4.log" |
    grep -E '^flexible_e4|time:|Headline|Note on' || true
cp "$TARGET_DIR/criterion/flexible_e4/summary.md" "$OUT/flexible_e4.md"
$CARGO bench --bench solvers -- flexible_scaling 2>&1 | tee "$OUT/flexible_scaling.log" |
    grep -E '^flexible_scaling|time:|slope' || true
cp "$TARGET_DIR/criterion/flexible_scaling/summary.md" "$OUT/flexible_scaling.md"

echo "== work precision (benches/work_precision.rs)"
$CARGO bench --bench work_precision 2>&1 | tee "$OUT/work_precision.log" | grep -E 'reference|not integration|wrote'

echo "== speed sweep (benches/speed_sweep.rs)"
$CARGO bench --bench speed_sweep 2>&1 | tee "$OUT/speed_sweep.log" | grep -E '^v =|wrote'

echo "== railwear reproduce, 3 runs"
BIN="$TARGET_DIR/release/railwear"
REPRO_OUT=$(mktemp -d)
if command -v hyperfine >/dev/null 2>&1; then
    hyperfine --runs 3 --warmup 0 --export-markdown "$OUT/reproduce.md" \
        --prepare "rm -rf $REPRO_OUT/paper" "$BIN reproduce --out $REPRO_OUT/paper" 2>&1 |
        tee "$OUT/reproduce.log"
else
    {
        echo "| run | wall time [s] |"
        echo "|---|---|"
        for i in 1 2 3; do
            rm -rf "$REPRO_OUT/paper"
            start=$(date +%s.%N)
            "$BIN" reproduce --out "$REPRO_OUT/paper" >/dev/null
            end=$(date +%s.%N)
            echo "| $i | $(echo "$end - $start" | bc) |"
        done
    } | tee "$OUT/reproduce.md"
fi
rm -rf "$REPRO_OUT"

echo "== load after the runs"
uptime | tee -a "$OUT/machine.txt"
echo "done: docs/bench/, docs/work_precision*.{csv,png}, docs/speed_sweep.{csv,png}"
