#!/usr/bin/env bash
# IPOP restarts against one CMA-ES search on the 10-D Rastrigin function (a function task, no
# physics), SEEDS seeds each (run.seed FIRST ..), 20000 evaluations per run: 2000 generations of
# 10, the tutorial's default lambda for 10 genes. "cmaes" runs one search (cmaes.restarts = 0);
# "ipop" restarts a stalled search up to 6 times, doubling lambda each time. Each runs as a sweep
# of repeats, so a stopped study resumes when run again; `python3 -m analysis compare` then
# prints both medians, IQRs and bootstrap 95% CIs of the final best fitness (-f), the
# Mann-Whitney U p-value and the A12 (a = IPOP), and draws compare.png.
# Usage: jobs/studies/ipop_study.sh [EVOWALK] [OUT] [FIRST] [SEEDS]
#   (defaults: build/release/evowalk, out/ipop_study, 1, 10)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/ipop_study}
first=${3:-1}
seeds=${4:-10}
here=$(cd "$(dirname "$0")" && pwd)

run() {  # NAME RESTARTS
  echo "== $1 (cmaes.restarts = $2), seeds $first-$((first + seeds - 1)) =="
  "$evowalk" run "$here/../cmaes_sphere.toml" --quiet --out "$out" --set run.name="\"$1\"" \
    --set run.seed="$first" --set sweep.repeats="$seeds" --set task.kind='"rastrigin"' \
    --set run.generations=2000 --set run.fitness_threshold=-1e-8 --set cmaes.restarts="$2"
}
start=$SECONDS
run cmaes 0
run ipop 6
echo "($((SECONDS - start)) s)"
python3 -m analysis compare "$out/ipop" "$out/cmaes" --label "IPOP-CMA-ES (restarts = 6)" \
  --label "CMA-ES (one search)" -o "$out/compare.png"
