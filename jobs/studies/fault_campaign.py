#!/usr/bin/python3
"""The fault campaign: evowalk put through fuzzed job files, kill -9 at random moments, damaged
logs, a full disk, concurrent launches and stop signals at random moments. Prints, per case,
what happened; a case fails if a command crashed, hung, answered with an exit code other than
the documented ones, or if a log was lost or changed where it must not be.

Usage: jobs/studies/fault_campaign.py [--evowalk build/release/evowalk] [--out out/faults]
       [--seed 1] [--scale 1.0] [--cases fuzz,kill,...]   (scale multiplies the number of trials
       of each case)

Runs under /usr/bin/python3 (h5py, numpy). The disk-full case needs root (a tmpfs mounted in a
private mount namespace with unshare -m) and is skipped otherwise.
"""

import argparse
import hashlib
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


# The kill campaign's run: long enough that a hundred launches killed after 0.01-1.5 s each do not
# finish it.
LONG_RUN = ["--set", "run.generations=800"]


def run(command, timeout=60, env=None):
    """(exit code or "hang", seconds, output) of a command in a session of its own."""
    start = time.monotonic()
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                             start_new_session=True, text=True, errors="replace")  # fmt: skip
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

    def stop_signals(self):
        case, n = "SIGINT/TERM/USR1 at random moments", self.trials(30)
        start, outcomes = time.monotonic(), {}
        for k in range(n):
            out = self.out / "signal"
            shutil.rmtree(out, ignore_errors=True)
            sig = (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1)[k % 3]
            child = subprocess.Popen([self.evowalk, "run", self.job, "--quiet", "--out", out],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)  # fmt: skip
            time.sleep(self.rng.uniform(0.0, 1.0))
            child.send_signal(sig)
            child.wait(120)
            status = run([self.evowalk, "info", out / "f" / "run.h5"])[2]
            stopped = "status:       stopped" in status or "status:       complete" in status
            key = f"{signal.Signals(sig).name}: exit {child.returncode}"
            outcomes[key] = outcomes.get(key, 0) + 1
            code, _, _ = run([self.evowalk, "run", self.job, "--quiet", "--out", out], 600)
            if child.returncode != 0 or not stopped or code != 0 or \
                    not self.same_as_reference(out / "f" / "run.h5"):  # fmt: skip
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
    cases = ["fuzz", "kill", "kill-mpi", "damage", "disk", "concurrent", "signals"]
    parser.add_argument("--cases", default=",".join(cases), help=f"some of {','.join(cases)}")
    args = parser.parse_args()
    evowalk = str(Path(args.evowalk).resolve())
    campaign = Campaign(evowalk, Path(args.out).resolve(), random.Random(args.seed), args.scale)
    print(f"{'case':<34} {'trials':>6}  {'failures':>8}  {'wall_s':>7}  outcome")
    steps = {"fuzz": campaign.fuzzed_jobs, "kill": lambda: campaign.kills(mpi=False),
             "kill-mpi": lambda: campaign.kills(mpi=True), "damage": campaign.damaged_logs,
             "disk": campaign.disk_full, "concurrent": campaign.concurrent,
             "signals": campaign.stop_signals}  # fmt: skip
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
