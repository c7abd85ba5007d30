#!/usr/bin/env bash
# MAP-Elites on the walker: the flat_speed task with the sine controller, its archive spanned by
# the mean duty factors of the front and hind legs (10 x 10 cells), 40 generations of 24 (960
# evaluations), SEEDS seeds (run.seed FIRST ..). The GA runs the same task at the same budget
# (40 x 24, elitism 4) for comparison. Each runs as a sweep of repeats, so a stopped study
# resumes when run again; `python3 -m analysis compare` then prints, for both, the coverage of
# the 10 x 10 grid by the walkers they evaluated (MAP-Elites: its archive; the GA's walkers fill
# the same grid) and the QD-score, then the final best fitness, each with medians, IQRs,
# bootstrap 95% CIs, the Mann-Whitney U p-value and the A12 (a = MAP-Elites).
# Usage: jobs/studies/map_elites_study.sh [EVOWALK] [OUT] [FIRST] [SEEDS] [RANKS]
#   (defaults: build/release/evowalk, out/map_elites_study, 1, 10, 2)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/map_elites_study}
first=${3:-1}
seeds=${4:-10}
ranks=${5:-2}
here=$(cd "$(dirname "$0")" && pwd)

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
run() {  # NAME --set...
  local name=$1
  shift
  echo "== $name, seeds $first-$((first + seeds - 1)), $ranks ranks =="
  mpirun -n "$ranks" --oversubscribe --bind-to none "$evowalk" run "$here/../tasks/flat_speed.toml" \
    --quiet --out "$out" --set run.name="\"$name\"" --set run.seed="$first" \
    --set sweep.repeats="$seeds" --set controller.kind='"sine"' --set run.generations=40 "$@"
}
start=$SECONDS
run map_elites --set algorithm.kind='"map_elites"' --set ga.elitism=0
run ga
echo "($((SECONDS - start)) s)"
labels=(--label "MAP-Elites (40 x 24)" --label "GA (40 x 24, elitism 4)")
for metric in coverage qd_score final_best; do
  python3 -m analysis compare "$out/map_elites" "$out/ga" "${labels[@]}" --metric "$metric" \
    -o "$out/$metric.png"
done
