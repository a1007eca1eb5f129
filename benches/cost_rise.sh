#!/usr/bin/env bash
# Issue #2's scaling figure: cost per element-step at N = 320 000 against N = 5 000 (settle
# case, cohesion off, 1000 steps each, so both are timed in the same phase of the pour).
# The runs are interleaved — three 5 000 runs, then one 320 000 run, ROUNDS times — so that
# the machine's drift (±25 % over minutes here) falls on both alike; prints the medians and
# their ratio. Usage: benches/cost_rise.sh [ROUNDS] [THREADS]   (after `cargo build --release`)
set -euo pipefail
rounds=${1:-5}; threads=${2:-1}
bin=target/release/spreadscope
[ -x "$bin" ] || { echo "build first: cargo build --release" >&2; exit 2; }
for _ in $(seq "$rounds"); do
  for n in 5000 5000 5000 320000; do
    "$bin" bench settle --n "$n" --steps 1000 --threads "$threads" --json |
      python3 -c 'import json,sys; d=json.load(sys.stdin); print(d["elements"], d["element_steps_per_s"])'
  done
done | python3 -c '
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in sys.stdin:
    n, rate = line.split()
    runs[int(n)].append(float(rate))
for n, v in sorted(runs.items()):
    print(f"N={n}: {len(v)} runs, median {statistics.median(v):.3e} element-steps/s (range {min(v):.3e}-{max(v):.3e})")
ratio = statistics.median(runs[5000]) / statistics.median(runs[320000])
print(f"cost per element-step, 320 000 / 5 000 (ratio of medians): {ratio:.2f}")
'
