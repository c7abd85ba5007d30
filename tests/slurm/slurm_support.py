"""Helpers for the Slurm tests: paths, the evowalk binary, subprocesses, evowalk's output, run
logs, polling, and the session's cluster (submit, watch, describe jobs)."""

import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

# h5py reads this when it loads HDF5; the tests read logs that live jobs are writing.
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

import h5py  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

REPOSITORY = Path(__file__).resolve().parents[2]
CLUSTER_SH = Path(__file__).resolve().with_name("cluster.sh")
RUN_SBATCH = REPOSITORY / "jobs" / "slurm" / "run.sbatch"
SWEEP_SBATCH = REPOSITORY / "jobs" / "slurm" / "sweep-array.sbatch"
QUICKSTART = REPOSITORY / "jobs" / "quickstart.toml"
TINY_SWEEP = REPOSITORY / "jobs" / "tiny_sweep.toml"

# The daemons and commands live in /usr/sbin and /usr/bin; CTest may hand us a narrower PATH.
PATH = os.pathsep.join([os.environ.get("PATH", ""), "/usr/sbin", "/usr/bin", "/sbin", "/bin"])
SLURM_TOOLS = ("munged", "slurmctld", "slurmd", "sbatch", "scontrol", "squeue", "scancel", "sinfo")
FINISHED = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY",
            "BOOT_FAIL", "DEADLINE", "PREEMPTED"}
# Timing and provenance differ between any two runs; everything else must not.
UNEQUAL_DATASETS = {"provenance", "generation/wall_seconds", "generation/evaluation_seconds"}
UNEQUAL_ATTRIBUTES = {"evowalk_version", "git_commit"}


def find_evowalk():
    """The binary under test: $EVOWALK, else the release build, else evowalk on PATH."""
    if os.environ.get("EVOWALK"):
        return Path(os.environ["EVOWALK"])
    built = REPOSITORY / "build" / "release" / "evowalk"
    if built.exists():
        return built
    found = shutil.which("evowalk")
    return Path(found) if found else built


def settings(values):
    """--set arguments for a dict of dotted keys."""
    return [arg for key, value in values.items() for arg in ("--set", f"{key}={value}")]


def run(args, timeout, **options):
    """Runs a command to the end and returns the completed process (text output captured).
    Every command the tests start goes through here. It runs in a session of its own, and on a
    timeout (or an interrupt) its whole process group is killed, not only the command itself, so
    that no child it started (an mpirun, the ranks) lives on or holds the pipes open and hangs
    the test run; the timeout is then a test failure with the output so far."""
    args = list(map(str, args))
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, **options)
    try:
        stdout, stderr = process.communicate(timeout=timeout)
    except BaseException as error:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:  # the whole group had already gone
            pass
        try:
            stdout, stderr = process.communicate(timeout=5)
        except subprocess.TimeoutExpired:  # a process that left the group holds the pipes
            process.wait()
            stdout, stderr = "", "(not read: a process outside the group holds the pipes)"
        if isinstance(error, subprocess.TimeoutExpired):
            pytest.fail(f"{' '.join(args)} did not finish in {timeout} s; its process group was "
                        f"killed\n---- stdout\n{stdout}\n---- stderr\n{stderr}")
        raise
    return subprocess.CompletedProcess(args, process.returncode, stdout, stderr)


def run_evowalk(evowalk, *args, timeout=300):
    """Runs evowalk outside Slurm; returns the completed process (output captured)."""
    return run([evowalk, *args], timeout, cwd=REPOSITORY)


# evowalk's progress line and resume message are changing; the tests read both forms, here and
# nowhere else, so that they pass with the binary of either side of the change:
#   progress line, 4 of 12 generations done:
#     before  "gen 4/12  best ..."      (the count done)
#     after   "gen 3 [4/12]  best ..."  (the generation's 0-based index as in the log, then the
#                                        count done)
#   resume message, 5 complete generations (indices 0 to 4) in PATH's log:
#     before  "evowalk: resuming PATH after generation 5"
#     after   "evowalk: resuming PATH after generation 4 (5 complete)"
# Once every binary prints the new forms, the old alternatives can go.
PROGRESS_LINE = re.compile(r"^gen (?:(?P<index>\d+) \[(?P<done>\d+)/(?P<total>\d+)\]"
                           r"|(?P<old_done>\d+)/(?P<old_total>\d+))\s", re.MULTILINE)


def generations_printed(text, total):
    """The progress lines of a run of `total` generations in evowalk's output, as the count of
    generations done that each reports (1 to total over a whole run), in order."""
    done = []
    for line in PROGRESS_LINE.finditer(text):
        if line["done"] is not None:
            count, of = int(line["done"]), int(line["total"])
            assert int(line["index"]) == count - 1, f"{line[0]!r}: the index is not done - 1"
        else:
            count, of = int(line["old_done"]), int(line["old_total"])
        if of == total:
            done.append(count)
    return done


def resumed_after(text, log):
    """The number of complete generations evowalk's output says it resumed `log` after, or None
    when it did not resume it."""
    message = re.search(rf"^evowalk: resuming {re.escape(str(log))} after generation (\d+)"
                        r"(?: \((\d+) complete\))?$", text, re.MULTILINE)
    if not message:
        return None
    if message[2] is None:
        return int(message[1])
    assert int(message[1]) == int(message[2]) - 1, f"resume message {message[0]!r}"
    return int(message[2])


def read_status(path):
    """(status, generations_completed) of a run.h5, or (None, 0) while it cannot be read."""
    try:
        with h5py.File(path, "r", libver="latest", swmr=True) as f:
            status = f["status"][()]
            if isinstance(status, bytes):
                status = status.rstrip(b"\0").decode()
            return status, int(f["generations_completed"][()])
    except (OSError, KeyError, RuntimeError):  # not there yet, or being moved into place
        return None, 0


def read_log(path):
    """Every dataset of a run.h5 as numpy arrays, and the root attributes, keyed by name."""
    datasets = {}

    def keep(name, item):
        if isinstance(item, h5py.Dataset):
            datasets[name] = item[()]

    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        f.visititems(keep)
        attributes = dict(f.attrs)
    return datasets, attributes


def same_bits(a, b):
    """Equal values, and for floating point equal bits (NaN and -0 included)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind in "fc":
        return a.tobytes() == b.tobytes()
    return bool(np.array_equal(a, b))


def assert_same_run(expected_path, actual_path):
    """The two logs hold the same bits in everything except timing and provenance."""
    expected, expected_attributes = read_log(expected_path)
    actual, actual_attributes = read_log(actual_path)
    assert sorted(actual) == sorted(expected), f"{actual_path}: other datasets than {expected_path}"
    differ = [name for name in sorted(expected)
              if name not in UNEQUAL_DATASETS and not same_bits(expected[name], actual[name])]
    assert not differ, f"{actual_path} differs from {expected_path} in {differ}"
    keys = set(expected_attributes) - UNEQUAL_ATTRIBUTES
    assert {k: actual_attributes.get(k) for k in keys} == {k: expected_attributes[k] for k in keys}


def poll(condition, timeout, what, interval=0.25, describe=lambda: ""):
    """Calls condition() until it returns something true; fails after timeout seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}\n{describe()}")
        time.sleep(interval)


@dataclass
class Cluster:
    """The session's Slurm: two nodes, hosta and hostb, made of network namespaces
    (tests/slurm/cluster.sh start --nodes 2), or one node, this machine (EVOWALK_SLURM_NODES=1).
    """

    directory: Path
    evowalk: Path

    @property
    def nodes(self):
        """The names of the cluster's nodes."""
        if (self.directory / "hosts").exists():
            return ["hosta", "hostb"]
        return [os.uname().nodename.split(".")[0]]

    def two_ranks(self, nodes=None, cpus=1):
        """sbatch options for two ranks of `cpus` CPUs each, on `nodes` nodes (default: one rank
        on each node, where there are two); skips the test on a cluster with fewer nodes."""
        nodes = nodes or len(self.nodes)
        if nodes > len(self.nodes):
            pytest.skip(f"needs {nodes} nodes; the cluster has {len(self.nodes)} "
                        "(EVOWALK_SLURM_NODES=1)")
        return ["--ntasks=2", f"--cpus-per-task={cpus}", f"--nodes={nodes}"]

    def env(self, **extra):
        # The jobs inherit this environment (sbatch --export=ALL); a developer's own launcher
        # settings must not leak into them.
        env = dict(os.environ, PATH=PATH, SLURM_CONF=str(self.directory / "slurm.conf"),
                   EVOWALK=str(self.evowalk), EVOWALK_LAUNCHER="srun", EVOWALK_LAUNCHER_ARGS="")
        env.update({key: str(value) for key, value in extra.items()})
        return env

    def command(self, *args, check=True, **env):
        """Runs a Slurm command where the controller can be reached (cluster.sh exec)."""
        done = run([CLUSTER_SH, "exec", self.directory, *args], 60, env=self.env(**env),
                   cwd=REPOSITORY)
        if check and done.returncode != 0:
            pytest.fail(f"{' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}")
        return done

    def sbatch(self, script, args, options=(), **env):
        """Submits script from the repository (the submit directory); returns the job id."""
        done = self.command("sbatch", "--parsable", *options, script, *args, **env)
        return done.stdout.strip().split(";")[0]

    def jobs(self, job_id):
        """scontrol's records of a job (one per array task once they split), as dicts of the
        fields the tests use."""
        done = self.command("scontrol", "--oneliner", "show", "job", job_id, check=False)
        records = []
        for line in done.stdout.splitlines():
            record = {}
            for key in ("JobId", "ArrayTaskId", "JobState", "Reason", "Restarts", "ExitCode",
                        "StdOut", "BatchHost"):
                match = re.search(rf"(?:^|\s){key}=(\S*)", line)
                if match:
                    record[key] = match.group(1)
            records.append(record)
        return records

    def describe(self, job_id, *files):
        """What to show when a test fails: scontrol's view, the job's output, the daemon logs."""
        parts = [self.command("scontrol", "show", "job", job_id, check=False).stdout]
        for path in (*files, self.directory / "log" / "slurmctld.log",
                     *sorted((self.directory / "log").glob("slurmd-*.log"))):
            path = Path(path)
            if path.exists():
                lines = path.read_text(errors="replace").splitlines()[-40:]
                parts.append(f"---- {path} (last {len(lines)} lines)\n" + "\n".join(lines))
        return "\n".join(parts)

    def wait_finished(self, job_id, timeout, *files):
        """Waits until the job (every task of an array) has finished; returns its records."""

        def finished():
            records = self.jobs(job_id)
            if records and all(r.get("JobState") in FINISHED for r in records):
                return records
            return None

        return poll(finished, timeout, f"job {job_id} to finish",
                    describe=lambda: self.describe(job_id, *files))
