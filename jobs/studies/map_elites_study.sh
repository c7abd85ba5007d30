#!/usr/bin/env bash
# MAP-Elites, the GA and CMA-ES on the walker at the same budget of about 960 evaluations: the
# flat_speed task with the sine controller (25 real genes), SEEDS seeds each (run.seed FIRST ..).
# MAP-Elites runs 40 generations of 24 (960 evaluations, no elites), its archive spanned by the
# mean duty factors of the front and hind legs (10 x 10 cells: the defaults); the GA 48 of 24
# with elitism 4 (964); CMA-ES 74 of 13, the tutorial's population for 25 genes (962). Each runs
# as a sweep of repeats, so a stopped study resumes when run again. `python3 -m analysis compare`
# then prints, for the three, the coverage of MAP-Elites' grid by the walkers each evaluated
# (MAP-Elites: its archive; the others' walkers fall in the same grid), the QD-score and the final
# best fitness, with medians, IQRs, bootstrap 95% CIs, and Holm-corrected Mann-Whitney U p-values
# and the A12 of each pair.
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
    --set sweep.repeats="$seeds" --set controller.kind='"sine"' "$@"
}
start=$SECONDS
run map_elites --set algorithm.kind='"map_elites"' --set ga.elitism=0 --set run.generations=40
run ga --set run.generations=48
run cmaes --set algorithm.kind='"cmaes"' --set ga.population=13 --set ga.elitism=0 \
  --set run.generations=74
echo "($((SECONDS - start)) s)"
groups=("$out/map_elites" "$out/ga" "$out/cmaes" --label "MAP-Elites (40 x 24)"
  --label "GA (48 x 24, elitism 4)" --label "CMA-ES (74 x 13)")
python3 -m analysis compare "${groups[@]}" --metric coverage -o "$out/coverage.png"
# Walking backwards scores down to about -2.3 body lengths per second: with an offset of -2.5
# every cell reached adds to the QD-score.
python3 -m analysis compare "${groups[@]}" --metric qd_score --qd-offset -2.5 -o "$out/qd_score.png"
python3 -m analysis compare "${groups[@]}" -o "$out/final_best.png"
