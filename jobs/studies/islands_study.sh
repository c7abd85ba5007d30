#!/usr/bin/env bash
# The island model's effect on search: 120 walkers as 1 island of 120, 4 of 30 and 8 of 15 on a
# one-way ring (jobs/islands_study.toml), seeds 1-5 each; for each run, the evaluations it took
# to reach fitness 0.95 (or "-" if it did not within the job's 40 generations), then the median
# per layout. Evaluations are counted as logged: elites are not re-evaluated.
# Usage: jobs/studies/islands_study.sh [EVOWALK] [OUT] [SEEDS...]
#   (defaults: build/release/evowalk, out/islands_study, seeds 1 2 3 4 5)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/islands_study}
shift $(( $# > 2 ? 2 : $# )) || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3 4 5)

median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }

printf '%-8s %-6s %-8s %-12s %-10s %-8s\n' layout seed reached evaluations best wall_s
summary_lines=()
for layout in 1x120 4x30 8x15; do
  count=${layout%x*}
  population=${layout#*x}
  elitism=$(( population >= 30 ? 3 : 2 ))
  reached_evals=()
  for s in "${seeds[@]}"; do
    output=$("$evowalk" run jobs/islands_study.toml --quiet --out "$out" \
      --set run.name="$layout-seed$s" --set run.seed="$s" --set islands.count="$count" \
      --set ga.population="$population" --set ga.elitism="$elitism" 2>&1) || {
      echo "$output" >&2
      exit 1
    }
    summary=$(grep -E '^evowalk: (complete after|.* is complete)' <<<"$output" | head -1)
    if grep -q 'is complete' <<<"$summary"; then
      echo "islands_study.sh: $out/$layout-seed$s is complete already; remove it to measure again" >&2
      exit 1
    fi
    evals=$(sed -E 's/.*, ([0-9]+) evaluations.*/\1/' <<<"$summary")
    best=$(sed -E 's/.*best fitness ([0-9.]+).*/\1/' <<<"$summary")
    wall=$(sed -E 's/.* evaluations, ([0-9.]+) s;.*/\1/' <<<"$summary")
    reached=no
    if grep -q 'threshold reached' <<<"$summary"; then
      reached=yes
      reached_evals+=("$evals")
    fi
    printf '%-8s %-6s %-8s %-12s %-10s %-8s\n' "$layout" "$s" "$reached" "$evals" "$best" "$wall"
  done
  med="-"
  [ ${#reached_evals[@]} -gt 0 ] && med=$(median "${reached_evals[@]}")
  summary_lines+=("$(printf '%-8s reached %d/%d, median evaluations to 0.95 over those: %s' \
    "$layout" "${#reached_evals[@]}" "${#seeds[@]}" "$med")")
done
printf '%s\n' "${summary_lines[@]}"
