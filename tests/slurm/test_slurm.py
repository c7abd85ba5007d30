"""jobs/slurm/*.sbatch on a real Slurm of two nodes (two hosts made of network namespaces on this
machine): runs with srun and with mpirun on one node and across both, the USR1 stop with requeue
and resume, cancellation and other SIGTERMs, bad submissions, and a sweep as a job array. The
two-rank jobs put a rank on each node.

Every finished log is compared, bit for bit, with an uninterrupted run of the same job made
outside Slurm: the same job gives the same log whatever the ranks, threads and interruptions.
"""

import json
import os

import h5py
import pytest
from slurm_support import (PATH, QUICKSTART, RUN_SBATCH, SWEEP_SBATCH, TINY_SWEEP,
                           assert_same_run, generations_printed, poll, read_status, resumed_after,
                           run_evowalk, settings)

# Six generations of two islands of eight, 5 s episodes: about a second of work. The threshold is
# above the highest fitness (1), so the run goes through every generation.
SMALL = {
    "run.generations": 6,
    "ga.population": 8,
    "ga.elitism": 1,
    "sim.max_time": 5,
    "run.fitness_threshold": 2,
    "islands.count": 2,
}
# Long enough (several seconds) to be signalled after its first generation and still be running.
LONG = {**SMALL, "run.generations": 10, "ga.population": 12}
# Generations of about a second and a half on two ranks of an idle two-core machine (two islands
# of 40, episodes of up to 10 s; several seconds on a loaded one), so that a SIGTERM sent as soon
# as the first is logged comes while the second is in progress, over a second before its end: a
# launcher that kills the ranks (mpirun does within half a second) loses it. Well within the test
# cluster's KillWait (30 s). The stop comes after the second generation; the third is left for
# the resumption.
SLOW = {**SMALL, "run.generations": 3, "ga.population": 40, "sim.max_time": 10}
# The point directories of jobs/tiny_sweep.toml, in the order of their indices.
SWEEP_POINTS = [f"mutation_rate={rate},population={population},repeat={repeat}"
                for rate in ("0.05", "0.2") for population in (6, 8) for repeat in (0, 1)]
# The tiny sweep's points, made long enough to be signalled, as LONG is.
SWEEP_LONG = {"run.generations": 10}


@pytest.fixture(scope="session")
def reference(evowalk, tmp_path_factory):
    """reference(job, values, *extra) -> run.h5 of the job run once, uninterrupted, outside
    Slurm (cached for the session)."""
    made = {}

    def make(job, values, *extra):
        key = (str(job), tuple(sorted(values.items())), extra)
        if key not in made:
            out = tmp_path_factory.mktemp("reference")
            done = run_evowalk(evowalk, "run", job, "--out", out, "--quiet", *settings(values),
                               *extra)
            assert done.returncode == 0, done.stderr
            made[key] = next(out.rglob("run.h5"))
        return made[key]

    return make


def outcome(record):
    """A finished job's state, exit code (code:signal) and number of requeues."""
    return record.get("JobState"), record.get("ExitCode"), record.get("Restarts")


def provenance(path):
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        return json.loads(f["provenance"][()])


def wait_for_generation(cluster, job_id, log, generation, output):
    """Waits until the running job has logged `generation` generations; fails at once if the job
    ends first."""

    def logged():
        if read_status(log)[1] >= generation:
            return True
        records = cluster.jobs(job_id)
        if records and records[0].get("JobState") not in {"PENDING", "RUNNING", "CONFIGURING"}:
            pytest.fail(f"job {job_id} ended before generation {generation}:\n"
                        + cluster.describe(job_id, output))
        return False

    poll(logged, 90, f"{log} to log {generation} generation(s)",
         describe=lambda: cluster.describe(job_id, output))


def wall_seconds(path):
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        return f["generation/wall_seconds"][()]


def stop_requeue_resume(cluster, job_id, target, log, total, output):
    """Signals the running job as #SBATCH --signal=B:USR1@120 does (USR1 to the batch shell
    only), then follows it through its requeue to the end. Returns the generation it stopped at.
    """
    wait_for_generation(cluster, job_id, log, 1, output)
    cluster.command("scancel", "--batch", "--signal=USR1", target)

    def requeued():
        state, _, restarts = outcome((cluster.jobs(job_id) or [{}])[0])
        return (state, restarts) == ("PENDING", "1")

    poll(requeued, 60, f"job {job_id} to be requeued",
         describe=lambda: cluster.describe(job_id, output))
    # While it waits to start again, its log is stopped part way.
    status, stopped_at = read_status(log)
    assert status == "stopped" and 1 <= stopped_at < total, (status, stopped_at)
    before = wall_seconds(log)[:stopped_at]

    [record] = cluster.wait_finished(job_id, 180, output)
    why = cluster.describe(job_id, output)
    assert outcome(record) == ("COMPLETED", "0:0", "1"), why
    assert read_status(log) == ("complete", total), why
    # The generations logged before the stop were kept, not run again: their timings, which no
    # rerun could reproduce, are still those of the first start.
    assert wall_seconds(log)[:stopped_at].tobytes() == before.tobytes(), why
    return stopped_at


@pytest.mark.parametrize("launcher, cpus, nodes",
                         [("srun", 2, 1), ("mpirun", 1, 1), ("srun", 1, 2), ("mpirun", 2, 2)])
def test_run_sbatch_completes_a_two_rank_run(cluster, reference, tmp_path, launcher, cpus, nodes):
    out, output = tmp_path / "out", tmp_path / "job.out"
    job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, "--quiet", *settings(SMALL)],
                         [*cluster.two_ranks(nodes, cpus), f"--output={output}"],
                         EVOWALK_LAUNCHER=launcher)
    [record] = cluster.wait_finished(job, 120, output)
    why = cluster.describe(job, output)
    assert outcome(record) == ("COMPLETED", "0:0", "0"), why
    log = out / "quickstart" / "run.h5"
    assert read_status(log) == ("complete", SMALL["run.generations"]), why
    # Two MPI ranks, one OpenMP thread per CPU of --cpus-per-task, on one node or on both.
    ran = provenance(log)
    assert (ran["ranks"], ran["threads"]) == (2, cpus), why
    expected_hosts = cluster.nodes if nodes == 2 else [record["BatchHost"]]
    assert sorted(ran["hosts"]) == sorted(expected_hosts), why
    assert_same_run(reference(QUICKSTART, SMALL), log)


@pytest.mark.parametrize("launcher", ["srun", "mpirun"])
def test_usr1_stops_requeues_and_resumes(cluster, reference, tmp_path, launcher):
    out, output = tmp_path / "out", tmp_path / "job.out"
    log = out / "quickstart" / "run.h5"
    total = LONG["run.generations"]
    job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, *settings(LONG)],
                         [*cluster.two_ranks(), f"--output={output}"],
                         EVOWALK_LAUNCHER=launcher)
    stopped_at = stop_requeue_resume(cluster, job, job, log, total, output)
    text = output.read_text()
    why = cluster.describe(job, output)
    # One output file over both starts (--open-mode=append), each generation printed once.
    assert resumed_after(text, log) == stopped_at, why
    assert generations_printed(text, total) == list(range(1, total + 1)), why
    assert_same_run(reference(QUICKSTART, LONG), log)


def signal_mid_generation(cluster, job_id, log, output, *scancel):
    """Waits for the running job to log its first generation, then at once (while the next one
    is in progress) runs scancel with the given options on it. Returns the number of generations
    logged before the signal."""
    wait_for_generation(cluster, job_id, log, 1, output)
    logged = read_status(log)[1]
    cluster.command("scancel", *scancel, job_id)
    return logged


def assert_stopped_after(log, logged, total, why):
    """The run stopped gracefully at the signal: the log is stopped (killed ranks leave it
    running) and holds every generation logged before the signal; the one being evaluated was
    given up, to be run again on resume (or logged, if its evaluation was over). Returns its
    number of generations."""
    status, generations = read_status(log)
    assert status == "stopped", f"log {status} after {generations} generations\n{why}"
    assert logged <= generations < total, f"{logged} generations before the signal, " \
        f"{generations} after\n{why}"
    return generations


@pytest.mark.parametrize("launcher", ["srun", "mpirun"])
def test_scancel_stops_the_run_and_does_not_requeue(cluster, evowalk, reference, tmp_path,
                                                     launcher):
    out, output = tmp_path / "out", tmp_path / "job.out"
    log = out / "quickstart" / "run.h5"
    total = SLOW["run.generations"]
    args = [QUICKSTART, "--out", out, *settings(SLOW)]
    job = cluster.sbatch(RUN_SBATCH, args, [*cluster.two_ranks(), f"--output={output}"],
                         EVOWALK_LAUNCHER=launcher)
    # SIGTERM to every process of the job: the batch shell, the launcher and the ranks.
    logged = signal_mid_generation(cluster, job, log, output)
    [record] = cluster.wait_finished(job, 60, output)
    why = cluster.describe(job, output)
    state, _, restarts = outcome(record)
    assert (state, restarts) == ("CANCELLED", "0"), why
    stopped_at = assert_stopped_after(log, logged, total, why)
    # The same command, outside Slurm, resumes the run after the generations it logged and ends
    # with the bits of the run that was never interrupted.
    resumed = run_evowalk(evowalk, "run", *args)
    text = resumed.stdout + resumed.stderr
    assert resumed.returncode == 0, text
    assert resumed_after(text, log) == stopped_at, text
    assert generations_printed(text, total) == list(range(stopped_at + 1, total + 1)), text
    assert read_status(log) == ("complete", total)
    assert_same_run(reference(QUICKSTART, SLOW), log)


@pytest.mark.parametrize("launcher", ["srun", "mpirun"])
def test_term_to_the_batch_shell_alone_stops_the_run(cluster, tmp_path, launcher):
    """A SIGTERM to the batch shell only (scancel --batch --signal=TERM): the script passes a
    stop on to the launcher as USR1, which srun and mpirun forward to the ranks (a TERM, both
    would answer by killing them). Not a cancellation: the job ends when the run has stopped."""
    out, output = tmp_path / "out", tmp_path / "job.out"
    log = out / "quickstart" / "run.h5"
    job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, *settings(SLOW)],
                         [*cluster.two_ranks(), f"--output={output}"], EVOWALK_LAUNCHER=launcher)
    logged = signal_mid_generation(cluster, job, log, output, "--batch", "--signal=TERM")
    [record] = cluster.wait_finished(job, 60, output)
    why = cluster.describe(job, output)
    # A TERM asks for a stop without requeue; evowalk's exit status is the job's.
    assert outcome(record) == ("COMPLETED", "0:0", "0"), why
    assert_stopped_after(log, logged, SLOW["run.generations"], why)


# Generations of hours: two islands of 500 walkers, an hour of simulated time each, the progress
# rule off.
HOURS = {**SMALL, "ga.population": 500, "sim.max_time": 3600, "sim.progress_window": 0}


@pytest.mark.parametrize("launcher", ["srun", "mpirun"])
@pytest.mark.parametrize("how", ["scancel", "USR1 to the batch shell"])
def test_a_stop_ends_a_generation_of_hours_at_once(cluster, tmp_path, launcher, how):
    """scancel (SIGTERM to every process of the job) or the pre-timeout USR1 while generation 0,
    which would take hours, is being evaluated: the ranks give it up, the log is stopped with no
    generation, and the job ends long before the generation could (scancel: CANCELLED; USR1:
    requeued, then cancelled here)."""
    out, output = tmp_path / "out", tmp_path / "job.out"
    log = out / "quickstart" / "run.h5"
    job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, *settings(HOURS)],
                         [*cluster.two_ranks(), f"--output={output}"], EVOWALK_LAUNCHER=launcher)
    poll(lambda: log.exists(), 90, f"{log} to be created",
         describe=lambda: cluster.describe(job, output))
    if how == "scancel":
        cluster.command("scancel", job)
        [record] = cluster.wait_finished(job, 60, output)
        why = cluster.describe(job, output)
        assert outcome(record)[0] == "CANCELLED", why
    else:
        cluster.command("scancel", "--batch", "--signal=USR1", job)
        poll(lambda: "given up" in output.read_text(), 60, "the run to give its generation up",
             describe=lambda: cluster.describe(job, output))
        poll(lambda: read_status(log)[0] == "stopped", 30, "the log to be marked stopped",
             describe=lambda: cluster.describe(job, output))
        cluster.command("scancel", job)
        cluster.wait_finished(job, 60, output)
        why = cluster.describe(job, output)
    # Killed ranks would leave it running.
    assert read_status(log) == ("stopped", 0), why
    assert "generation 0 was being evaluated when the stop came: given up" in output.read_text(), \
        why


def test_mpirun_without_perl_warns_and_runs(cluster, tmp_path):
    """Where perl is missing, mpirun cannot be started with SIGTERM blocked: the script says so
    and runs it as it is. (A perl that fails stands in for none: the script tries it the same
    way.)"""
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "perl").write_text("#!/bin/sh\nexit 127\n")
    (fake / "perl").chmod(0o755)
    out, output = tmp_path / "out", tmp_path / "job.out"
    values = {**SMALL, "run.generations": 2}
    job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, "--quiet", *settings(values)],
                         [*cluster.two_ranks(), f"--output={output}"], EVOWALK_LAUNCHER="mpirun",
                         PATH=os.pathsep.join([str(fake), PATH]))
    [record] = cluster.wait_finished(job, 120, output)
    why = cluster.describe(job, output)
    assert outcome(record) == ("COMPLETED", "0:0", "0"), why
    warning = "run.sbatch: warning: no perl to start mpirun with SIGTERM blocked"
    assert warning in output.read_text(), why
    assert read_status(out / "quickstart" / "run.h5") == ("complete", 2), why


@pytest.mark.skipif(os.environ.get("EVOWALK_SLURM_SLOW") != "1",
                    reason="reaching a time limit takes 60 to 90 s: EVOWALK_SLURM_SLOW=1 runs it")
def test_time_limit_stops_the_run(cluster, tmp_path):
    """The time limit's SIGTERM (to every process of the job, as scancel's), with srun and with
    mpirun side by side. The limit is a minute, which the controller, checking every 30 s, acts
    on 60 to 90 s after the start. The script's warning (USR1@120) would come at once under such
    a limit and requeue the job: --signal=B:CONT@1, harmless to the shell, replaces it."""
    jobs = {}
    for launcher in ("srun", "mpirun"):
        out, output = tmp_path / launcher, tmp_path / f"{launcher}.out"
        # Far more generations than fit in 90 s: the limit ends the run, not its last generation.
        values = {**SLOW, "run.generations": 1000}
        job = cluster.sbatch(RUN_SBATCH, [QUICKSTART, "--out", out, *settings(values)],
                             [*cluster.two_ranks(), "--time=1", "--signal=B:CONT@1",
                              f"--output={output}"], EVOWALK_LAUNCHER=launcher)
        jobs[launcher] = job, out / "quickstart" / "run.h5", output
    for launcher, (job, log, output) in jobs.items():
        [record] = cluster.wait_finished(job, 150, output)
        why = cluster.describe(job, output)
        state, _, restarts = outcome(record)
        assert (state, restarts) == ("TIMEOUT", "0"), why
        # Killed ranks would leave it running, and lose the generation in progress.
        status, generations = read_status(log)
        assert status == "stopped" and generations >= 1, (status, generations, why)


BAD_SUBMISSIONS = {
    "bad job key": (RUN_SBATCH, ["--set", "ga.population=-1"], {}, [], "ga.population"),
    "no binary": (RUN_SBATCH, [], {"EVOWALK": "/nonexistent/evowalk"}, [], "no evowalk binary"),
    "unknown launcher": (RUN_SBATCH, [], {"EVOWALK_LAUNCHER": "pbsdsh"}, [],
                         "expected srun, mpirun or none"),
    "sweep without --array": (SWEEP_SBATCH, [], {}, [], "not an array task"),
}


@pytest.mark.parametrize("case", list(BAD_SUBMISSIONS))
def test_bad_submission_fails_with_its_reason(cluster, tmp_path, case):
    script, extra, env, options, message = BAD_SUBMISSIONS[case]
    output = tmp_path / "job.out"
    job = cluster.sbatch(script, [QUICKSTART, "--out", tmp_path / "out", *extra],
                         [*options, f"--output={output}"], **env)
    [record] = cluster.wait_finished(job, 60, output)
    why = cluster.describe(job, output)
    assert outcome(record) == ("FAILED", "2:0", "0"), why
    assert message in output.read_text(), why


def test_sweep_array_runs_every_point(cluster, evowalk, reference, tmp_path):
    # As the README and docs/guide.md size the array: one task per point that evowalk counts.
    counted = run_evowalk(evowalk, "check", TINY_SWEEP, "--count-points")
    assert counted.returncode == 0, counted.stderr
    count = int(counted.stdout.strip())
    assert count == len(SWEEP_POINTS), counted.stdout
    out = tmp_path / "out"
    # As documented: one array task per point, at most four at once.
    job = cluster.sbatch(SWEEP_SBATCH, [TINY_SWEEP, "--out", out, "--quiet"],
                         [f"--array=0-{count - 1}%4", "--ntasks=1", "--cpus-per-task=1",
                          f"--output={tmp_path}/sweep-%A_%a.out"])
    records = cluster.wait_finished(job, 180)
    why = cluster.describe(job, *sorted(tmp_path.glob("sweep-*.out")))
    assert sorted(int(r["ArrayTaskId"]) for r in records) == list(range(count)), why
    assert all(outcome(r) == ("COMPLETED", "0:0", "0") for r in records), why
    # Four tasks at once, each to the least loaded node: every node ran some.
    assert {r["BatchHost"] for r in records} == set(cluster.nodes), why
    sweep = out / "tiny_sweep"
    for point in SWEEP_POINTS:
        assert read_status(sweep / point / "run.h5") == ("complete", 3), f"{point}\n{why}"
    # The tasks share the manifest; the last one to finish must leave every point complete.
    manifest = json.loads((sweep / "manifest.json").read_text())
    listed = {p["path"]: p["status"] for p in manifest["points"]}
    assert listed == dict.fromkeys(SWEEP_POINTS, "complete"), manifest
    # Point 0 as an array task holds the same bits as point 0 run by itself outside Slurm.
    assert_same_run(reference(TINY_SWEEP, {}, "--only-point", "0"),
                    sweep / SWEEP_POINTS[0] / "run.h5")


def test_sweep_array_task_requeues_and_resumes(cluster, reference, tmp_path):
    out = tmp_path / "out"
    log = out / "tiny_sweep" / SWEEP_POINTS[0] / "run.h5"
    job = cluster.sbatch(SWEEP_SBATCH, [TINY_SWEEP, "--out", out, *settings(SWEEP_LONG)],
                         ["--array=0", *cluster.two_ranks(),
                          f"--output={tmp_path}/sweep-%A_%a.out"])
    output = tmp_path / f"sweep-{job}_0.out"
    stop_requeue_resume(cluster, job, f"{job}_0", log, SWEEP_LONG["run.generations"], output)
    assert_same_run(reference(TINY_SWEEP, SWEEP_LONG, "--only-point", "0"), log)
