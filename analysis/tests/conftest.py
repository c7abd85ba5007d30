"""Fixtures: the evowalk binary, a small real run made with it, the command line in-process, and
child processes that can never hang the suite."""

import os
import signal
import subprocess
import sys
import threading
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

REPOSITORY = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPOSITORY))

from analysis.cli import main  # noqa: E402

QUICKSTART = REPOSITORY / "jobs" / "quickstart.toml"
TINY_SWEEP = REPOSITORY / "jobs" / "tiny_sweep.toml"
# The tiny sweep's --set overrides in sweep_dir: shorter episodes (a quicker sweep), a second elite.
TINY_SWEEP_OVERRIDES = ["sim.max_time=2.5", "ga.elitism=2"]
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
# Seconds any process a test starts may take before it is killed with its process group.
PROCESS_TIMEOUT = 120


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


# Skips are never silent. Under EVOWALK_NO_SKIPS=1 (CI, which installs every package and runs as
# root: .ci/run) a skipped test fails, with the reason it gave. Otherwise a session that skipped
# any test, and failed none, exits with EVOWALK_SKIP_RETURN_CODE where that is set (CTest sets it
# and reports the test as skipped); pytest's -rs lists the skips either way.
_skipped = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    if report.skipped and not hasattr(report, "wasxfail"):
        if os.environ.get("EVOWALK_NO_SKIPS") == "1":
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
            report.outcome = "failed"
            report.longrepr = f"skipped, but EVOWALK_NO_SKIPS=1 allows no skip: {reason}"
        else:
            _skipped.append(item.nodeid)


def pytest_sessionfinish(session, exitstatus):
    code = os.environ.get("EVOWALK_SKIP_RETURN_CODE")
    if _skipped and exitstatus == 0 and code:
        session.exitstatus = int(code)


@pytest.fixture(scope="session")
def small_run(evowalk, tmp_path_factory):
    """A finished run of SMALL_GENERATIONS generations: its run.h5 (do not modify it)."""
    out = tmp_path_factory.mktemp("runs")
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=small",
        "--set", f"run.generations={SMALL_GENERATIONS}", *settings(),
    )  # fmt: skip
    return out / "small" / "run.h5"


# The scenario_run fixture's scenarios per evaluation and generations.
SCENARIOS = 3
SCENARIO_GENERATIONS = 2


@pytest.fixture(scope="session")
def drawn_damage_run(evowalk, tmp_path_factory):
    """SMALL with a short lower segment on a leg each of 3 redrawn scenarios draws ([damage]
    leg = "drawn"), 2 generations of 2 s episodes: a log with scenario/damaged_leg."""
    out = tmp_path_factory.mktemp("drawn_damage")
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=drawn",
        "--set", "run.generations=2", "--set", "scenarios.count=3",
        "--set", 'scenarios.mode="redrawn"', "--set", 'damage.kind="short"',
        "--set", 'damage.leg="drawn"', *settings(sim__max_time=2),
    )  # fmt: skip
    return out / "drawn" / "run.h5"


@pytest.fixture(scope="session")
def scenario_run(evowalk, tmp_path_factory):
    """A finished run of SMALL (2 islands of 8, 2 s episodes here) in which every walker is
    evaluated in SCENARIOS scenarios (a fixed set, frictions drawn from [0.6, 1.4], the mean
    their fitness), SCENARIO_GENERATIONS generations: a log with a scenario/ group."""
    out = tmp_path_factory.mktemp("scenarios")
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=scenarios",
        "--set", f"run.generations={SCENARIO_GENERATIONS}",
        "--set", f"scenarios.count={SCENARIOS}", "--set", "perturbation.friction=[0.6, 1.4]",
        *settings(sim__max_time=2),
    )  # fmt: skip
    return out / "scenarios" / "run.h5"


@pytest.fixture(scope="session")
def sweep_dir(evowalk, tmp_path_factory):
    """The tiny sweep, run with TINY_SWEEP_OVERRIDES: its directory (do not modify its points)."""
    out = tmp_path_factory.mktemp("sweep")
    overrides = [arg for assignment in TINY_SWEEP_OVERRIDES for arg in ("--set", assignment)]
    run_evowalk(evowalk, "run", TINY_SWEEP, "--out", out, "--quiet", *overrides)
    return out / tomllib.loads(TINY_SWEEP.read_text())["run"]["name"]


# Function tasks ([task] kind = "sphere", ...) and algorithms with state (CMA-ES): jobs of a
# fraction of a second each. FUNCTION_JOB is a job file's text; the fixtures below change it with
# --set. Its threshold (fitness -1e-300: f <= 1e-300) is all but the exact optimum: never reached,
# unless a fixture sets another.
FUNCTION_JOB = """
[run]
name = "function"
seed = 3
generations = 40
fitness_threshold = -1e-300

[task]
kind = "sphere"
dimension = 6

[algorithm]
kind = "cmaes"

[ga]
population = 8
elitism = 0

[islands]
count = 1
"""
FUNCTION_DIMENSION = 6
CMAES_GENERATIONS = 40
# The walker with a CMA-ES, a GA and a random-search island (3 x 6, 1.5 s episodes).
MIXED_ALGORITHMS = ["cmaes", "ga", "random_search"]
MIXED_GENERATIONS = 3
MAP_ELITES_GENERATIONS = 12


def function_run(evowalk, out, name, *overrides):
    """A run of FUNCTION_JOB named `name` under `out` with the --set `overrides`: its run.h5."""
    job = out / "function.toml"
    job.write_text(FUNCTION_JOB)
    sets = [arg for assignment in (f"run.name={name}", *overrides) for arg in ("--set", assignment)]
    run_evowalk(evowalk, "run", job, "--out", out, "--quiet", *sets)
    return out / name / "run.h5"


@pytest.fixture(scope="session")
def cmaes_run(evowalk, tmp_path_factory):
    """CMA-ES (full covariance) on the 6-D sphere, 1 island of 8, CMAES_GENERATIONS generations:
    a schema-3 log with an algorithm/ group."""
    return function_run(evowalk, tmp_path_factory.mktemp("cmaes"), "cmaes")


@pytest.fixture(scope="session")
def latest_state_run(evowalk, tmp_path_factory):
    """CMA-MAE on the 4-D sphere over x0 x x1 in 8 x 8 cells, 2 emitters of 4, 8 generations,
    logging only the latest states (`[log] state = "latest"`): a schema-7 log with latest/state."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("latest"), "latest", 'algorithm.kind="cma_mae"',
        'map_elites.descriptors=["x0","x1"]', "map_elites.bins=[8,8]", "task.dimension=4",
        "run.generations=8", "cma_mae.emitters=2", 'log.state="latest"',
    )  # fmt: skip


@pytest.fixture(scope="session")
def sep_cmaes_run(evowalk, tmp_path_factory):
    """As cmaes_run with sep-CMA (cmaes.separable = true): C logged as its diagonal."""
    return function_run(evowalk, tmp_path_factory.mktemp("sep"), "sep", "cmaes.separable=true")


@pytest.fixture(scope="session")
def ga_function_run(evowalk, tmp_path_factory):
    """The GA on the 3-D Rastrigin function, 2 islands of 8 migrating every 2 generations, 6
    generations: a function task without algorithm state (schema 2, no algorithm/ group)."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("ga_function"), "ga_function", "algorithm.kind=ga",
        "task.kind=rastrigin", "task.dimension=3", "islands.count=2", "islands.interval=2",
        "ga.elitism=1", "run.generations=6",
    )  # fmt: skip


# The [log] genomes fixtures: 2 islands of 8 migrating every 2 generations, 6 generations.
GENOME_POLICY_SETS = ("islands.count=2", "islands.interval=2", "ga.elitism=1",
                      "run.generations=6")


@pytest.fixture(scope="session")
def keys_run(evowalk, tmp_path_factory):
    """OpenAI-ES on the 6-D sphere under log.genomes = "keys": a schema-5 log with kept/."""
    return function_run(evowalk, tmp_path_factory.mktemp("keys"), "keys",
                        "algorithm.kind=openai_es", "log.genomes=keys", *GENOME_POLICY_SETS)


@pytest.fixture(scope="session")
def keys_all_run(evowalk, tmp_path_factory):
    """keys_run's job under log.genomes = "all"."""
    return function_run(evowalk, tmp_path_factory.mktemp("keys_all"), "keys_all",
                        "algorithm.kind=openai_es", *GENOME_POLICY_SETS)


@pytest.fixture(scope="session")
def elites_run(evowalk, tmp_path_factory):
    """The GA on the 6-D sphere under log.genomes = "elites": kept/ and latest/."""
    return function_run(evowalk, tmp_path_factory.mktemp("elites"), "elites",
                        "algorithm.kind=ga", "log.genomes=elites", *GENOME_POLICY_SETS)


# budget_run's budget: 8 + 6 k after k + 1 generations of the GA, so it ends at 50 (8 generations).
BUDGET = 45


@pytest.fixture(scope="session")
def budget_run(evowalk, tmp_path_factory):
    """The GA on the 6-D sphere, 1 island of 8 (elitism 2), with a budget of BUDGET evaluations:
    a schema-4 log with the budget's root attributes."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("budget"), "budget", "algorithm.kind=ga",
        "ga.elitism=2", f"run.evaluations={BUDGET}",
    )  # fmt: skip


@pytest.fixture(scope="session")
def budget_sweep_dir(evowalk, tmp_path_factory):
    """The GA on the 3-D sphere over ga.mutation_rate x ga.population (6, 12), 3 repeats, each
    run a budget of 100 evaluations (spent: 101 by population 6, 100 by 12): its directory."""
    out = tmp_path_factory.mktemp("budget_sweep")
    job = out / "budget_sweep.toml"
    job.write_text(FUNCTION_JOB.replace('name = "function"', 'name = "budget_sweep"')
                   .replace("generations = 40\n", "evaluations = 100\n")
                   + "\n[sweep]\nga.mutation_rate = [0.1, 0.5]\nga.population = [6, 12]\n"
                   "repeats = 3\n")  # fmt: skip
    run_evowalk(evowalk, "run", job, "--out", out, "--quiet", "--set", "task.dimension=3",
                "--set", "algorithm.kind=ga", "--set", "ga.elitism=1")  # fmt: skip
    return out / "budget_sweep"


@pytest.fixture(scope="session")
def ga_random_function_run(evowalk, tmp_path_factory):
    """A GA island and a random-search island (algorithm.islands) on the sphere, 3 generations:
    no algorithm/ group, so the names come from the job text."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("ga_random"), "ga_random",
        'algorithm.islands=["ga","random_search"]', "islands.count=2", "ga.elitism=1",
        "run.generations=3",
    )  # fmt: skip


@pytest.fixture(scope="session")
def mixed_run(evowalk, tmp_path_factory):
    """The walker on 3 islands of 6 running MIXED_ALGORITHMS, migrating every 2 generations,
    1.5 s episodes, MIXED_GENERATIONS generations."""
    out = tmp_path_factory.mktemp("mixed")
    islands = ",".join(f'"{name}"' for name in MIXED_ALGORITHMS)
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=mixed",
        "--set", f"run.generations={MIXED_GENERATIONS}", "--set", f"algorithm.islands=[{islands}]",
        *settings(islands__count=3, islands__interval=2, ga__population=6, sim__max_time=1.5),
    )  # fmt: skip
    return out / "mixed" / "run.h5"


@pytest.fixture(scope="session")
def map_elites_run(evowalk, tmp_path_factory):
    """MAP-Elites on the 4-D sphere over x0 x x1 in 8 x 8 cells, 1 island of 8,
    MAP_ELITES_GENERATIONS generations."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("map_elites"), "map_elites", "algorithm.kind=map_elites",
        'map_elites.descriptors=["x0","x1"]', "map_elites.bins=[8,8]", "task.dimension=4",
        f"run.generations={MAP_ELITES_GENERATIONS}",
    )  # fmt: skip


@pytest.fixture(scope="session")
def map_elites_walker_run(evowalk, tmp_path_factory):
    """The walker on a MAP-Elites island (front_duty x hind_duty, 10 x 10 cells: the defaults)
    and a GA island, 6 each, 1.5 s episodes, 2 generations."""
    out = tmp_path_factory.mktemp("map_elites_walker")
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=elites",
        "--set", "run.generations=2", "--set", 'algorithm.islands=["map_elites","ga"]',
        *settings(islands__interval=2, ga__population=6, sim__max_time=1.5),
    )  # fmt: skip
    return out / "elites" / "run.h5"


@pytest.fixture(scope="session")
def function_sweep_dir(evowalk, tmp_path_factory):
    """A sweep of CMA-ES on the 3-D sphere over cmaes.sigma0 x ga.population, 2 repeats of 25
    generations, threshold f = 1e-3 (some points reach it, not all): its directory."""
    out = tmp_path_factory.mktemp("function_sweep")
    job = out / "function_sweep.toml"
    job.write_text(FUNCTION_JOB.replace('name = "function"', 'name = "function_sweep"')
                   + "\n[sweep]\ncmaes.sigma0 = [0.1, 0.3]\nga.population = [6, 10]\n"
                   "repeats = 2\n")  # fmt: skip
    run_evowalk(evowalk, "run", job, "--out", out, "--quiet", "--set", "task.dimension=3",
                "--set", "run.generations=25", "--set", "run.fitness_threshold=-1e-3")  # fmt: skip
    return out / "function_sweep"


def run_evowalk(evowalk, *args):
    done = run_process([evowalk, *args])
    assert done.returncode == 0, f"evowalk {' '.join(map(str, args))}: {done.stderr}"
    return done


@contextmanager
def spawned(args, timeout=PROCESS_TIMEOUT, **popen):
    """Starts `args` (Popen keywords `popen`) as the leader of a new session, so of a process group
    of its own; kills the whole group when the block ends, or after `timeout` seconds, which fails
    the test. Blocking reads of its pipes end then too: a hung child never hangs the suite."""
    args = [str(a) for a in args]
    process = subprocess.Popen(args, start_new_session=True, **popen)
    expired = threading.Event()

    def expire():
        expired.set()
        kill_group(process)

    timer = threading.Timer(timeout, expire)
    timer.daemon = True
    timer.start()
    try:
        yield process
    finally:
        timer.cancel()
        kill_group(process)
        process.wait()
        for stream in (process.stdin, process.stdout, process.stderr):
            if stream is not None:
                stream.close()
        if expired.is_set():
            pytest.fail(f"{' '.join(args)}: still running after {timeout} s, killed with its "
                        "process group")  # fmt: skip


def kill_group(process):
    """SIGKILL to the process group `process` leads (see spawned), if any of it is left."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_process(args, timeout=PROCESS_TIMEOUT, **popen):
    """subprocess.run(args, capture_output=True, text=True), in a process group that is killed
    after `timeout` seconds (failing the test)."""
    with spawned(args, timeout, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                 **popen) as process:  # fmt: skip
        out, err = process.communicate()
    return subprocess.CompletedProcess(process.args, process.returncode, out, err)


# Stands in for evowalk's writer: takes the writer's lock on the file argv[1] (F_OFD_SETLK,
# F_WRLCK, the whole file), writes the writer's line of JSON into it (or argv[2] if given), says
# "locked" and sleeps until killed.
LOCK_SINCE = "2026-12-15T16:00:00Z"
HOLD_LOCK = """
import fcntl, json, os, socket, struct, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT, 0o644)
fcntl.fcntl(fd, fcntl.F_OFD_SETLK, struct.pack("hhqqi4x", fcntl.F_WRLCK, os.SEEK_SET, 0, 0, 0))
line = json.dumps({"host": socket.gethostname(), "pid": os.getpid(), "since": SINCE}) + "\\n"
os.ftruncate(fd, 0)
os.write(fd, (sys.argv[2] if len(sys.argv) > 2 else line).encode())
print("locked", flush=True)
time.sleep(3600)
""".replace("SINCE", repr(LOCK_SINCE))


@contextmanager
def lock_holder(lock, *content):
    """A process holding the writer's lock on `lock` (a run.lock) until the block ends or it is
    killed; it writes the writer's line of JSON into the file, or `content` if given."""
    with spawned([sys.executable, "-c", HOLD_LOCK, lock, *content],
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as process:  # fmt: skip
        line = process.stdout.readline()
        assert line == "locked\n", f"the lock holder failed: {process.stderr.read()}"
        yield process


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
    return run_process([sys.executable, "-m", "analysis", *args], cwd=REPOSITORY, **kwargs)


def png_size(path_or_bytes):
    """(width, height) from a PNG's header."""
    data = path_or_bytes if isinstance(path_or_bytes, bytes) else Path(path_or_bytes).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.fixture(scope="session")
def ipop_run(evowalk, tmp_path_factory):
    """IPOP-CMA-ES (cmaes.restarts = 2) on the 6-D Rastrigin function, 1 island of 8, 360
    generations: long enough for the search to stall on a local minimum and restart."""
    return function_run(
        evowalk, tmp_path_factory.mktemp("ipop"), "ipop", "cmaes.restarts=2",
        "task.kind=rastrigin", "run.generations=360",
    )  # fmt: skip
