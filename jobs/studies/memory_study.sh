#!/usr/bin/env bash
# The memory estimate against the measured peak. Each case runs once, for a few generations so
# that the log writer's queue can fill; its estimate (what `info --json` computes for the logged
# job with the ranks and threads it ran with, as `check` and `run` do before a run) is set beside
# rank 0's peak resident memory (the summary's peak_memory_mb, getrusage's ru_maxrss). The cases
# hold 0.5 to 3.5 GiB each, one at a time; on this 2-core machine they take about 40 min, the
# full CMA-ES ones most of it (an O(n^3) decomposition per island and generation).
# Usage: jobs/studies/memory_study.sh [EVOWALK] [OUT] [CASE...]
#   (defaults: build/release/evowalk, out/memory_study, every case)
set -euo pipefail
source "$(dirname "$0")/common.sh"
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/memory_study}
shift $(($# < 2 ? $# : 2))
only=("$@")
jobs=$(dirname "$0")/..
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$out"

sphere=(--set run.fitness_threshold=1)
ga=(--set 'algorithm.kind="ga"' --set ga.elitism=2)
map=(--set 'algorithm.kind="map_elites"' --set 'map_elites.bins=[100, 100]')
cheap=(--set sim.max_time=0.01 --set run.fitness_threshold=2)

printf '%-20s %5s %12s %10s %6s  %s\n' case ranks estimate_MiB peak_MiB ratio "largest term"
measure() {  # NAME RANKS JOB GENERATIONS --set...
  local name=$1 ranks=$2 job=$3 generations=$4
  shift 4
  if ((${#only[@]} > 0)) && [[ ! " ${only[*]} " == *" $name "* ]]; then return; fi
  rm -rf "${out:?}/$name"
  local launch=("$evowalk")
  ((ranks > 1)) && launch=(mpirun -n "$ranks" --oversubscribe "$evowalk")
  "${launch[@]}" run "$jobs/$job" --quiet --out "$out" --set run.name="\"$name\"" \
    --set run.generations="$generations" --summary-json "$out/$name.json" "$@" \
    2> "$out/$name.log"
  "$evowalk" info --json "$out/$name/run.h5" > "$out/$name.info.json"
  local estimate peak
  estimate=$(calc 'b / 1048576' b="$(summary "$out/$name.info.json" memory_estimate.bytes)")
  peak=$(summary "$out/$name.json" peak_memory_mb .1f)
  printf '%-20s %5d %12.1f %10.1f %6s  %s\n' "$name" "$ranks" "$estimate" "$peak" \
    "$(calc 'e / p' e="$estimate" p="$peak")" \
    "$(summary "$out/$name.info.json" memory_estimate.largest)"
  rm -rf "${out:?}/$name"
}

measure ga_walkers 1 cmaes_sphere.toml 3 "${sphere[@]}" "${ga[@]}" \
  --set islands.count=1000 --set ga.population=1000
measure ga_genes 1 cmaes_sphere.toml 3 "${sphere[@]}" "${ga[@]}" \
  --set task.dimension=1000 --set islands.count=10 --set ga.population=1000
measure cmaes_separable 1 cmaes_sphere.toml 3 "${sphere[@]}" \
  --set task.dimension=100000 --set cmaes.separable=true --set islands.count=50
measure cmaes_full_8 1 cmaes_sphere.toml 3 "${sphere[@]}" \
  --set task.dimension=2000 --set islands.count=8
measure cmaes_full_1 1 cmaes_sphere.toml 2 "${sphere[@]}" --set task.dimension=4000
measure map_elites_sphere 1 cmaes_sphere.toml 4 "${sphere[@]}" "${map[@]}" \
  --set islands.count=400
measure map_elites_walker 1 map_elites.toml 4 "${cheap[@]}" "${map[@]}" --set islands.count=200
measure scenarios 1 quickstart.toml 3 "${cheap[@]}" --set scenarios.count=1000 \
  --set islands.count=100 --set ga.population=10
measure terrains 1 quickstart.toml 2 "${cheap[@]}" --set 'terrain.kind="rough"' \
  --set terrain.resolution=0.02 --set scenarios.count=100
measure ga_walkers_mpi 2 cmaes_sphere.toml 3 "${sphere[@]}" "${ga[@]}" \
  --set islands.count=1000 --set ga.population=1000
measure map_elites_mpi 2 cmaes_sphere.toml 4 "${sphere[@]}" "${map[@]}" \
  --set islands.count=400
