#!/usr/bin/env bash
# How much of the log's write the writer thread hides behind evaluation. 256 islands of 30
# walkers for 10 generations with 0.02 s episodes: a cheap evaluation, so that the log write is
# a large share of a generation, as it is at a thousand ranks. It runs on RANKS ranks of one
# thread each (2: every core of this 2-core machine evaluates, so the writer takes its time from
# them; 1: a core is free for the writer). Reports, per generation and as the median of REPEATS
# runs:
#   write (exposed)   the run loop's wait for the log: handing each generation to the writer,
#                     and at the end the wait for the last one to be written
#   writer            the writer thread's own time for those writes
#   hidden            writer - exposed: the write time no longer in the generation's wall time
# With BASELINE, an evowalk that still writes on the run loop's thread (6e72dbd or earlier), each
# repeat also runs it on the same job and reports its write time and the ratio of wall times,
# paired within the repeat (the machines are shared and noisy).
# Usage: jobs/studies/writer_overlap.sh [EVOWALK] [OUT] [REPEATS] [RANKS] [BASELINE]
#   (defaults: build/release/evowalk, out/writer_overlap, 3, 2, none)
set -euo pipefail
evowalk=$(realpath "${1:-build/release/evowalk}")
out=${2:-out/writer_overlap}
repeats=${3:-3}
ranks=${4:-2}
baseline=${5:+$(realpath "$5")}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
here=$(cd "$(dirname "$0")" && pwd)
source "$here/common.sh"
mkdir -p "$out"
generations=10
job=(--quiet --restart --set islands.count=256 --set ga.population=30 --set sim.max_time=0.02
     --set sim.progress_window=0 --set run.fitness_threshold=2 --set run.generations=$generations
     --set parallel.threads=1)

# run NAME BINARY [ARG...]: runs the job and prints the path of its JSON summary.
run() {
  local name=$1 binary=$2 output json="$out/$1.summary.json"
  shift 2
  if ! output=$(mpirun --oversubscribe --bind-to none -n "$ranks" "$binary" run \
      "$here/../quickstart.toml" --out "$out" --set run.name="$name" --summary-json "$json" \
      "${job[@]}" "$@" 2>&1); then
    echo "writer_overlap.sh: run $name failed:" >&2
    echo "$output" >&2
    return 1
  fi
  echo "$json"
}

# per_generation FILE: the wall time of a generation in ms.
per_generation() { calc '1000 * w / g' w="$(summary "$1" wall_seconds)" g=$generations; }

wall=() write=() writer=() hidden=() base_wall=() base_write=() ratio=()
for r in $(seq 1 "$repeats"); do
  # Rank 0 keeps evaluating its share: the writer thread is what is measured.
  s=$(run overlap "$evowalk" --set parallel.writer_rank=never)
  wall+=("$(per_generation "$s")")
  write+=("$(calc 'w + f / g' w="$(summary "$s" per_generation_ms.write)" \
             f="$(summary "$s" write_final_ms)" g=$generations)")
  writer+=("$(summary "$s" per_generation_ms.writer .2f)")
  hidden+=("$(calc 'b - a' a="${write[-1]}" b="${writer[-1]}")")
  line="repeat $r: wall ${wall[-1]} ms, write ${write[-1]} ms, writer ${writer[-1]} ms"
  if [[ -n $baseline ]]; then
    b=$(run inline "$baseline")
    base_wall+=("$(per_generation "$b")")
    base_write+=("$(summary "$b" per_generation_ms.write .2f)")
    ratio+=("$(calc 'a / b' a="${wall[-1]}" b="${base_wall[-1]}")")
    line+="; inline: wall ${base_wall[-1]} ms, write ${base_write[-1]} ms"
  fi
  echo "$line" >&2
done

echo "per generation                                   median    (runs)"
printf '%-48s %-9s (%s)\n' "wall time, ms" "$(median "${wall[@]}")" "${wall[*]}"
printf '%-48s %-9s (%s)\n' "log write exposed to the loop, ms" "$(median "${write[@]}")" "${write[*]}"
printf '%-48s %-9s (%s)\n' "writer thread's writes, ms" "$(median "${writer[@]}")" "${writer[*]}"
printf '%-48s %-9s (%s)\n' "hidden (writer - exposed), ms" "$(median "${hidden[@]}")" "${hidden[*]}"
if [[ -n $baseline ]]; then
  printf '%-48s %-9s (%s)\n' "inline writer: wall time, ms" "$(median "${base_wall[@]}")" "${base_wall[*]}"
  printf '%-48s %-9s (%s)\n' "inline writer: log write, ms" "$(median "${base_write[@]}")" "${base_write[*]}"
  printf '%-48s %-9s (%s)\n' "wall time, writer thread / inline" "$(median "${ratio[@]}")" "${ratio[*]}"
fi
