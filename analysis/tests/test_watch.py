"""`watch` follows a run while evowalk writes it, and load_run reads such a live log."""

import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from analysis import load_run
from conftest import QUICKSTART, REPOSITORY, png_size, settings

LIVE_GENERATIONS = 10


@pytest.fixture
def live_run(evowalk, tmp_path):
    """A run being written (fixed 3 s episodes), held stopped (SIGSTOP) once its log exists."""
    process = subprocess.Popen(
        [str(evowalk), "run", str(QUICKSTART), "--out", str(tmp_path), "--quiet",
         "--set", "run.name=live", "--set", f"run.generations={LIVE_GENERATIONS}",
         *settings(sim__max_time=3, sim__progress_window=0)],
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    log = tmp_path / "live" / "run.h5"
    deadline = time.monotonic() + 30
    while not log.exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    process.send_signal(signal.SIGSTOP)
    assert log.exists(), "evowalk did not create the log"
    yield process, log
    process.send_signal(signal.SIGCONT)
    if process.poll() is None:
        process.kill()
    process.wait()


def test_watch_text_follows_a_live_run(live_run, cli):
    process, log = live_run
    early = load_run(log)
    assert early.status == "running" and early.generations < LIVE_GENERATIONS
    assert early.fitness.shape[0] == early.generations
    with h5py.File(log, "r", libver="latest", swmr=True) as f:
        logged = f["population/fitness"][: early.generations]
    assert np.array_equal(early.fitness.values, logged)

    impatient = cli("watch", log, "--text", "--interval", 0.05, "--timeout", 0.1)
    assert impatient.code == 1
    assert f"{log}: still running after 0.1 s (--timeout)" in impatient.err

    watcher = subprocess.Popen(
        [sys.executable, "-m", "analysis", "watch", str(log), "--text", "--interval", "0.05",
         "--timeout", "120"],
        cwd=REPOSITORY, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    first = watcher.stdout.readline()
    # The watcher has looked at the log: let the run go on.
    process.send_signal(signal.SIGCONT)
    # Read through the same buffered stream as the first line (communicate() would skip what
    # that stream has buffered already).
    rest, err = watcher.stdout.read(), watcher.stderr.read()
    assert watcher.wait(timeout=120) == 0, err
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
