#!/usr/bin/env bash
# CMA-ES against the GA on the walker at the same budget of about EVALS evaluations: the
# flat_speed task with the sine controller (25 real genes), SEEDS seeds each (run.seed FIRST ..).
# The GA runs the task's population (24, elitism 4: 24 + 20 per generation after the first);
# CMA-ES the tutorial's default population for 25 genes (13, no elites), with its default step
# size. At the default EVALS = 404 the GA runs the task as it is (20 generations, 404
# evaluations) and CMA-ES 31 generations (403). Each runs as a sweep of repeats, so a stopped study resumes when run again;
# `python3 -m analysis compare` then prints both medians, IQRs and bootstrap 95% CIs of the
# final best fitness, the Mann-Whitney U p-value and the A12 (a = CMA-ES), and draws compare.png.
# Usage: jobs/studies/cmaes_study.sh [EVOWALK] [OUT] [FIRST] [SEEDS] [RANKS] [EVALS]
#   (defaults: build/release/evowalk, out/cmaes_study, 1, 10, 2, 404)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/cmaes_study}
first=${3:-1}
seeds=${4:-10}
ranks=${5:-2}
evals=${6:-404}
cmaes_generations=$(((evals + 6) / 13))  # the nearest whole number of generations of 13
ga_generations=$((1 + (evals - 24 + 10) / 20))
here=$(cd "$(dirname "$0")" && pwd)

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run() {  # NAME --set...
  local name=$1
  shift
  echo "== $name, seeds $first-$((first + seeds - 1)), $ranks ranks =="
  mpirun -n "$ranks" --oversubscribe --bind-to none "$evowalk" run "$here/../tasks/flat_speed.toml" \
    --quiet --out "$out" --set run.name="\"$name\"" --set run.seed="$first" \
    --set sweep.repeats="$seeds" --set controller.kind='"sine"' "$@"
}
start=$SECONDS
run cmaes --set algorithm.kind='"cmaes"' --set ga.population=13 --set ga.elitism=0 \
  --set run.generations="$cmaes_generations"
run ga --set run.generations="$ga_generations"
echo "($((SECONDS - start)) s)"
python3 -m analysis compare "$out/cmaes" "$out/ga" \
  --label "CMA-ES ($cmaes_generations x 13)" --label "GA ($ga_generations x 24, elitism 4)" \
  -o "$out/compare.png"
