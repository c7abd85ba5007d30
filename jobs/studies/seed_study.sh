#!/usr/bin/env bash
# The seed's experiment over several seeds: for each, whether it reached the threshold, in how
# many generations and evaluations, and the wall time; then the median wall time. Each run's
# figures come from its JSON summary (evowalk run --summary-json), written beside its log.
# Usage: jobs/studies/seed_study.sh [EVOWALK] [OUT] [SEEDS...]   (defaults: build/release/evowalk,
# out/seed_study, seeds 1 2 3 4 5)
set -euo pipefail
evowalk=${1:-build/release/evowalk}
out=${2:-out/seed_study}
shift $(( $# > 2 ? 2 : $# )) || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3 4 5)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
mkdir -p "$out"

printf '%-6s %-8s %-12s %-12s %-10s %-10s %-10s %-8s\n' seed reached generations evaluations best wall_s overhead peak_mb
walls=()
for s in "${seeds[@]}"; do
  json="$out/seed-$s.summary.json"
  if ! output=$("$evowalk" run "$here/../seed.toml" --quiet --restart --out "$out" \
      --set run.seed="$s" --set run.name="seed-$s" --summary-json "$json" 2>&1); then
    echo "$output" >&2
    exit 1
  fi
  reached=no
  [ "$(summary "$json" threshold_reached)" = true ] && reached=yes
  wall=$(summary "$json" wall_seconds .1f)
  printf '%-6s %-8s %-12s %-12s %-10s %-10s %-10s %-8s\n' "$s" "$reached" \
    "$(summary "$json" generations)" "$(summary "$json" evaluations)" \
    "$(summary "$json" best_fitness .6f)" "$wall" "$(summary "$json" overhead_fraction .2%)" \
    "$(summary "$json" peak_memory_mb .1f)"
  walls+=("$wall")
done
echo "median wall time: $(median "${walls[@]}") s"
