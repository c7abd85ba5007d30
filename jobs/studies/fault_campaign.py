#!/usr/bin/python3
"""The fault campaign: evowalk put through fuzzed job files, kill -9 at random moments, damaged
logs, damaged algorithm states, a full disk, concurrent launches, stop signals at random moments
and inside generations of ten minutes (one process, mpirun and Slurm). Prints, per case, what
happened; a case fails if a command crashed, hung, answered with an exit code other than the
documented ones, or if a log was lost or changed where it must not be.

Usage: jobs/studies/fault_campaign.py [--evowalk build/release/evowalk] [--out out/faults]
       [--seed 1] [--scale 1.0] [--cases fuzz,kill,...] [--long-generation 600]
       (scale multiplies the number of trials of each case; --long-generation is the length in
       seconds, on this machine, of the generations the stop timings are measured in)

Runs under /usr/bin/python3 (h5py, numpy). The disk-full case needs root (a tmpfs mounted in a
private mount namespace with unshare -m), the Slurm timing root and Slurm's packages (it starts
the test cluster of tests/slurm/cluster.sh); each is skipped, saying so, otherwise.
"""

import argparse
import hashlib
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

TIMING = {"provenance", "generation/wall_seconds", "generation/evaluation_seconds"}
JOB = """[run]
name = "f"
seed = 7
generations = 30
fitness_threshold = 2.0

[ga]
population = 8
elitism = 2

[islands]
count = 2
interval = 3

[sim]
max_time = 2.0

[parallel]
threads = 1
"""


# Function tasks with algorithm state, for the damaged-state case: no physics, so a run takes a
# fraction of a second. Each state holds what damage can reach: a full or diagonal covariance,
# IPOP's restart bookkeeping and pending genotypes (3-D Rastrigin restarts by generation 30), an
# archive.
STATE_JOB = """[run]
name = "s"
seed = 11
generations = 36
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 3

[ga]
population = 8
elitism = 0

[islands]
count = 2
interval = 2
migrants = 1

[map_elites]
descriptors = ["x0", "x1"]
bins = [5, 5]
"""
STATE_VARIANTS = {
    "CMA-ES": ['algorithm.kind="cmaes"'],
    "sep-CMA-ES": ['algorithm.kind="cmaes"', "cmaes.separable=true"],
    "IPOP-CMA-ES": ['algorithm.kind="cmaes"', "cmaes.restarts=2"],
    "MAP-Elites": ['algorithm.kind="map_elites"'],
    "CMA-ES + GA islands": ['algorithm.islands=["cmaes", "ga"]'],
}

# The kill campaign's run: long enough that a hundred launches killed after 0.01-1.5 s each do not
# finish it.
LONG_RUN = ["--set", "run.generations=800"]


def default_signals():
    """In a child before it runs: the stop signals as a terminal would give them, whatever this
    campaign was started with (a shell's background job ignores SIGINT, nohup SIGHUP, and evowalk
    keeps what it was started with ignored)."""
    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM, signal.SIGUSR1):
        signal.signal(sig, signal.SIG_DFL)


def run(command, timeout=60, env=None):
    """(exit code or "hang", seconds, output) of a command in a session of its own."""
    start = time.monotonic()
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                             start_new_session=True, text=True, errors="replace",
                             preexec_fn=default_signals)  # fmt: skip
    try:
        output, _ = child.communicate(timeout=timeout)
        code = child.returncode
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        output, _ = child.communicate()
        code = "hang"
    return code, time.monotonic() - start, output


def datasets(path):
    """Every dataset of an HDF5 file but timing and provenance, as bytes."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name not in TIMING:
                value = obj[()]
                numeric = isinstance(value, np.ndarray) and value.dtype != object
                out[name] = value.tobytes() if numeric else repr(np.asarray(value).tolist())

        f.visititems(visit)
    return out


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


class Campaign:
    def __init__(self, evowalk, out, rng, scale):
        self.evowalk, self.out, self.rng, self.scale = evowalk, out, rng, scale
        self.rows = []
        self.failures = []
        out.mkdir(parents=True, exist_ok=True)
        self.job = out / "f.toml"
        self.job.write_text(JOB)
        self.reference = out / "ref"
        shutil.rmtree(self.reference, ignore_errors=True)
        code, _, output = run([evowalk, "run", self.job, "--quiet", "--out", self.reference], 600)
        if code != 0:
            sys.exit(f"fault_campaign: the reference run failed: {output}")
        self.reference_data = datasets(self.reference / "f" / "run.h5")
        self.long_reference = None  # of LONG_RUN, made when a case needs it

    def trials(self, n):
        return max(1, round(n * self.scale))

    def report(self, case, trials, outcome, failures, seconds):
        self.rows.append((case, trials, outcome, failures, seconds))
        print(f"{case:<34} {trials:>6}  {failures:>8}  {seconds:>7.1f}  {outcome}", flush=True)

    def fail(self, case, what):
        self.failures.append(f"{case}: {what}")

    def same_as_reference(self, log, reference=None):
        return Path(log).exists() and datasets(log) == (reference or self.reference_data)

    def long_reference_data(self):
        """The datasets of an uninterrupted run of the job with LONG_RUN's overrides."""
        if self.long_reference is None:
            out = self.out / "ref-long"
            shutil.rmtree(out, ignore_errors=True)
            code, _, output = run([self.evowalk, "run", self.job, "--quiet", "--out", out,
                                   *LONG_RUN], 1800)  # fmt: skip
            if code != 0:
                sys.exit(f"fault_campaign: the long reference run failed: {output}")
            self.long_reference = datasets(out / "f" / "run.h5")
        return self.long_reference

    def fuzzed_jobs(self):
        case, n = "fuzzed job files (check)", self.trials(1000)
        shipped = [p.read_text() for p in sorted(Path("jobs").glob("*.toml"))] or [JOB]
        alphabet = list("[]{}=.,\"'#\\\n\t ") + ["\0", "\x1b", "\x7f", "a", "1", "e", "-", "inf"]
        codes, slowest, start = {}, 0.0, time.monotonic()
        path = self.out / "fuzz.toml"
        for k in range(n):
            text = list(self.rng.choice(shipped))
            for _ in range(self.rng.randint(1, 12)):
                where = self.rng.randrange(len(text) + 1)
                kind = self.rng.random()
                if kind < 0.4 and text:
                    del text[min(where, len(text) - 1)]
                elif kind < 0.8:
                    text.insert(where, self.rng.choice(alphabet))
                else:
                    text.insert(where, self.rng.choice(
                        ["a." * self.rng.randint(10, 50000), "[" * 300, "9" * 400,
                         "\n[sweep]\nrepeats = 2000000\n", "\nname = \"\0\x1b\"\n",
                         "\n[ga]\npopulation = 100000000\n"]))  # fmt: skip
            path.write_bytes("".join(text).encode("utf-8", "replace"))
            code, seconds, output = run([self.evowalk, "check", path, "--count-points"], 60)
            codes[code] = codes.get(code, 0) + 1
            slowest = max(slowest, seconds)
            if code not in (0, 2) or seconds > 10:
                self.fail(case, f"trial {k}: exit {code} after {seconds:.1f} s: {output[-300:]}")
        outcome = ", ".join(f"exit {c}: {n}" for c, n in sorted(codes.items(), key=str))
        self.report(case, n, f"{outcome}; slowest {slowest:.2f} s", n - codes.get(0, 0) -
                    codes.get(2, 0), time.monotonic() - start)  # fmt: skip

    def kills(self, mpi):
        case = f"kill -9 at random moments ({'mpirun -n 2, either rank' if mpi else '1 process'})"
        n = self.trials(10 if mpi else 100)
        out = self.out / ("kill-mpi" if mpi else "kill")
        shutil.rmtree(out, ignore_errors=True)
        log = out / "f" / "run.h5"
        start, killed = time.monotonic(), 0
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
        reference = self.long_reference_data()
        for k in range(n):
            command = [self.evowalk, "run", self.job, "--quiet", "--out", out, *LONG_RUN]
            if mpi:
                command = ["mpirun", "-n", "2", "--oversubscribe", "--bind-to", "none"] + command
            child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     env=env, start_new_session=True, text=True)  # fmt: skip
            time.sleep(self.rng.uniform(0.01, 1.5))
            if child.poll() is None:
                victim = child.pid
                if mpi:
                    ranks = subprocess.run(["pgrep", "-s", str(child.pid), "-f", "evowalk-main"],
                                           capture_output=True, text=True).stdout.split()  # fmt: skip
                    victim = int(self.rng.choice(ranks)) if ranks else child.pid
                os.kill(victim, signal.SIGKILL)
                killed += 1
            try:
                child.wait(60)
            except subprocess.TimeoutExpired:
                self.fail(case, f"trial {k}: the launch did not end within 60 s of the kill")
            os.killpg(child.pid, signal.SIGKILL) if child.poll() is None else None
            # mpirun may leave a rank behind for a moment; the lock makes the next launch wait.
            for _ in range(100):
                if subprocess.run(["pgrep", "-s", str(child.pid)], capture_output=True).returncode:
                    break
                time.sleep(0.05)
        code, _, output = run([self.evowalk, "run", self.job, "--quiet", "--out", out, *LONG_RUN],
                              1800)  # fmt: skip
        same = code == 0 and self.same_as_reference(log, reference)
        if not same:
            self.fail(case, f"the final log differs from the uninterrupted run (exit {code}) {output}")
        self.report(case, n, f"{killed} killed mid-run; resumed log bitwise equal: {same}",
                    0 if same else 1, time.monotonic() - start)  # fmt: skip

    def damaged_logs(self):
        case, n = "damaged logs (info, evaluate, resume)", self.trials(60)
        # A log whose writer was killed, still marked open for SWMR writing.
        source = self.out / "victim"
        shutil.rmtree(source, ignore_errors=True)
        child = subprocess.Popen([self.evowalk, "run", self.job, "--quiet", "--out", source,
                                  "--set", "run.generations=500"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        time.sleep(2.0)
        child.kill()
        child.wait()
        clean = (source / "f" / "run.h5").read_bytes()
        start, tally, slowest = time.monotonic(), {}, 0.0
        for k in range(n):
            data = bytearray(clean)
            kind = ("truncated", "1 flipped bit", "32 flipped bits")[k % 3]
            if kind == "truncated":
                data = data[: self.rng.randrange(len(data))]
            else:
                for _ in range(1 if kind == "1 flipped bit" else 32):
                    bit = self.rng.randrange(len(data) * 8)
                    data[bit // 8] ^= 1 << (bit % 8)
            work = self.out / "damaged"
            shutil.rmtree(work, ignore_errors=True)
            (work / "f").mkdir(parents=True)
            log = work / "f" / "run.h5"
            log.write_bytes(data)
            for name, command in (("info", [self.evowalk, "info", log]),
                                  ("evaluate", [self.evowalk, "evaluate", "--from", log, "--best"]),
                                  ("resume", ["timeout", "--preserve-status", "-s", "TERM", "3",
                                              self.evowalk, "run", self.job, "--quiet", "--out",
                                              work, "--set", "run.generations=500"])):  # fmt: skip
                before = digest(log)
                code, seconds, output = run(command, 60)
                if code == 2:
                    slowest = max(slowest, seconds)
                key = (kind, name, code)
                tally[key] = tally.get(key, 0) + 1
                if code not in (0, 2) or seconds > 10:
                    self.fail(case, f"{kind}, {name}: exit {code} after {seconds:.1f} s {output}")
                elif code == 2 and (digest(log) != before or str(log) not in output):
                    self.fail(case, f"{kind}, {name}: refused, but changed or did not name it")
        refused = sum(c for (_, _, code), c in tally.items() if code == 2)
        accepted = sum(c for (_, _, code), c in tally.items() if code == 0)
        self.report(case, n, f"{refused} refusals (exit 2), {accepted} reads that missed the damage"
                    f"; slowest refusal {slowest:.2f} s", sum(1 for f in self.failures if f.startswith(case)),
                    time.monotonic() - start)  # fmt: skip

    def disk_full(self):
        case = "disk full (tmpfs of 8-128 kB)"
        if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
            self.report(case, 0, "skipped: needs root (unshare -m)", 0, 0)
            return
        start, codes = time.monotonic(), {}
        sizes = list(range(8, 129, 8))
        for size in sizes:
            disk = self.out / "disk"
            shutil.rmtree(disk, ignore_errors=True)
            disk.mkdir(parents=True)
            copy = self.out / "disk-resumed.h5"
            copy.unlink(missing_ok=True)
            e, job = self.evowalk, self.job
            script = (f"mount -t tmpfs -o size={size}k tmpfs {disk} && {e} run {job} --quiet "
                      f"--out {disk}; echo \"first $?\"; mount -o remount,size=8m {disk} && "
                      f"{e} run {job} --quiet --out {disk}; echo \"second $?\"; "
                      f"cp {disk}/f/run.h5 {copy}")  # fmt: skip
            code, seconds, output = run(["unshare", "-m", "sh", "-c", script], 300)
            first = output.split("first ")[-1].split()[0] if "first " in output else "?"
            codes[first] = codes.get(first, 0) + 1
            ok = (first in ("0", "1") and "second 0" in output and self.same_as_reference(copy)
                  and (first == "0" or "No space left on device" in output)
                  and ".part" not in output)  # fmt: skip
            if not ok:
                self.fail(case, f"{size} kB: {output[-600:]}")
        outcome = ", ".join(f"first launch exit {c}: {n}" for c, n in sorted(codes.items()))
        self.report(case, len(sizes), f"{outcome}; every run resumed to the reference's bits",
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)

    def concurrent(self):
        case, n = "two launches 0-0.7 s apart", self.trials(10)
        start, refused = time.monotonic(), 0
        for k in range(n):
            out = self.out / "twice"
            shutil.rmtree(out, ignore_errors=True)
            command = [self.evowalk, "run", self.job, "--quiet", "--out", out]
            first = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)  # fmt: skip
            time.sleep(self.rng.uniform(0.0, 0.7))
            code, _, output = run(command, 600)
            first.wait(600)
            if code == 2 and "another evowalk is writing this run" in output:
                refused += 1
            elif code != 0:
                self.fail(case, f"trial {k}: second launch exit {code}: {output}")
            if first.returncode not in (0, 2) or not self.same_as_reference(out / "f" / "run.h5"):
                self.fail(case, f"trial {k}: first launch exit {first.returncode}, log differs")
        self.report(case, n, f"{refused} second launches refused naming the writer, the others "
                    "found the run complete; every log equals the reference",
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)

    def memory_hostile(self):
        case = "memory-hostile jobs (check, run)"
        n = self.trials(40)
        cases = [("the issue's CMA-ES", ["task.kind=\"sphere\"", "algorithm.kind=\"cmaes\"",
                                         "task.dimension=100000"]),
                 ("the issue's archive", ["task.kind=\"sphere\"", "algorithm.kind=\"map_elites\"",
                                          "map_elites.descriptors=[\"x0\", \"x1\"]",
                                          "map_elites.bins=[100, 100]", "islands.count=1000"]),
                 ("the issue's scenarios", ["scenarios.count=10000", "ga.population=1000"])]
        for _ in range(n - len(cases)):
            kind = self.rng.choice(["cmaes", "sep", "archive", "scenarios", "walkers"])
            if kind in ("cmaes", "sep"):
                sets = ["task.kind=\"sphere\"", "algorithm.kind=\"cmaes\"",
                        f"task.dimension={self.rng.choice([1000, 5000, 20000, 50000, 100000])}",
                        f"islands.count={self.rng.choice([1, 4, 64])}"]
                if kind == "sep":
                    sets.append("cmaes.separable=true")
            elif kind == "archive":
                bins = self.rng.choice([[100, 100], [10, 10, 100], [50, 200]])
                sets = ["task.kind=\"sphere\"", "algorithm.kind=\"map_elites\"",
                        "map_elites.descriptors=[" + ", ".join(f"\"x{k}\"" for k in
                                                               range(len(bins))) + "]",
                        f"map_elites.bins={bins}",
                        f"islands.count={self.rng.choice([10, 100, 1000, 5000])}"]
            elif kind == "scenarios":
                sets = [f"scenarios.count={self.rng.choice([100, 1000, 10000])}",
                        f"ga.population={self.rng.choice([100, 1000, 10000])}"]
            else:
                sets = [f"ga.population={self.rng.choice([1000, 100000, 1000000])}",
                        "task.kind=\"sphere\"", f"task.dimension={self.rng.choice([10, 1000])}"]
            cases.append((kind, sets))
        start, codes, slowest = time.monotonic(), {}, 0.0
        for name, sets in cases:
            overrides = [a for value in sets for a in ("--set", value)]
            code, seconds, output = run([self.evowalk, "check", self.job, *overrides], 60)
            slowest = max(slowest, seconds)
            codes[code] = codes.get(code, 0) + 1
            if code == 0 and "# memory per rank: " not in output:
                self.fail(case, f"{name}: check passed without its estimate: {output[:300]}")
            elif code == 2 and "memory" in output and "the largest part is" not in output:
                self.fail(case, f"{name}: refused without naming the largest part: {output}")
            elif code not in (0, 2) or seconds > 10:
                self.fail(case, f"{name}: check exit {code} after {seconds:.1f} s: {output[-300:]}")
            if code == 2 and "the largest part is" in output:
                out = self.out / "memory-run"
                shutil.rmtree(out, ignore_errors=True)
                rcode, _, routput = run([self.evowalk, "run", self.job, "--out", out, *overrides],
                                        60)  # fmt: skip
                if rcode != 2 or out.exists():
                    self.fail(case, f"{name}: run exit {rcode}, output directory "
                              f"{'left' if out.exists() else 'none'}: {routput[-300:]}")
        outcome = ", ".join(f"exit {c}: {k}" for c, k in sorted(codes.items(), key=str))
        self.report(case, len(cases), f"check {outcome} (every refusal names the largest part, "
                    f"its run refused too, leaving nothing); slowest check {slowest:.2f} s",
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)

    def damaged_states(self):
        case = "damaged algorithm states (resume)"
        n = self.trials(120)
        start, tally, slowest = time.monotonic(), {}, 0.0
        job = self.out / "state.toml"
        job.write_text(STATE_JOB)
        references, extended = {}, {}
        for name, sets in STATE_VARIANTS.items():
            out = self.out / "state-ref" / name.replace(" ", "_")
            shutil.rmtree(out, ignore_errors=True)
            command = [self.evowalk, "run", job, "--quiet", "--out", out]
            for value in sets:
                command += ["--set", value]
            code, _, output = run(command, 300)
            longer = self.out / "state-ref-40" / name.replace(" ", "_")
            shutil.rmtree(longer, ignore_errors=True)
            code_40, _, output_40 = run([*command[:5], longer, *command[6:], "--set",
                                         "run.generations=40"], 300)  # fmt: skip
            if code != 0 or code_40 != 0:
                sys.exit(f"fault_campaign: the {name} reference runs failed: {output}{output_40}")
            references[name] = (out, command)
            extended[name] = datasets(longer / "s" / "run.h5")
        kinds = ("NaN", "infinity", "1e300", "sign flipped", "1 flipped bit", "32 flipped bits",
                 "a count off by one", "algorithm/name rewritten")  # fmt: skip
        for k in range(n):
            name = self.rng.choice(list(STATE_VARIANTS))
            kind = kinds[k % len(kinds)]
            source, command = references[name]
            work = self.out / "state-damaged"
            shutil.rmtree(work, ignore_errors=True)
            shutil.copytree(source, work)
            log = work / "s" / "run.h5"
            with h5py.File(log, "r+") as f:
                state = f["algorithm/state"]
                last = int(f["generations_completed"][()]) - 1
                # The last state, or the one before it, which the last must follow from.
                g = last - (self.rng.random() < 0.3)
                island = 0
                size = int(f["algorithm/state_size"][island])
                row = state[g, island, :].copy()
                if kind == "algorithm/name rewritten":
                    names = f["algorithm/name"][()]
                    del f["algorithm/name"]
                    f.create_dataset("algorithm/name", data=np.array(
                        [b"random_search"] + list(names[1:]), dtype="S13"))  # fmt: skip
                else:
                    genes = int(f.attrs["genes"])
                    # Where a CMA-ES search's update count is: after mean, sigma, both paths and
                    # C (its diagonal if separable); an archive's counts (a cell's generation and
                    # index) are anywhere.
                    c_size = genes if "sep" in name else genes * (genes + 1) // 2
                    count_at = 3 * genes + 1 + c_size
                    original = row.copy()
                    # Redrawn until it changes the bits (a NaN written over a NaN does not).
                    while row.view(np.uint64).tobytes() == original.view(np.uint64).tobytes():
                        at = self.rng.randrange(size)
                        bits = row[:size].view(np.uint64)
                        if kind == "NaN":
                            row[at] = np.nan
                        elif kind == "infinity":
                            row[at] = np.inf
                        elif kind == "1e300":
                            row[at] = 1e300
                        elif kind == "sign flipped":
                            row[at] = -row[at] if row[at] != 0 else -1.0
                        elif kind == "a count off by one":
                            where = count_at if "CMA" in name else at
                            row[where] = row[where] + 1 if np.isfinite(row[where]) else 1.0
                        else:
                            for _ in range(1 if kind == "1 flipped bit" else 32):
                                bits[self.rng.randrange(size)] ^= np.uint64(1) << np.uint64(
                                    self.rng.randrange(64))  # fmt: skip
                    state[g, island, :] = row
            before = digest(log)
            extend = [*command[:5], work, *command[6:], "--set", "run.generations=40"]
            code, seconds, output = run(extend, 60)
            key = (name, code)
            tally[key] = tally.get(key, 0) + 1
            slowest = max(slowest, seconds)
            refused = code == 2 and str(log) in output and "cannot be resumed" in output
            # Damage to the state before the last need not matter: the last one follows from it
            # only where the last update used it (a restart makes a new search, a fitness that
            # improves on a damaged best replaces it). Then the resume goes on with the bits of
            # the reference, the damaged row aside.
            immaterial = False
            if code == 0 and g < last:
                after = datasets(log)
                reference = extended[name]
                immaterial = after.keys() == reference.keys() and all(
                    after[k] == reference[k] for k in after if k != "algorithm/state")
                with h5py.File(log, "r") as f:
                    ours = f["algorithm/state"][()]
                with h5py.File(self.out / "state-ref-40" / name.replace(" ", "_") / "s" / "run.h5",
                               "r") as f:  # fmt: skip
                    theirs = f["algorithm/state"][()]
                ours[g, island], theirs[g, island] = 0, 0
                immaterial = immaterial and ours.tobytes() == theirs.tobytes()
                if immaterial:
                    key = (name, "0, immaterial")
                    tally[(name, code)] -= 1
                    tally[key] = tally.get(key, 0) + 1
            if immaterial:
                continue
            if not refused or digest(log) != before:
                self.fail(case, f"{name}, {kind} in generation {g}: exit {code}, "
                          f"{'unchanged' if digest(log) == before else 'CHANGED'}: {output[-400:]}")
        by_variant = {}
        for (name, code), count in sorted(tally.items(), key=str):
            if count > 0:
                by_variant.setdefault(name, []).append(f"exit {code}: {count}")
        outcome = "; ".join(f"{name} {', '.join(v)}" for name, v in sorted(by_variant.items()))
        self.report(case, n, f"{outcome}; slowest {slowest:.2f} s (GA, random search: no state)",
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)

    def long_generation_job(self, seconds):
        """A job whose generation 0 takes about `seconds` on this machine with 2 threads (two
        islands, episodes of 600 s run to their end: distance fitness, the progress rule off),
        sized by `evowalk bench` of its episodes; and the steps/s it was sized by."""
        long = JOB.replace("max_time = 2.0", "max_time = 600.0\nprogress_window = 0.0") + \
            "\n[fitness]\nkind = \"distance\"\n"
        probe = self.out / "probe.toml"
        probe.write_text(long)
        code, _, output = run([self.evowalk, "bench", "--job", probe, "--json", "--repeats", "3",
                               "--batch", "4", "--threads", "2"], 600)  # fmt: skip
        if code != 0:
            sys.exit(f"fault_campaign: the probe benchmark failed: {output}")
        steps_per_s = json.loads(output)["batch_n_threads"]
        walkers = max(2, round(seconds * steps_per_s / (600 * 240) / 2))  # per island
        job = self.out / "long-generation.toml"
        job.write_text(long.replace("population = 8", f"population = {walkers}")
                       .replace("threads = 1", "threads = 0"))  # fmt: skip
        return job, walkers, 2 * walkers * 600 * 240 / steps_per_s

    def stops_in_long_generations(self, seconds):
        case = f"stops inside a generation of ~{seconds:.0f} s"
        job, walkers, length = self.long_generation_job(seconds)
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
        mpirun = ["mpirun", "-n", "2", "--oversubscribe", "--bind-to", "none", "-x",
                  "OMP_NUM_THREADS=1"]  # fmt: skip
        trials = [("1 process", sig, "the process") for sig in ("SIGTERM", "SIGINT", "SIGHUP",
                                                                 "SIGUSR1")]  # fmt: skip
        trials += [("mpirun -n 2", "SIGUSR1", target) for target in ("mpirun", "rank 0", "rank 1")]
        trials += [("mpirun -n 2", "SIGTERM", "mpirun")]
        start, times = time.monotonic(), []
        for launcher, sig, target in trials:
            out = self.out / "long"
            shutil.rmtree(out, ignore_errors=True)
            log = out / "f" / "run.h5"
            command = [self.evowalk, "run", job, "--out", out]
            if launcher != "1 process":
                command = mpirun + command
            child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     env=env, start_new_session=True, text=True,
                                     preexec_fn=default_signals)  # fmt: skip
            while not log.exists() and child.poll() is None:
                time.sleep(0.05)
            # Well inside generation 0, at a moment of its own.
            time.sleep(self.rng.uniform(2.0, 6.0))
            victim = child.pid
            if target.startswith("rank"):
                victim = None
                for pid in subprocess.run(["pgrep", "-s", str(child.pid)], capture_output=True,
                                          text=True).stdout.split():  # fmt: skip
                    try:
                        environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
                    except OSError:
                        continue
                    if f"OMPI_COMM_WORLD_RANK={target[-1]}".encode() in environ:
                        victim = int(pid)
            sent = time.monotonic()
            os.kill(victim or child.pid, getattr(signal, sig))
            try:
                child.wait(120)
                stderr = child.stderr.read()
            except subprocess.TimeoutExpired:
                os.killpg(child.pid, signal.SIGKILL)
                child.wait()
                stderr = "(killed after 120 s)"
            took = time.monotonic() - sent
            status = run([self.evowalk, "info", log])[2]
            stopped = "status:       stopped" in status and "generations:  0" in status
            given_up = "given up" in stderr
            # mpirun answers a TERM by ending its job with exit 1 once the ranks have stopped.
            expected = 1 if (launcher, sig) == ("mpirun -n 2", "SIGTERM") else 0
            times.append((f"{launcher}, {sig} to {target}", child.returncode, took))
            if child.returncode != expected or not stopped or not given_up or took > 30:
                self.fail(case, f"{launcher}, {sig} to {target}: exit {child.returncode} after "
                          f"{took:.2f} s, {status} {stderr[-400:]}")
        slurm = self.slurm_stops(job)
        times += slurm
        worst = max(t for _, _, t in times)
        detail = "; ".join(f"{what}: exit {code} in {t:.2f} s" for what, code, t in times)
        self.report(case, len(times), f"(est. {length:.0f} s: 2 x {walkers} walkers x 144,000 "
                    f"steps on 2 cores) every log stopped with the "
                    f"generation given up, slowest exit {worst:.2f} s after the signal; {detail}"
                    + ("" if slurm else "; Slurm skipped (needs root and its packages)"),
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)

    def slurm_stops(self, job):
        """scancel and the pre-timeout USR1 on a job in a long generation, with srun and mpirun, on
        the test cluster; [] if Slurm cannot run here."""
        cluster_sh = Path(__file__).resolve().parents[2] / "tests" / "slurm" / "cluster.sh"
        sbatch_script = Path(__file__).resolve().parents[1] / "slurm" / "run.sbatch"
        if os.geteuid() != 0 or not shutil.which("sbatch") or not cluster_sh.exists():
            return []
        case = "stops inside a generation"
        code, _, where = run([cluster_sh, "start"], 180)
        if code != 0:
            self.fail(case, f"the Slurm test cluster did not start: {where[-600:]}")
            return []
        directory = where.strip().splitlines()[-1]
        env = dict(os.environ, SLURM_CONF=f"{directory}/slurm.conf", EVOWALK=self.evowalk)
        out = []
        try:
            for launcher in ("srun", "mpirun"):
                for how in ("scancel", "USR1 to the batch shell"):
                    work = self.out / "slurm-long"
                    shutil.rmtree(work, ignore_errors=True)
                    work.mkdir(parents=True)
                    log = work / "run" / "f" / "run.h5"
                    output = work / "job.out"
                    submitted = subprocess.run(
                        ["sbatch", "--parsable", "--ntasks=2", "--cpus-per-task=1",
                         f"--output={output}", sbatch_script, job, "--out", work / "run"],
                        capture_output=True, text=True, env=dict(env, EVOWALK_LAUNCHER=launcher))
                    job_id = submitted.stdout.strip().split(";")[0]
                    deadline = time.monotonic() + 120
                    while not log.exists() and time.monotonic() < deadline:
                        time.sleep(0.1)
                    time.sleep(self.rng.uniform(2.0, 6.0))
                    sent = time.monotonic()
                    if how == "scancel":
                        subprocess.run(["scancel", job_id], env=env)
                    else:
                        subprocess.run(["scancel", "--batch", "--signal=USR1", job_id], env=env)
                    # The run has ended when its log is stopped and no rank holds its lock.
                    while time.monotonic() - sent < 120:
                        status = run([self.evowalk, "info", log])[2]
                        if "status:       stopped" in status:
                            break
                        time.sleep(0.02)
                    took = time.monotonic() - sent
                    subprocess.run(["scancel", job_id], env=env)
                    text = output.read_text() if output.exists() else ""
                    if "status:       stopped" not in status or "given up" not in text:
                        self.fail(case, f"Slurm {launcher}, {how}: {status} {text[-400:]}")
                    out.append((f"Slurm {launcher}, {how}", 0, took))
                    time.sleep(1)
        finally:
            run([cluster_sh, "stop", directory], 180)
        return out

    def stop_signals(self):
        case, n = "SIGINT/TERM/USR1 at random moments", self.trials(30)
        start, outcomes = time.monotonic(), {}
        for k in range(n):
            out = self.out / "signal"
            shutil.rmtree(out, ignore_errors=True)
            sig = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1)[k % 3]
            child = subprocess.Popen([self.evowalk, "run", self.job, "--quiet", "--out", out],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True, preexec_fn=default_signals)  # fmt: skip
            time.sleep(self.rng.uniform(0.0, 1.0))
            child.send_signal(sig)
            child.wait(120)
            log = out / "f" / "run.h5"
            # A signal in the first moments after exec, before the launcher's first instruction
            # blocks it (milliseconds on a loaded machine), ends the process as it would any
            # program: nothing was written, so nothing is lost.
            early = child.returncode == -sig and not log.exists() and not out.exists()
            status = run([self.evowalk, "info", log])[2]
            stopped = early or "status:       stopped" in status or \
                "status:       complete" in status  # fmt: skip
            key = f"{signal.Signals(sig).name}: " + ("killed before it started" if early else
                                                     f"exit {child.returncode}")  # fmt: skip
            outcomes[key] = outcomes.get(key, 0) + 1
            code, _, _ = run([self.evowalk, "run", self.job, "--quiet", "--out", out], 600)
            if (child.returncode != 0 and not early) or not stopped or code != 0 or \
                    not self.same_as_reference(log):  # fmt: skip
                self.fail(case, f"trial {k}: {key}, {status}")
        self.report(case, n, ", ".join(f"{k}: {v}" for k, v in sorted(outcomes.items())) +
                    "; all stopped, resumed to the reference's bits",
                    sum(1 for f in self.failures if f.startswith(case)), time.monotonic() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/faults")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--scale", type=float, default=1.0)
    cases = ["fuzz", "kill", "kill-mpi", "damage", "states", "memory", "disk", "concurrent",
             "signals", "long-signals"]  # fmt: skip
    parser.add_argument("--cases", default=",".join(cases), help=f"some of {','.join(cases)}")
    parser.add_argument("--long-generation", type=float, default=600.0,
                        help="seconds a generation of the long-signals case takes here")
    args = parser.parse_args()
    evowalk = str(Path(args.evowalk).resolve())
    campaign = Campaign(evowalk, Path(args.out).resolve(), random.Random(args.seed), args.scale)
    print(f"{'case':<34} {'trials':>6}  {'failures':>8}  {'wall_s':>7}  outcome")
    steps = {"fuzz": campaign.fuzzed_jobs, "kill": lambda: campaign.kills(mpi=False),
             "kill-mpi": lambda: campaign.kills(mpi=True), "damage": campaign.damaged_logs,
             "states": campaign.damaged_states, "memory": campaign.memory_hostile,
             "disk": campaign.disk_full,
             "concurrent": campaign.concurrent, "signals": campaign.stop_signals,
             "long-signals": lambda: campaign.stops_in_long_generations(args.long_generation)}  # fmt: skip
    for case in args.cases.split(","):
        if case not in steps:
            sys.exit(f"fault_campaign: --cases: no case {case!r}; the cases are {', '.join(cases)}")
        steps[case]()
    for failure in campaign.failures:
        print(f"FAILED {failure}")
    print(f"{len(campaign.failures)} failure(s)")
    return 1 if campaign.failures else 0


if __name__ == "__main__":
    sys.exit(main())
