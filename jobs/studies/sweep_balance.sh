#!/usr/bin/env bash
# Load balance of a sweep: the tiny sweep with 4 repeats (16 points) on 2 ranks, one rank per
# point, REPEATS times. Each launch's JSON summary (evowalk run --summary-json) gives the
# sweep's wall time and the sum of its points' times; balance = wall / (sum / 2), 1.0 being
# perfect (goal: within 10%). Medians printed last.
# Usage: jobs/studies/sweep_balance.sh [EVOWALK] [OUT] [REPEATS]
#   (defaults: build/release/evowalk, out/sweep_balance, 3)
set -euo pipefail
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/sweep_balance}
repeats=${3:-3}
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
mkdir -p "$out"

ratios=()
for r in $(seq 1 "$repeats"); do
  json="$out/launch-$r.summary.json"
  if ! output=$(mpirun -n 2 --oversubscribe --bind-to none "$evowalk" run \
      "$here/../tiny_sweep.toml" --set sweep.repeats=4 --set sweep.ranks_per_run=1 --restart \
      --quiet --out "$out" --summary-json "$json" 2>&1); then
    echo "$output" >&2
    exit 1
  fi
  wall=$(summary "$json" wall_seconds)
  sum=$(summary "$json" point_seconds)
  ratios+=("$(calc 'w / (s / 2)' w="$wall" s="$sum")")
  echo "launch $r: $(summary "$json" points) points, sweep $(summary "$json" wall_seconds .1f) s," \
       "points $(summary "$json" point_seconds .1f) s in all, balance ${ratios[-1]}"
done
echo "median balance (sweep wall time / (sum of point times / 2)): $(median "${ratios[@]}")"
