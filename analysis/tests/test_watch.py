"""`watch` follows a run while evowalk writes it, and load_run reads such a live log; a run whose
writer is gone (killed) ends the watch."""

import shutil
import signal
import subprocess
import sys
import time
from contextlib import ExitStack

import h5py
import numpy as np
import pytest

from analysis import load_run, report, writer_alive
from analysis.lock import lock_path
from conftest import (QUICKSTART, REPOSITORY, SMALL_GENERATIONS, kill_group, lock_holder,
                      png_size, settings, spawned)  # fmt: skip

LIVE_GENERATIONS = 10


def start_run(evowalk, out, generations, stack):
    """`evowalk run` of a live job (fixed 3 s episodes) in its own process group, until the
    block of `stack` ends; returns the process and the log once the log exists."""
    err = stack.enter_context(open(out / "evowalk.err", "w"))
    process = stack.enter_context(spawned(
        [evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=live",
         "--set", f"run.generations={generations}",
         *settings(sim__max_time=3, sim__progress_window=0)],
        stderr=err,
    ))  # fmt: skip
    log = out / "live" / "run.h5"
    deadline = time.monotonic() + 30
    while not log.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    return process, log


@pytest.fixture
def live_run(evowalk, tmp_path):
    """A run being written, held stopped (SIGSTOP) once its log exists. While evowalk does not
    lock its log yet (run.lock), a stand-in process holds the writer's lock for it."""
    with ExitStack() as stack:
        process, log = start_run(evowalk, tmp_path, LIVE_GENERATIONS, stack)
        process.send_signal(signal.SIGSTOP)
        assert log.exists(), "evowalk did not create the log"
        if writer_alive(log) is None:
            stack.enter_context(lock_holder(lock_path(log)))
        yield process, log
        process.send_signal(signal.SIGCONT)


def test_watch_text_follows_a_live_run(live_run, cli):
    process, log = live_run
    early = load_run(log)
    assert early.status == "running" and early.generations < LIVE_GENERATIONS
    assert early.writer is not None and not early.interrupted
    assert early.fitness.shape[0] == early.generations
    with h5py.File(log, "r", libver="latest", swmr=True) as f:
        logged = f["population/fitness"][: early.generations]
    assert np.array_equal(early.fitness.values, logged)

    impatient = cli("watch", log, "--text", "--interval", 0.05, "--timeout", 0.1)
    assert impatient.code == 1
    assert f"{log}: still running after 0.1 s (--timeout)" in impatient.err

    with spawned(
        [sys.executable, "-m", "analysis", "watch", log, "--text", "--interval", "0.05",
         "--timeout", "120"],
        cwd=REPOSITORY, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    ) as watcher:  # fmt: skip
        first = watcher.stdout.readline()
        # The watcher has looked at the log: let the run go on.
        process.send_signal(signal.SIGCONT)
        # Read through the same buffered stream as the first line (communicate() would skip what
        # that stream has buffered already); a hung watcher is killed by spawned's timeout.
        rest, err = watcher.stdout.read(), watcher.stderr.read()
        assert watcher.wait() == 0, err
    assert process.wait(timeout=60) == 0
    assert first.startswith(f"following {log}: running, ")
    assert int(first.split("running, ")[1].split()[0]) < LIVE_GENERATIONS
    lines = rest.splitlines()
    assert lines[0].split() == ["generation", "best", "best", "so", "far", "mean", "evaluations",
                                "wall", "s"]
    rows = [line.split() for line in lines[1:-1]]
    assert [int(row[0]) for row in rows] == list(range(LIVE_GENERATIONS))
    final = load_run(log)
    assert [float(row[1]) for row in rows] == pytest.approx(
        final.generation["best_fitness"].values, abs=5e-5
    )
    assert lines[-1] == f"{log}: complete after {LIVE_GENERATIONS} generations"


def test_watch_a_finished_run_draws_once(cli, small_run, tmp_path):
    out = tmp_path / "live.png"
    result = cli("watch", small_run, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert "complete, 4 of at most 4 generations" in result.out
    assert png_size(out)[0] > 0


def running_copy(small_run, tmp_path):
    """A copy of the small run's log that says it is still running (as a killed run's does)."""
    log = tmp_path / "run" / "run.h5"
    log.parent.mkdir()
    shutil.copyfile(small_run, log)
    with h5py.File(log, "r+") as f:
        f["status"][()] = b"running"
    return log


def interrupted_line(log, generations):
    return (
        f"{log}: interrupted after {generations} generations: the log says running, but no "
        f"process holds its lock ({lock_path(log)}); running the same evowalk command resumes it"
    )


def test_watch_waits_while_a_stand_in_writer_holds_the_lock_and_stops_once_it_is_killed(
    cli, small_run, tmp_path
):
    log = running_copy(small_run, tmp_path)
    with lock_holder(lock_path(log)) as writer:
        run = load_run(log)
        assert run.writer.pid == writer.pid and not run.interrupted
        assert dict(report.run_figures(run))["status"] == f"running (written by {run.writer})"
        waiting = cli("watch", log, "--text", "--interval", 0.05, "--timeout", 0.3)
        assert waiting.code == 1, waiting.out
        assert f"{log}: still running after 0.3 s (--timeout)" in waiting.err
        kill_group(writer)
        writer.wait()
        assert lock_path(log).exists()  # a killed writer leaves its lock file, unlocked
        result = cli("watch", log, "--text", "--interval", 0.05, "--timeout", 30)
    assert result.code == 0, result.err
    lines = result.out.splitlines()
    assert [int(line.split()[0]) for line in lines[2:-1]] == list(range(SMALL_GENERATIONS))
    assert lines[-1] == interrupted_line(log, SMALL_GENERATIONS)
    assert dict(report.run_figures(load_run(log)))["status"] == (
        "running, but no evowalk process is writing it: the run was interrupted; running the "
        "same evowalk command resumes it"
    )


def test_watch_stops_at_a_run_killed_with_kill_9(evowalk, cli, tmp_path):
    with ExitStack() as stack:
        process, log = start_run(evowalk, tmp_path, LIVE_GENERATIONS, stack)
        # Killed while it writes generation 1 or later.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and process.poll() is None:
            with h5py.File(log, "r", libver="latest", swmr=True) as f:
                if f["generations_completed"][()] >= 1:
                    break
            time.sleep(0.01)
        kill_group(process)
        assert process.wait() == -signal.SIGKILL
    killed = load_run(log)
    assert killed.status == "running" and 1 <= killed.generations < LIVE_GENERATIONS
    assert killed.writer is None and killed.interrupted
    result = cli("watch", log, "--text", "--interval", 0.05, "--timeout", 30)
    assert result.code == 0, result.err
    assert result.out.splitlines()[-1] == interrupted_line(log, killed.generations)
