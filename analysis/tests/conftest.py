"""Fixtures: the evowalk binary, a small real run made with it, and the command line in-process."""

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPOSITORY))

from analysis.cli import main  # noqa: E402

QUICKSTART = REPOSITORY / "jobs" / "quickstart.toml"
TINY_SWEEP = REPOSITORY / "jobs" / "tiny_sweep.toml"
# Two islands of 8, migrating every generation, 5 s episodes; the threshold is above the highest
# fitness (1), so the run goes through all its generations.
SMALL = {
    "ga.population": 8,
    "ga.elitism": 1,
    "sim.max_time": 5,
    "islands.count": 2,
    "islands.interval": 1,
    "run.fitness_threshold": 2,
}
SMALL_GENERATIONS = 4


def settings(**overrides):
    """--set arguments for SMALL with `overrides` (dotted keys with "__" for ".")."""
    values = {**SMALL, **{k.replace("__", "."): v for k, v in overrides.items()}}
    return [arg for key, value in values.items() for arg in ("--set", f"{key}={value}")]


def pytest_configure(config):
    binary = os.environ.get("EVOWALK") or str(REPOSITORY / "build" / "release" / "evowalk")
    if not os.access(binary, os.X_OK):
        source = "$EVOWALK" if os.environ.get("EVOWALK") else "$EVOWALK is unset"
        raise pytest.UsageError(
            f"no evowalk binary at {binary} ({source}): build it or set EVOWALK to one"
        )
    # The commands under test find the binary the same way.
    os.environ["EVOWALK"] = binary


@pytest.fixture(scope="session")
def evowalk():
    return Path(os.environ["EVOWALK"])


@pytest.fixture(scope="session")
def small_run(evowalk, tmp_path_factory):
    """A finished run of SMALL_GENERATIONS generations: its run.h5 (do not modify it)."""
    out = tmp_path_factory.mktemp("runs")
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=small",
        "--set", f"run.generations={SMALL_GENERATIONS}", *settings(),
    )  # fmt: skip
    return out / "small" / "run.h5"


def run_evowalk(evowalk, *args):
    done = subprocess.run([str(evowalk), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"evowalk {' '.join(map(str, args))}: {done.stderr}"
    return done


@dataclass
class Result:
    code: int
    out: str
    err: str


@pytest.fixture
def cli(capsys):
    """Runs `python3 -m analysis ARGS` in this process: Result(code, stdout, stderr)."""

    def run(*args):
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return Result(code, out, err)

    return run


def analysis_process(*args, **kwargs):
    """Runs `python3 -m analysis ARGS` as its own process from the repository root."""
    return subprocess.run(
        [sys.executable, "-m", "analysis", *map(str, args)],
        cwd=REPOSITORY, capture_output=True, text=True, **kwargs,
    )  # fmt: skip


def png_size(path_or_bytes):
    """(width, height) from a PNG's header."""
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
