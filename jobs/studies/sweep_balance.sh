#!/usr/bin/env bash
# Load balance of a sweep on 2 ranks, one rank per point: wall time against half the sum of its
# points' times, 1.0 being perfect (goal: within 5%), from each launch's JSON summary (evowalk run
# --summary-json). Two sweeps, each launched REPEATS times:
#   even     the tiny sweep with 4 repeats: 16 points that all run their 3 generations
#   uneven   the tiny sweep with 8 repeats, 32 points of up to 15 generations, each stopping once
#            it reaches fitness 0.22: some in generation 0, some never, so they end at different
#            times that no estimate knows beforehand
# With BASELINE, an evowalk that assigned the points to the groups before the sweep started
# (6e72dbd or earlier), each launch also runs it on the same sweep, paired within the repeat.
# Medians printed last.
# Usage: jobs/studies/sweep_balance.sh [EVOWALK] [OUT] [REPEATS] [BASELINE]
#   (defaults: build/release/evowalk, out/sweep_balance, 3, none)
set -euo pipefail
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/sweep_balance}
repeats=${3:-3}
baseline=${4:+$(realpath "$4")}
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
mkdir -p "$out"

# balance NAME BINARY JOB [ARG...]: launches the sweep and prints its balance; its figures go to
# standard error.
balance() {
  local name=$1 binary=$2 job=$3 output json="$out/$1.summary.json"
  shift 3
  if ! output=$(mpirun -n 2 --oversubscribe --bind-to none "$binary" run "$job" \
      --set sweep.ranks_per_run=1 --set run.name="$name" --restart --quiet --out "$out" \
      --summary-json "$json" "$@" 2>&1); then
    echo "$output" >&2
    exit 1
  fi
  local ratio
  ratio=$(calc 'w / (s / 2)' w="$(summary "$json" wall_seconds)" s="$(summary "$json" point_seconds)")
  echo "  $name: $(summary "$json" points) points, sweep $(summary "$json" wall_seconds .1f) s," \
       "points $(summary "$json" point_seconds .1f) s in all, balance $ratio" >&2
  echo "$ratio"
}

even=() uneven=() base_even=() base_uneven=()
tiny=("$here/../tiny_sweep.toml" --set sweep.repeats=4)
stopping=("$here/../tiny_sweep.toml" --set sweep.repeats=8 --set run.generations=15
          --set run.fitness_threshold=0.22)
for r in $(seq 1 "$repeats"); do
  echo "launch $r:" >&2
  even+=("$(balance even "$evowalk" "${tiny[@]}")")
  uneven+=("$(balance uneven "$evowalk" "${stopping[@]}")")
  if [[ -n $baseline ]]; then
    base_even+=("$(balance even_static "$baseline" "${tiny[@]}")")
    base_uneven+=("$(balance uneven_static "$baseline" "${stopping[@]}")")
  fi
done
echo "balance (sweep wall time / (sum of point times / 2))   median    (launches)"
printf '%-54s %-9s (%s)\n' "even points" "$(median "${even[@]}")" "${even[*]}"
printf '%-54s %-9s (%s)\n' "uneven points" "$(median "${uneven[@]}")" "${uneven[*]}"
if [[ -n $baseline ]]; then
  printf '%-54s %-9s (%s)\n' "even points, assigned beforehand" "$(median "${base_even[@]}")" \
    "${base_even[*]}"
  printf '%-54s %-9s (%s)\n' "uneven points, assigned beforehand" "$(median "${base_uneven[@]}")" \
    "${base_uneven[*]}"
fi
