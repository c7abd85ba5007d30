#!/usr/bin/env bash
# One evowalk run as a Slurm batch job that survives its time limit: Slurm warns the script two
# minutes before the end, evowalk stops within seconds, the script requeues the
# job, and the requeued job resumes from the log. See jobs/slurm/README.md.
#
#   sbatch jobs/slurm/run.sbatch JOB.toml [--out DIR] [--set KEY=VALUE]... [other run options]
#
# Environment: EVOWALK (the binary), EVOWALK_LAUNCHER (srun, mpirun or none; default srun),
# EVOWALK_LAUNCHER_ARGS (extra launcher options, split on spaces).
#
#SBATCH --job-name=evowalk
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --signal=B:USR1@120
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=%x-%j.out
set -euo pipefail

if (($# < 1)); then
  echo "run.sbatch: usage: sbatch run.sbatch JOB.toml [evowalk run options]" >&2
  exit 2
fi

# sbatch runs a copy of this script from Slurm's spool, so paths are relative to the submit
# directory (the working directory), never to the script.
find_evowalk() {
  if [[ -n ${EVOWALK:-} ]]; then
    echo "$EVOWALK"
  elif command -v evowalk >/dev/null; then
    command -v evowalk
  else
    echo "${SLURM_SUBMIT_DIR:-.}/build/release/evowalk"
  fi
}
evowalk=$(find_evowalk)
if [[ ! -x $evowalk ]]; then
  echo "run.sbatch: no evowalk binary at '$evowalk': set EVOWALK, put evowalk on PATH," \
    "or build it in \$SLURM_SUBMIT_DIR/build/release" >&2
  exit 2
fi

# One OpenMP thread per CPU Slurm gave each task.
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# Cluster file systems (Lustre, NFS) often refuse flock; HDF5 then carries on without it.
export HDF5_USE_FILE_LOCKING=BEST_EFFORT
if [[ $(id -u) -eq 0 ]]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi

read -r -a launcher_args <<<"${EVOWALK_LAUNCHER_ARGS:-}"
case ${EVOWALK_LAUNCHER:-srun} in
  srun) launch=(srun --mpi=pmix --kill-on-bad-exit=1 "${launcher_args[@]}") ;;
  # mpirun reads the task count and hosts from the allocation; OpenMP threads must not be
  # pinned to the one core Open MPI would bind each rank to.
  mpirun) launch=(mpirun --bind-to none "${launcher_args[@]}") ;;
  none) launch=("${launcher_args[@]}") ;;
  *)
    echo "run.sbatch: EVOWALK_LAUNCHER='$EVOWALK_LAUNCHER': expected srun, mpirun or none" >&2
    exit 2
    ;;
esac

# scancel and the time limit send SIGTERM to every process of the job: this shell, the launcher
# and the ranks. evowalk stops within seconds by itself, so the launcher must not kill
# the ranks first. srun, told by the controller that the job ends, waits for them. Open MPI's
# mpirun answers a TERM by killing its ranks at once, losing the generation in progress, so it is
# started with SIGTERM blocked: it never acts on Slurm's TERM, and the ranks, which it starts
# with no signal blocked, still get theirs. Bash cannot block a signal for a command; perl can
# (perl-base is Essential on Debian). Across nodes, mpirun's remote daemons still get the TERM
# and kill their ranks: use srun there (see docs/guide.md, "Slurm").
block_term=()
if [[ ${EVOWALK_LAUNCHER:-srun} == mpirun ]]; then
  # Blocks SIGTERM, then runs its arguments as a command (exit 127 if it cannot, as bash would).
  with_term_blocked='use POSIX; sigprocmask(SIG_BLOCK, POSIX::SigSet->new(SIGTERM)) or die "$!\n";
    if (@ARGV) { exec {$ARGV[0]} @ARGV; print STDERR "$ARGV[0]: $!\n"; exit 127 }'
  if perl -e "$with_term_blocked" 2>/dev/null; then
    block_term=(perl -e "$with_term_blocked" --)
  else
    echo "run.sbatch: warning: no perl to start mpirun with SIGTERM blocked: scancel and the" \
      "time limit will make mpirun kill the ranks, losing the generation in progress (the run" \
      "resumes from the one before). Install perl, or use EVOWALK_LAUNCHER=srun." >&2
  fi
fi

# The pre-timeout USR1 (B: sends it to this shell only) asks for a stop and a requeue; a TERM
# (scancel, the time limit itself) asks for a stop only. Either way the launcher gets USR1,
# which srun and mpirun pass to every rank: evowalk then stops within seconds and exits 0.
# Never TERM: srun and mpirun both answer it by killing the ranks. (Under scancel the ranks get
# Slurm's TERM as well; a second stop request changes nothing.)
stop_requested=0
cancelled=0
launcher_pid=""
stop_launcher() { [[ -z $launcher_pid ]] || kill -USR1 "$launcher_pid" 2>/dev/null || :; }
trap 'stop_requested=1; stop_launcher' USR1
trap 'cancelled=1; stop_launcher' TERM

echo "run.sbatch: job ${SLURM_JOB_ID:-?} restart ${SLURM_RESTART_COUNT:-0}" \
  "on ${SLURMD_NODENAME:-$(uname -n)}:" \
  "${launch[*]:+${launch[*]} }$evowalk run $*${block_term[*]:+ (mpirun with SIGTERM blocked)}" >&2
# In the background, because bash runs traps only between commands: a foreground launcher would
# hold the signal back until it exited.
"${block_term[@]}" "${launch[@]}" "$evowalk" run "$@" &
launcher_pid=$!
while :; do
  status=0
  wait "$launcher_pid" || status=$?
  # A trapped signal ends wait early (status > 128) while the launcher is still running.
  kill -0 "$launcher_pid" 2>/dev/null || break
done

if ((stop_requested && !cancelled)); then
  echo "run.sbatch: stopped on request (launcher exit $status); requeueing job $SLURM_JOB_ID" >&2
  scontrol requeue "$SLURM_JOB_ID"
  exit 0
fi
exit "$status"
