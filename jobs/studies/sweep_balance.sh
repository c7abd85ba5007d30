#!/usr/bin/env bash
# Load balance of a sweep: the tiny sweep with 4 repeats (16 points) on 2 ranks, one rank per
# point, REPEATS times. Each launch reports the sweep's wall time and the sum of its points'
# times; balance = wall / (sum / 2), 1.0 being perfect (goal: within 10%). Medians printed last.
# Usage: jobs/studies/sweep_balance.sh [EVOWALK] [OUT] [REPEATS]
#   (defaults: build/release/evowalk, out/sweep_balance, 3)
set -euo pipefail
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/sweep_balance}
repeats=${3:-3}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1

median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }
ratios=()
for r in $(seq 1 "$repeats"); do
  output=$(mpirun -n 2 --oversubscribe --bind-to none "$evowalk" run jobs/tiny_sweep.toml \
    --set sweep.repeats=4 --set sweep.ranks_per_run=1 --restart --quiet --out "$out" 2>&1) || {
    echo "$output" >&2
    exit 1
  }
  line=$(grep ' s for the sweep, ' <<<"$output")
  wall=$(sed -E 's/evowalk: ([0-9.]+) s for the sweep.*/\1/' <<<"$line")
  sum=$(sed -E 's/.*sweep, ([0-9.]+) s for its points.*/\1/' <<<"$line")
  ratios+=("$(awk -v w="$wall" -v s="$sum" 'BEGIN {printf "%.3f", w / (s / 2)}')")
  echo "launch $r: 16 points, sweep ${wall} s, points ${sum} s in all, balance ${ratios[-1]}"
done
echo "median balance (sweep wall time / (sum of point times / 2)): $(median "${ratios[@]}")"
