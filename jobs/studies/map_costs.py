#!/usr/bin/python3
"""What a behaviour-performance map costs: the log's bytes per evaluation and per insertion, the
evaluations per second, and the projection of the log of a map of 10^7 evaluations; with --map,
the coverage of a map run against its evaluations.

Each policy ([log] genomes "all" and "elites") runs JOB (jobs/gait_map.toml: CVT-MAP-Elites of
10,000 cells over the four legs' duty factors) to two budgets of evaluations, E1 < E2, on RANKS
ranks. What grows with the evaluations is the difference of the two logs over E2 - E1: every
dataset's storage but latest/ (two generations whatever the length) and the header (the
centres, the job). Of it, archive/ grows with the insertions (one row per cell a generation
changed): its bytes per row, and the rows per evaluation between E1 and E2, the tail rate. The
projection to 10^7 evaluations: the header, plus 10^7 times the bytes per evaluation beside
archive/, plus archive/ at the tail rate, and at its bound (every evaluation an insertion).

With --project, rank 0's own costs per generation (breeding: telling the archive and making the
next batch; sharing: the genomes sent and what the log takes in; the write hand-over; the stop
check) are measured on 2 ranks at two batch sizes on a stand-in of microsecond evaluations (a
25-gene function, a CVT of 10,000 cells over four of its genes), per warm generation (the
difference of runs of 3G and G generations), fitted as a line in the batch, and projected to a map
of 4 x 10^7 evaluations on 1,024 ranks of one core, 40 walkers a rank a generation: the gather at
runner_costs.py's measured 2.08 ms per MB of 200-byte results, its stop check, and a walker's
evaluation as measured here (--seconds-per-walker: 2 cores over the costs' eval/s).

Usage: jobs/studies/map_costs.py [--evowalk build/release/evowalk] [--out out/map_costs]
       [--job jobs/gait_map.toml] [--evaluations 2000,6000] [--policies all,elites] [--ranks 2]
       jobs/studies/map_costs.py --map out/gait_map/run.h5 [--points 12]
       jobs/studies/map_costs.py --project [--batches 4096,16384] [--generations 3]
       [--seconds-per-walker 0.02]
"""

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import h5py
import numpy as np

TARGET = 10**7  # evaluations of the projected map


def storage(log):
    """Each dataset's bytes on disk."""
    sizes = {}
    with h5py.File(log, "r") as f:
        f.visititems(lambda name, d: sizes.__setitem__(name, d.id.get_storage_size())
                     if isinstance(d, h5py.Dataset) else None)  # fmt: skip
        rows = len(f["archive/cell"]) if "archive/cell" in f else 0
        evaluations = int(f["generation/evaluations"][()].sum())
    return sizes, rows, evaluations


def launch(name, command, ranks, **env):
    """Runs `command` on `ranks` ranks (mpirun above 1), exiting with its output if it fails."""
    env = {"PATH": "/usr/bin:/bin", "OMPI_ALLOW_RUN_AS_ROOT": "1",
           "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1", **env}  # fmt: skip
    if ranks > 1:
        command = ["mpirun", "-n", str(ranks), "--oversubscribe", "--bind-to", "none", *command]
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        sys.exit(f"map_costs.py: {name} failed:\n{done.stderr}")


def run(args, policy, evaluations):
    """One run of the job to `evaluations`; its log's storage and the summary's figures."""
    name = f"map_{policy}_{evaluations}"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = out / f"{name}.summary.json"
    command = [args.evowalk, "run", args.job, "--out", str(out), "--quiet", "--restart",
               "--set", f"run.name={name}", "--set", f"run.evaluations={evaluations}",
               "--set", f'log.genomes="{policy}"', "--summary-json", str(summary)]  # fmt: skip
    launch(name, command, args.ranks)
    s = json.loads(summary.read_text())
    sizes, rows, spent = storage(out / name / "run.h5")
    return {"sizes": sizes, "rows": rows, "evaluations": spent,
            "per_second": s["evaluations"] / s["wall_seconds"]}  # fmt: skip


def header_bytes(sizes):
    """What a log holds whatever its length: its header datasets and latest/."""
    fixed = ("job", "provenance", "status", "generations_completed")
    return sum(v for n, v in sizes.items()
               if n in fixed or n.startswith(("genome/", "algorithm/", "latest/"))
               or n == "archive/centre")  # fmt: skip


def costs(args):
    first, second = (int(e) for e in args.evaluations.split(","))
    print(f"{args.job} on {args.ranks} ranks, budgets {first} and {second} evaluations; "
          f"projected to {TARGET:.0e}")
    print(f"{'policy':8} {'B/eval':>8} {'of it archive/':>15} {'B/insertion':>12} "
          f"{'insertions/eval':>16} {'eval/s':>7} {'10^7 (tail rate)':>17} "
          f"{'10^7 (bound)':>13}")  # fmt: skip
    for policy in args.policies.split(","):
        a, b = run(args, policy, first), run(args, policy, second)
        grown = {}
        for name in b["sizes"]:
            grown[name] = b["sizes"][name] - a["sizes"].get(name, 0)
        n = b["evaluations"] - a["evaluations"]
        fixed = header_bytes(b["sizes"])
        archive = sum(v for k, v in grown.items() if k.startswith("archive/") and k != "archive/centre")
        other = sum(grown.values()) - archive - (header_bytes(b["sizes"]) - header_bytes(a["sizes"]))
        per_insertion = sum(v for k, v in b["sizes"].items() if k.startswith("archive/")
                            and k != "archive/centre") / max(b["rows"], 1)  # fmt: skip
        rate = (b["rows"] - a["rows"]) / n
        tail = fixed + TARGET * (other / n + rate * per_insertion)
        bound = fixed + TARGET * (other / n + per_insertion)
        print(f"{policy:8} {(other + archive) / n:8.1f} {archive / n:15.1f} {per_insertion:12.1f} "
              f"{rate:16.4f} {b['per_second']:7.1f} {tail / 1e9:14.2f} GB {bound / 1e9:10.2f} GB")


def coverage(args):
    """Coverage and QD-score of a map run against its evaluations, at `points` generations."""
    # swmr: a live map run can be followed as it grows.
    with h5py.File(args.map, "r", swmr=True) as f:
        cells = int(f["algorithm/archive_cells"][0])
        n = int(f["generations_completed"][()])
        spent = np.cumsum(f["generation/evaluations"][:n])
        wall = np.cumsum(f["generation/wall_seconds"][:n])
        changes = f["archive/changes"][:n, 0]
        rows = int(changes.sum())
        cell = f["archive/cell"][:rows]
        island = f["archive/island"][:rows]
        fitness = f["archive/value"][:rows, 0]
        job = f["job"][()]
    job = job.decode() if isinstance(job, bytes) else str(job)
    offset = float(tomllib.loads(job.rstrip("\0")).get("map_elites", {}).get("qd_offset", 0.0))
    if np.any(island != 0):
        sys.exit("map_costs.py: --map reads island 0's archive; this log has more islands")
    ends = np.cumsum(changes)
    best = np.full(cells, np.nan)
    print(f"{args.map}: {cells} cells, {spent[-1]} evaluations in {wall[-1]:.0f} s "
          f"({spent[-1] / wall[-1]:.1f} per second)")
    print(f"{'evaluations':>12} {'coverage':>9} {'QD-score':>10} {'seconds':>8}")
    marks = set(np.unique(np.linspace(0, n - 1, args.points).round().astype(int)))
    start = 0
    for g in range(n):
        best[cell[start : ends[g]]] = fitness[start : ends[g]]
        start = ends[g]
        if g in marks:
            filled = ~np.isnan(best)
            score = float(np.sum(best[filled] - offset))
            print(f"{spent[g]:12d} {filled.mean():9.4f} {score:10.1f} {wall[g]:8.0f}")


# The stand-in for the walker's map in the projection: a function of the sine controller's 25
# genes, the first four its descriptors, the same CVT and log policy; its evaluations take
# microseconds, so that what a generation costs is the runner's alone.
STAND_IN = """[run]
name = "{name}"
generations = {generations}
fitness_threshold = 1e9

[task]
kind = "sphere"
dimension = 25

[algorithm]
kind = "map_elites"

[map_elites]
descriptors = ["x0", "x1", "x2", "x3"]
cells = 10000
cvt_samples = 200000

[ga]
population = {population}
elitism = 0

[log]
genomes = "elites"
"""
RANKS, MAP_EVALUATIONS, MINUTES = 1024, 40_000_000, 20
PER_RANK = 40  # walkers each rank evaluates a generation at scale
GATHER_MS_PER_MB, RESULT_BYTES, STOP_MS = 2.08, 200.0, 1.03  # runner_costs.py's, as log_costs.py


def stand_in(args, population, generations):
    """Rank 0's milliseconds per generation on 2 ranks, by part, from the run's summary."""
    name = f"stand_in_{population}_{generations}"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    job = out / f"{name}.toml"
    job.write_text(STAND_IN.format(name=name, generations=generations, population=population))
    summary = out / f"{name}.summary.json"
    command = [args.evowalk, "run", str(job), "--out", str(out), "--quiet", "--restart",
               "--set", "parallel.threads=1", "--summary-json", str(summary)]  # fmt: skip
    launch(name, command, 2, OMP_NUM_THREADS="1")
    ms = json.loads(summary.read_text())["per_generation_ms"]
    # Rank 0's own: its waits at the exchanges' barriers are for the other rank, not work.
    ms["sharing"] -= ms["sharing_wait"]
    return {k: v * generations for k, v in ms.items()}


def project(args):
    """Rank 0's costs per warm generation against the batch, fitted, and the 1,024-rank map."""
    batches = [int(b) for b in args.batches.split(",")]
    short, long = args.generations, 3 * args.generations
    parts = ("breeding", "sharing", "write", "stop_check")
    warm = {}
    for batch in batches:
        a, b = stand_in(args, batch, short), stand_in(args, batch, long)
        warm[batch] = {k: (b[k] - a[k]) / (long - short) for k in parts}
    print(f"rank 0 per warm generation on 2 ranks, ms (the stand-in: 25 genes, a CVT of 10,000 "
          f"cells over 4 of them; runs of {long} and {short} generations)")
    print(f"{'batch':>7} " + " ".join(f"{k:>10}" for k in parts))
    for batch in batches:
        print(f"{batch:7d} " + " ".join(f"{warm[batch][k]:10.2f}" for k in parts))
    fits = {}
    for k in parts:
        slope, intercept = np.polyfit(batches, [warm[b][k] for b in batches], 1)
        fits[k] = (max(intercept, 0.0), max(slope, 0.0))
    seconds = args.seconds_per_walker
    batch = RANKS * PER_RANK
    terms = {k: fits[k][0] + fits[k][1] * batch for k in ("breeding", "sharing", "write")}
    terms["gather"] = batch * RESULT_BYTES / 1e6 * GATHER_MS_PER_MB
    terms["stop_check"] = STOP_MS
    evaluation = PER_RANK * seconds * 1000
    overhead = sum(terms.values())
    generations = MAP_EVALUATIONS / batch
    minutes = generations * (evaluation + overhead) / 60000
    print(f"projection: {MAP_EVALUATIONS:.0e} evaluations on {RANKS} ranks of one core, one "
          f"archive, {PER_RANK} walkers a rank a generation (batch {batch}), "
          f"{seconds * 1000:.1f} ms a walker (measured here)")
    print("  per generation, ms: evaluation " + f"{evaluation:.0f}; " +
          ", ".join(f"{k} {v:.1f}" for k, v in terms.items()))
    print(f"  efficiency {evaluation / (evaluation + overhead):.3f}; {generations:.0f} generations "
          f"in {minutes:.1f} min (goal: at most {MINUTES} min at efficiency >= 0.9)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/map_costs")
    parser.add_argument("--job", default="jobs/gait_map.toml")
    parser.add_argument("--evaluations", default="2000,6000")
    parser.add_argument("--policies", default="all,elites")
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--map", help="a map run's log: its coverage against its evaluations")
    parser.add_argument("--points", type=int, default=12)
    parser.add_argument("--project", action="store_true",
                        help="fit rank 0's costs on a stand-in and project the 1,024-rank map")
    parser.add_argument("--batches", default="4096,16384")
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--seconds-per-walker", type=float, default=0.020,
                        help="one core's time for one walker of the map (from the costs' eval/s)")
    args = parser.parse_args()
    if args.map:
        coverage(args)
    elif args.project:
        project(args)
    else:
        costs(args)


if __name__ == "__main__":
    main()
