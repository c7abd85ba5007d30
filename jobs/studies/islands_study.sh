#!/usr/bin/env bash
# The island model's effect on search: JOB (4 islands of 12 on a one-way ring; by default
# jobs/islands_study.toml, on the rough_speed task, or jobs/islands_sensing.toml, the closed-loop
# push task) against one population of 48 with the same elites, at the job's budget of
# evaluations (run.evaluations, spent alike by both), SEEDS seeds each (run.seed FIRST ..). Each
# layout runs as a sweep of repeats, so a stopped study resumes when run again; `python3 -m
# analysis compare` then prints both layouts' median, IQR and bootstrap 95% CI of the final best
# fitness, the Mann-Whitney U p-value and the A12 (a = the islands), and draws compare.png.
# Usage: jobs/studies/islands_study.sh [EVOWALK] [OUT] [FIRST] [SEEDS] [RANKS] [JOB]
#   (defaults: build/release/evowalk, out/islands_study, 1, 10, 2, jobs/islands_study.toml)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/islands_study}
first=${3:-1}
seeds=${4:-10}
ranks=${5:-2}
job=${6:-jobs/islands_study.toml}

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run() {  # NAME --set...
  local name=$1
  shift
  echo "== $name, seeds $first-$((first + seeds - 1)), $ranks ranks =="
  mpirun -n "$ranks" --oversubscribe --bind-to none "$evowalk" run "$job" \
    --quiet --out "$out" --set run.name="\"$name\"" --set run.seed="$first" \
    --set sweep.repeats="$seeds" "$@"
}
start=$SECONDS
run islands_4x12
run islands_1x48 --set islands.count=1 --set ga.population=48 --set ga.elitism=4
echo "($((SECONDS - start)) s)"
python3 -m analysis compare "$out/islands_4x12" "$out/islands_1x48" \
  --label "4 islands of 12" --label "1 island of 48" -o "$out/compare.png"
