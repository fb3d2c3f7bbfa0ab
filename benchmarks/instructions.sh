#!/usr/bin/env bash
# Instruction counts (valgrind callgrind) of one run of B1, the heavy collision, in the Rust core:
# dopri5 rtol 1e-3 with time series and keeping only the summary, and RK4 at dt 8 ms. Unlike
# wall times, the counts do not depend on the machine's load or speed, so two commits can be
# compared on any machine. Usage: benchmarks/instructions.sh [REV]  (REV: also count that
# commit, built in a temporary worktree, side by side). Needs valgrind and the .venv of
# scripts/setup.sh (to write the model); about 1 min per commit. Where the output samples are
# evaluated on a thread of their own (`simulate`), "stepping thread" is the count of the thread
# that takes the steps alone: the run's critical path on a machine of two cores. Valgrind runs
# the threads one at a time, so how the samples left at the end are split between the two, and
# with it this count, moves by a few percent from run to run; the other counts do not.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v valgrind > /dev/null || { echo "instructions.sh: valgrind is not installed (Debian: apt-get install valgrind)" >&2; exit 1; }
work=$(mktemp -d)
trap 'git worktree remove --force "$work/rev" 2> /dev/null || true; rm -rf "$work"' EXIT
.venv/bin/python -c "from couplersim import bench; from pathlib import Path; import sys; open(sys.argv[1], 'w').write(bench.heavy_collision(Path('.')).model.to_json())" "$work/heavy.json"

declare -A counts
count() { # label, bench_heavy binary
    for case in "dopri5 with series::dopri5" "dopri5 summary only:SUMMARY=1:dopri5" "rk4 dt 8 ms:RK4_DT=8e-3:rk4"; do
        IFS=: read -r name env method <<< "$case"
        rm -f "$work"/cg*
        out=$(env $env valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$work/cg" "$2" "$work/heavy.json" 1 "$method" 2>&1)
        ir=$(sed -n 's/.*Collected : //p' <<< "$out")
        steps=$(sed -n 's/.*| steps \([0-9]*\) .* rhs \([0-9]*\) .*/\1 steps, \2 rhs/p' <<< "$out")
        counts[$1:$name]=$ir
        printf '%-10s %-34s %14s instructions  (%s)\n' "$1" "$name" "$ir" "$steps"
        if [ "$name" != "dopri5 summary only" ]; then
            main=$(sed -n 's/^totals: //p' "$work/cg-01")
            counts[$1:$name, stepping thread]=$main
            printf '%-10s %-34s %14s instructions\n' "$1" "$name, stepping thread" "$main"
        fi
    done
}

cargo build --release -q --example bench_heavy
head=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- crates || echo +)
count "$head" target/release/examples/bench_heavy
if [ $# -ge 1 ]; then
    rev=$(git rev-parse --short "$1")
    git worktree add -q "$work/rev" "$1"
    (cd "$work/rev" && CARGO_TARGET_DIR="$work/target" cargo build --release -q --example bench_heavy)
    count "$rev" "$work/target/release/examples/bench_heavy"
    for name in "dopri5 with series" "dopri5 with series, stepping thread" "dopri5 summary only" "rk4 dt 8 ms" "rk4 dt 8 ms, stepping thread"; do
        awk -v a="${counts[$head:$name]}" -v b="${counts[$rev:$name]}" -v n="$name" -v h="$head" -v r="$rev" 'BEGIN { printf "%-34s %s / %s = %.3f\n", n, h, r, a / b }'
    done
fi
