#!/usr/bin/env bash
# Issue #2's throughput table: `spreadscope bench settle` for N = 5 000 … 320 000, 1 and 2
# threads, cohesion off and on; element-steps/s (median of REPS runs), contacts per element,
# heap bytes per element, and peak resident memory above the empty process.
# Usage: benches/settle_sweep.sh [REPS] [STEPS]   (from the repository root, after
# `cargo build --release`). Every N runs the same STEPS (default 1500), so every N is timed
# in the same phase of the pour (the lowest layers landing).
set -euo pipefail
reps=${1:-3}; steps=${2:-1500}
bin=target/release/spreadscope
[ -x "$bin" ] || { echo "build first: cargo build --release" >&2; exit 2; }
# Resident memory of the process with (almost) nothing in it: the baseline of "above the
# empty process".
tmp=$(mktemp -d)
/usr/bin/time -o "$tmp/rss" -f "%M" "$bin" bench settle --n 1 --steps 1 --threads 1 > /dev/null
empty_kb=$(tail -1 "$tmp/rss")
echo "| N | threads | cohesion | steps | element-steps/s (median of $reps) | contacts/element | heap B/element | peak RSS above empty, B/element |"
echo "|---|---|---|---|---|---|---|---|"
for n in 5000 20000 80000 320000; do
  for threads in 1 2; do
    for coh in off on; do
      rates=(); contacts=""; heap=""; peak=0
      for _ in $(seq "$reps"); do
        /usr/bin/time -o "$tmp/rss" -f "%M" "$bin" bench settle --n "$n" --steps "$steps" --threads "$threads" --cohesion "$coh" --json > "$tmp/b.json"
        rss=$(tail -1 "$tmp/rss")
        rates+=("$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["element_steps_per_s"])' "$tmp/b.json")")
        contacts=$(python3 -c 'import json,sys; print("%.2f" % json.load(open(sys.argv[1]))["contacts_per_element"])' "$tmp/b.json")
        heap=$(python3 -c 'import json,sys; print(round(json.load(open(sys.argv[1]))["heap_bytes_per_element"]))' "$tmp/b.json")
        [ "$rss" -gt "$peak" ] && peak=$rss
      done
      med=$(printf '%s\n' "${rates[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
      above=$(python3 -c "print(round(($peak - $empty_kb) * 1024 / $n))")
      printf '| %s | %s | %s | %s | %.3e | %s | %s | %s |\n' "$n" "$threads" "$coh" "$steps" "$med" "$contacts" "$heap" "$above"
    done
  done
done
