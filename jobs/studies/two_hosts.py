#!/usr/bin/python3
"""What crossing from one host to another costs: two hosts made on this machine by
tests/hosts/two-hosts (network namespaces joined by a veth pair, Open MPI's TCP between them),
against the same ranks on one host (shared memory). Root only.

  collectives   2 ranks of one thread, 32 islands of 30 of the Rastrigin function (evaluations
                of microseconds, so that a generation is the runner's own work): per generation
                on rank 0, the gather of the results, the sharing of bred islands and the stop
                check, in ms, on one host and with one rank on each host; the median of REPEATS
  sweep queue   the uneven tiny sweep (32 points of up to 15 generations, each ending once it
                reaches fitness 0.22) on 4 ranks in groups of GROUP: on one host (the count in
                shared memory), on 2 hosts x 2 ranks with Open MPI's one-sided component for TCP
                turned on (the count on rank 0, reached over TCP), and on 2 hosts as Debian's
                Open MPI comes (no one-sided communication across hosts: the groups take the
                points in turn). Per launch: the balance (the sweep's wall time over the sum of
                its points' times / groups, 1 being perfect), the points each host ran, and how
                long taking a point from the queue took, on average and at most. A longest take
                near a point's length says that a leader waited for rank 0, busy with a point of
                its own and making no MPI call, to progress the count (passive target over TCP)

Usage: jobs/studies/two_hosts.py [--evowalk build/release/evowalk] [--out /tmp/two_hosts]
       [--repeats 3] [--groups 1,2]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import h5py

HERE = Path(__file__).resolve().parent
TWO_HOSTS = HERE.parent.parent / "tests" / "hosts" / "two-hosts"
COSTS_JOB = """[run]
name = "costs"
generations = 20
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 20

[ga]
population = 30
elitism = 2

[islands]
count = 32
interval = 1
"""
SWEEP = [str(HERE.parent / "tiny_sweep.toml"), "--set", "sweep.repeats=8", "--set",
         "run.generations=15", "--set", "run.fitness_threshold=0.22"]
ONE_SIDED_TCP = ["--mca", "osc", "pt2pt,sm,rdma"]


def launch(args, where, ranks_per_host, command, mpirun_options=()):
    """`evowalk COMMAND...` on one host (`where` = "one", all ranks there) or across the two
    (`where` = "two", ranks_per_host on each); its standard error."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    evowalk = [args.evowalk, *command]
    if where == "one":
        line = ["mpirun", "-n", str(2 * ranks_per_host), "--oversubscribe", "--bind-to", "none",
                *mpirun_options, *evowalk]
    else:
        line = [str(TWO_HOSTS), "mpirun", args.tag, str(ranks_per_host), *mpirun_options,
                "env", "OMP_NUM_THREADS=1", *evowalk]
    done = subprocess.run(line, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"two_hosts.py: {' '.join(line)} failed ({done.returncode}):\n{done.stderr}")
    return done.stderr


def collectives(args, where):
    """Per generation on rank 0: gather, sharing and stop check in ms, medians of the repeats."""
    job = args.out / "costs.toml"
    job.write_text(COSTS_JOB)
    parts = {"gather": [], "sharing": [], "stop_check": []}
    for r in range(args.repeats):
        summary = args.out / f"costs-{where}-{r}.json"
        launch(args, where, 1, ["run", str(job), "--out", str(args.out / "runs"), "--quiet",
                                "--restart", "--set", f'run.name="costs-{where}"',
                                "--summary-json", str(summary)])
        per_generation = json.loads(summary.read_text())["per_generation_ms"]
        for part, values in parts.items():
            values.append(per_generation[part])
    return {part: statistics.median(values) for part, values in parts.items()}


def sweep(args, where, group, mpirun_options=()):
    """One launch of the uneven sweep: balance, points per host, queue takes (ms)."""
    name = f"sweep-{where}-g{group}-{'tcp' if mpirun_options else 'default'}"
    summary_path = args.out / f"{name}.json"
    launch(args, where, 2, ["run", *SWEEP, "--out", str(args.out / "runs"), "--quiet",
                            "--restart", "--set", f'run.name="{name}"', "--set",
                            f"sweep.ranks_per_run={group}", "--summary-json",
                            str(summary_path)], mpirun_options)
    s = json.loads(summary_path.read_text())
    groups = 4 // group
    hosts = {}
    for point in (args.out / "runs" / name).iterdir():
        log = point / "run.h5"
        if log.exists():
            with h5py.File(log, "r") as f:
                for host in json.loads(f["provenance"][()])["hosts"]:
                    hosts[host] = hosts.get(host, 0) + 1
    queue = s["queue"]
    return {"balance": s["wall_seconds"] / (s["point_seconds"] / groups),
            "wall": s["wall_seconds"], "points": s["point_seconds"], "hosts": hosts,
            "shared": queue["shared"], "take_ms": queue["mean_seconds"] * 1000,
            "take_max_ms": queue["max_seconds"] * 1000}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", type=Path, default=Path("/tmp/two_hosts"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--groups", default="1,2")
    args = parser.parse_args()
    args.evowalk = str(Path(args.evowalk).resolve())
    args.tag = f"ews{os.getpid()}"
    args.out.mkdir(parents=True, exist_ok=True)
    subprocess.run([str(TWO_HOSTS), "up", args.tag], check=True)
    try:
        print("collectives, 2 ranks, 32 islands of 30, per generation on rank 0 (ms, median of "
              f"{args.repeats})")
        print(f"{'':<28} {'gather':>8} {'sharing':>8} {'stop check':>10}")
        for where, label in (("one", "one host, shared memory"), ("two", "two hosts, TCP")):
            c = collectives(args, where)
            print(f"{label:<28} {c['gather']:>8.3f} {c['sharing']:>8.3f} {c['stop_check']:>10.3f}")
        print("\nthe uneven sweep on 4 ranks: balance (1 is perfect), points per host, taking a "
              "point (ms)")
        print(f"{'':<40} {'group':>5} {'balance':>7} {'wall s':>6} {'take':>7} "
              f"{'longest':>8}  points per host")
        for group in (int(g) for g in args.groups.split(",")):
            for where, options, label in (
                    ("one", (), "one host, count in shared memory"),
                    ("two", ONE_SIDED_TCP, "two hosts, count over TCP (pt2pt)"),
                    ("two", (), "two hosts as Debian's Open MPI comes")):
                for _ in range(args.repeats):
                    w = sweep(args, where, group, options)
                    hosts = ", ".join(f"{h} {n}" for h, n in sorted(w["hosts"].items()))
                    print(f"{label:<40} {group:>5} {w['balance']:>7.3f} {w['wall']:>6.1f} "
                          f"{w['take_ms']:>7.2f} {w['take_max_ms']:>8.1f}  {hosts}"
                          f"{'' if w['shared'] else ' (in turn)'}")
    finally:
        subprocess.run([str(TWO_HOSTS), "down", args.tag], check=True)


if __name__ == "__main__":
    main()
