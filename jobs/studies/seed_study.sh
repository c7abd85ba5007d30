#!/usr/bin/env bash
# The seed's experiment over several seeds: for each, whether it reached the threshold, in how
# many generations and evaluations, and the wall time; then the median wall time.
# Usage: jobs/studies/seed_study.sh [EVOWALK] [OUT] [SEEDS...]   (defaults: build/release/evowalk,
# out/seed_study, seeds 1 2 3 4 5)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/seed_study}
shift $(( $# > 2 ? 2 : $# )) || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3 4 5)

printf '%-6s %-8s %-12s %-12s %-10s %-10s %-10s %-8s\n' seed reached generations evaluations best wall_s overhead peak_mb
walls=()
for s in "${seeds[@]}"; do
  output=$("$evowalk" run jobs/seed.toml --quiet --restart --out "$out" --set run.seed="$s" \
           --set run.name="seed-$s" 2>&1)
  summary=$(grep '^evowalk: complete after' <<<"$output")
  overhead=$(sed -nE 's/.*all but evaluation ([0-9.]+%).*/\1/p' <<<"$output")
  peak=$(sed -nE 's/.*peak memory ([0-9.]+) MB.*/\1/p' <<<"$output")
  gens=$(sed -E 's/.* after ([0-9]+) generations?.*/\1/' <<<"$summary")
  evals=$(sed -E 's/.*, ([0-9]+) evaluations.*/\1/' <<<"$summary")
  wall=$(sed -E 's/.* evaluations, ([0-9.]+) s;.*/\1/' <<<"$summary")
  best=$(sed -E 's/.*best fitness ([0-9.]+).*/\1/' <<<"$summary")
  reached=no
  grep -q 'threshold reached' <<<"$summary" && reached=yes
  printf '%-6s %-8s %-12s %-12s %-10s %-10s %-10s %-8s\n' "$s" "$reached" "$gens" "$evals" \
    "$best" "$wall" "$overhead" "$peak"
  walls+=("$wall")
done
printf '%s\n' "${walls[@]}" | sort -g | awk '{a[NR]=$1} END {m = (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2; printf "median wall time: %.1f s\n", m}'
