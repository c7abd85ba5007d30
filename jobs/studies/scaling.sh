#!/usr/bin/env bash
# Scaling and overhead of the island model on this machine, each figure the median of REPEATS
# runs, each ratio paired within one repetition (the machines are shared and noisy):
#   weak scaling   R = 1 and 2 ranks, one island per rank, one thread each: efficiency is the
#                  steps/s on 2 ranks over twice the steps/s on 1 (goal >= 0.9)
#   hybrid         2 islands on 2 ranks x 1 thread and on 1 rank x 2 threads: wall-time ratio
#                  from the steps/s of each (goal within 5%)
#   overhead       8 islands x 30 on 2 ranks, migrating every generation: migration + gather +
#                  log write as a share of wall time (goal <= 1%), bytes gathered per generation
#                  and the time per collective
# Every figure is read from the run's JSON summary (evowalk run --summary-json).
# Usage: jobs/studies/scaling.sh [EVOWALK] [OUT] [REPEATS]
#   (defaults: build/release/evowalk, out/scaling, 3)
set -euo pipefail
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/scaling}
repeats=${3:-3}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpirun=(mpirun --oversubscribe --bind-to none)
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
mkdir -p "$out"

# The same work on every island: 30 walkers whose episodes all last the full 5 s (no progress
# rule, a target no walker reaches), 10 generations, a threshold no run reaches. Real searches
# also wait for their slowest island (uneven episode lengths); the overhead line reports that.
generations=10
common=(--quiet --restart --set ga.population=30 --set sim.max_time=5 --set sim.progress_window=0
        --set fitness.target_distance=1000 --set run.generations=$generations
        --set run.fitness_threshold=2 --set islands.interval=1)

# run NAME RANKS THREADS ISLANDS: runs one and prints the path of its JSON summary.
run() {
  local name=$1 ranks=$2 threads=$3 islands=$4 output
  local json="$out/$name.summary.json"
  if ! output=$(OMP_NUM_THREADS=$threads "${mpirun[@]}" -n "$ranks" "$evowalk" run \
      "$here/../quickstart.toml" --out "$out" --set run.name="$name" --set islands.count="$islands" \
      --set parallel.threads="$threads" --summary-json "$json" "${common[@]}" 2>&1); then
    echo "scaling.sh: run $name failed:" >&2
    echo "$output" >&2
    return 1
  fi
  echo "$json"
}

rate1=() rate2=() rank2=() thread2=() weak=() hybrid=() share=() bytes=() gather=() write=() imbalance=() gen=()
for r in $(seq 1 "$repeats"); do
  one=$(run weak1 1 1 1)
  two=$(run weak2 2 1 2)
  s1=$(summary "$one" steps_per_second .0f)
  s2=$(summary "$two" steps_per_second .0f)
  weak+=("$(calc 'b / (2 * a)' a="$s1" b="$s2")")
  rate1+=("$s1") rate2+=("$s2")

  ranks=$(run hybrid_r2 2 1 2)
  threads=$(run hybrid_t2 1 2 2)
  # The same work both ways: the ratio of the rates is the inverse ratio of the wall times.
  w1=$(summary "$ranks" steps_per_second .0f)
  w2=$(summary "$threads" steps_per_second .0f)
  hybrid+=("$(calc 'b / a' a="$w1" b="$w2")")
  rank2+=("$w1") thread2+=("$w2")

  eight=$(run overhead8x30 2 1 8)
  share+=("$(calc '100 * f' f="$(summary "$eight" communication_fraction)")")
  bytes+=("$(calc 'b / g / 1000' b="$(summary "$eight" gathered_bytes)" g=$generations)")
  gather+=("$(summary "$eight" per_generation_ms.gather .3f)")
  write+=("$(summary "$eight" per_generation_ms.write .2f)")
  imbalance+=("$(summary "$eight" per_generation_ms.waiting .2f)")
  gen+=("$(calc '1000 * w / g' w="$(summary "$eight" wall_seconds)" g=$generations)")
  echo "repeat $r: weak ${weak[-1]} (steps/s $s1 vs $s2), hybrid ${hybrid[-1]} (steps/s $w1 vs $w2)," \
       "8x30 overhead ${share[-1]}%" >&2
done

echo "figure                                          median    (runs)"
printf '%-47s %-9s (%s)\n' "weak scaling efficiency, 1 -> 2 ranks" "$(median "${weak[@]}")" "${weak[*]}"
printf '%-47s %-9s (%s)\n' "hybrid wall time, 2 ranks x 1 / 1 rank x 2" "$(median "${hybrid[@]}")" "${hybrid[*]}"
printf '%-47s %-9s (steps/s %s vs %s)\n' "weak scaling, ratio of the median rates" \
  "$(calc 'b / (2 * a)' a="$(median "${rate1[@]}")" b="$(median "${rate2[@]}")")" \
  "$(median "${rate1[@]}")" "$(median "${rate2[@]}")"
printf '%-47s %-9s (steps/s %s vs %s)\n' "hybrid, ratio of the median rates" \
  "$(calc 'b / a' a="$(median "${rank2[@]}")" b="$(median "${thread2[@]}")")" \
  "$(median "${rank2[@]}")" "$(median "${thread2[@]}")"
printf '%-47s %-9s (%s)\n' "8x30: migration + gather + write, % of wall" "$(median "${share[@]}")" "${share[*]}"
printf '%-47s %-9s (%s)\n' "8x30: generation wall time, ms" "$(median "${gen[@]}")" "${gen[*]}"
printf '%-47s %-9s (%s)\n' "8x30: gathered per generation per rank, kB" "$(median "${bytes[@]}")" "${bytes[*]}"
printf '%-47s %-9s (%s)\n' "8x30: gather per generation (3 collectives), ms" "$(median "${gather[@]}")" "${gather[*]}"
printf '%-47s %-9s (%s)\n' "8x30: log write per generation, ms" "$(median "${write[@]}")" "${write[*]}"
printf '%-47s %-9s (%s)\n' "8x30: waiting for the slowest rank, ms" "$(median "${imbalance[@]}")" "${imbalance[*]}"
