#!/usr/bin/env bash
# The task suite's study: on every task of jobs/tasks/, the GA against random search at the same
# evaluation budget, SEEDS seeds each (run.seed FIRST .. FIRST + SEEDS - 1; the two algorithms
# share every seed, and so their generation 0). Each task runs as one sweep over algorithm.kind,
# so a stopped study resumes where it stopped when run again. For each task `python3 -m analysis
# compare` then prints both groups' median, IQR and bootstrap 95% CI of the final best fitness,
# the Mann-Whitney U p-value and the Vargha-Delaney A12 (a = the GA), and draws compare.png.
# Usage: jobs/studies/task_study.sh [EVOWALK] [OUT] [FIRST] [SEEDS] [RANKS] [TASK...]
#   (defaults: build/release/evowalk, out/task_study, 1, 10, 2, every task in jobs/tasks)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/task_study}
first=${3:-1}
seeds=${4:-10}
ranks=${5:-2}
shift $(( $# > 5 ? 5 : $# )) || true
tasks=("$@")
if [ ${#tasks[@]} -eq 0 ]; then
  for file in jobs/tasks/*.toml; do tasks+=("$(basename "$file" .toml)"); done
fi

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
for task in "${tasks[@]}"; do
  dir="$out/seeds$first-$((first + seeds - 1))"
  echo "== $task: GA and random search, seeds $first-$((first + seeds - 1)), $ranks ranks =="
  start=$SECONDS
  mpirun -n "$ranks" --oversubscribe --bind-to none "$evowalk" run "jobs/tasks/$task.toml" \
    --quiet --out "$dir" --set run.seed="$first" --set sweep.repeats="$seeds" \
    --set 'sweep."algorithm.kind"=["ga", "random_search"]'
  echo "($((SECONDS - start)) s)"
  python3 -m analysis compare "$dir/$task" -o "$dir/$task/compare.png" --label "$task"
  echo
done
