#!/usr/bin/env bash
# Issue 6's planning benchmark: plan a generated product model with N
# toleranced features (default 1,000) on a fresh store, RUNS times (default 5),
# and print the median wall time of `plan create`, the median of loading the
# same model (the baseline, a plain Oxigraph bulk load plus SHACL checks) and
# their ratio, all measured in this run. Usage:
#   cargo build --release && bash benches/plan_1000.sh [N] [RUNS]
# METROGRAPH_TIMING=1 adds each phase's time on stderr.
set -euo pipefail
n=${1:-1000}
runs=${2:-5}
bin=${METROGRAPH_BIN:-${CARGO_TARGET_DIR:-target}/release/metrograph}
[ -x "$bin" ] || { echo "build first: cargo build --release ($bin not found)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" product synthetic --features "$n" --iri https://example.org/synthetic >"$work/model.ttl"
"$bin" --store "$work/base" init >/dev/null
now() { date +%s.%N; }
loads=()
plans=()
for r in $(seq "$runs"); do
  rm -rf "$work/s"
  cp -r "$work/base" "$work/s"
  t0=$(now)
  "$bin" --store "$work/s" load "$work/model.ttl" >/dev/null
  t1=$(now)
  "$bin" --store "$work/s" plan create https://example.org/synthetic >"$work/plan.txt"
  t2=$(now)
  loads+=("$(echo "$t1 - $t0" | bc -l)")
  plans+=("$(echo "$t2 - $t1" | bc -l)")
  printf 'run %d: load %.2f s, plan create %.2f s\n' "$r" "${loads[-1]}" "${plans[-1]}"
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
ml=$(median "${loads[@]}")
mp=$(median "${plans[@]}")
steps=$(grep -m1 -o '[0-9]* steps' "$work/plan.txt" || true)
printf '%s features, %s runs: plan create median %.2f s (%s), load median %.2f s, ratio %.2f\n' \
  "$n" "$runs" "$mp" "$steps" "$ml" "$(echo "$mp / $ml" | bc -l)"
