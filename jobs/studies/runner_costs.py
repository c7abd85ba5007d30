#!/usr/bin/python3
"""The runner's own costs, measured on R ranks and up to 1,024 islands, fitted, and projected to a
1,024-rank run of 5 s episodes.

Every run evaluates a benchmark function (Rastrigin, 20 genes): an evaluation of microseconds, so
that what a generation costs is the runner's alone (dealing, gathering the results, migration,
breeding, the collective that agrees on a stop, and the log). Each
run's figures come from its JSON summary (`evowalk run --summary-json`), per generation on
rank 0, the median of REPEATS runs.

  islands series   1 rank, ISLANDS islands of 30: breeding, migration and the writer's time
                   against the island count. The projection charges breeding every island to
                   every rank, as the runner did when this study was made; each rank now breeds
                   the islands it owns alone, and jobs/studies/log_costs.py projects that
  ranks series     R = RANKS ranks of one thread, rank 0 evaluating its share, 32 islands of 30
                   and the largest island count: bytes gathered, gather and stop-check time
                   against R. More ranks than this machine's cores are oversubscribed: each has
                   cores / R of a core, so its CPU work (the gather's copies) takes R / cores
                   times longer than on a core of its own, and the fit corrects for that
  writer rank      2 ranks, rank 0 only writing (parallel.writer_rank = "always"), walkers of
                   0.02 s episodes at the largest island count: a generation longer than its
                   write, as at scale, so what is left to the loop is handing each one over

The fits (least squares) and the projection are printed after the tables. The projection takes
the evaluation of a 5 s episode from a walker run measured here (steps/s on one thread).

Usage: jobs/studies/runner_costs.py [--evowalk build/release/evowalk] [--out out/runner_costs]
       [--repeats 3] [--ranks 1,2,4,8,16,32] [--islands 32,128,512,1024] [--generations 10]
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

POPULATION = 30
JOB = """[run]
name = "costs"
generations = {generations}
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 20

[ga]
population = {population}
elitism = 2

[islands]
count = {islands}
interval = 1
"""
REUSE = False  # --reuse: take the summaries an earlier run of the study left in OUT


def run(evowalk, out, name, ranks, islands, generations, extra=()):
    """One run; its JSON summary as a dict."""
    out.mkdir(parents=True, exist_ok=True)
    job = out / f"{name}.toml"
    job.write_text(JOB.format(generations=generations, population=POPULATION, islands=islands))
    summary = out / f"{name}.summary.json"
    if REUSE and summary.exists():
        return json.loads(summary.read_text())
    command = [evowalk, "run", str(job), "--out", str(out), "--quiet", "--restart",
               "--set", f"run.name={name}", "--set", "parallel.threads=1",
               "--summary-json", str(summary), *extra]
    env = dict(os.environ, OMP_NUM_THREADS="1", OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    if ranks > 1:
        command = ["mpirun", "-n", str(ranks), "--oversubscribe", "--bind-to", "none", *command]
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"runner_costs.py: {name} failed:\n{done.stderr}")
    return json.loads(summary.read_text())


def figures(s, generations):
    """Per generation: every part in ms, the gathered kB, the evaluations and the wall time in
    ms."""
    f = dict(s["per_generation_ms"])
    f["gathered_kb"] = s["gathered_bytes"] / generations / 1000
    f["evaluations"] = s["evaluations"] / generations
    f["wall"] = 1000 * s["wall_seconds"] / generations
    f["write_final"] = s.get("write_final_ms", 0)
    return f


def medians(runs):
    return {key: statistics.median(r[key] for r in runs) for key in runs[0]}


def series(evowalk, out, repeats, generations, points, extra=(), prefix=""):
    """{(ranks, islands): median figures} over `repeats` runs of each point, named
    PREFIX r<ranks>i<islands>_<repeat>."""
    table = {}
    for ranks, islands in points:
        runs = []
        for r in range(repeats):
            name = f"{prefix}r{ranks}i{islands}_{r}"
            runs.append(figures(run(evowalk, out, name, ranks, islands, generations, extra),
                                generations))
        table[(ranks, islands)] = medians(runs)
        m = table[(ranks, islands)]
        print(f"  R={ranks:<3} islands={islands:<5} wall {m['wall']:.1f} ms, breeding "
              f"{m['breeding']:.2f}, gather {m['gather']:.3f}, writer {m['writer']:.1f}",
              file=sys.stderr)
    return table


def print_table(title, table):
    print(title)
    print(f"{'R':>4} {'islands':>8} {'wall':>9} {'eval':>8} {'wait':>8} {'gather':>8} "
          f"{'kB in':>9} {'migr':>7} {'breed':>8} {'write':>7} {'writer':>8} {'stop':>7}")
    for (ranks, islands), m in sorted(table.items()):
        print(f"{ranks:>4} {islands:>8} {m['wall']:>9.2f} {m['evaluation']:>8.2f} "
              f"{m['waiting']:>8.2f} {m['gather']:>8.3f} {m['gathered_kb']:>9.1f} "
              f"{m['migration']:>7.3f} {m['breeding']:>8.2f} {m['write']:>7.2f} "
              f"{m['writer']:>8.2f} {m['stop_check']:>7.3f}")
    print()


def fit_linear(x, y):
    """Least squares y = a + b x; returns (a, b)."""
    b, a = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return a, b


def walker_rate(evowalk, out, repeats):
    """Steps/s of one thread on the walker, 5 s episodes (the quickstart job's walker)."""
    job = Path(__file__).resolve().parent.parent / "quickstart.toml"
    rates = []
    for r in range(repeats):
        summary = out / f"walker_{r}.summary.json"
        if REUSE and summary.exists():
            rates.append(json.loads(summary.read_text())["steps_per_second"])
            continue
        command = [evowalk, "run", str(job), "--out", str(out), "--quiet", "--restart",
                   "--set", "run.name=walker", "--set", "parallel.threads=1",
                   "--set", "sim.max_time=5", "--set", "sim.progress_window=0",
                   "--set", "run.fitness_threshold=2", "--set", "run.generations=3",
                   "--set", "islands.count=1", "--set", f"ga.population={POPULATION}",
                   "--summary-json", str(summary)]
        subprocess.run(command, check=True, capture_output=True,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
        rates.append(json.loads(summary.read_text())["steps_per_second"])
    return statistics.median(rates)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/runner_costs")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ranks", default="1,2,4,8,16,32")
    parser.add_argument("--islands", default="32,128,512,1024")
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--reuse", action="store_true",
                        help="take the runs' summaries from OUT where they exist")
    args = parser.parse_args()
    global REUSE
    REUSE = args.reuse
    evowalk = str(Path(args.evowalk).resolve())
    out = Path(args.out)
    ranks = [int(r) for r in args.ranks.split(",")]
    islands = [int(i) for i in args.islands.split(",")]
    g = args.generations

    print("islands series (1 rank)", file=sys.stderr)
    by_islands = series(evowalk, out, args.repeats, g, [(1, i) for i in islands])
    print("ranks series", file=sys.stderr)
    # Rank 0 keeps its share (a function's evaluations are so cheap that "auto" would make it a
    # writer rank at once): every rank is dealt the same.
    by_ranks = series(evowalk, out, args.repeats, g,
                      [(r, i) for i in (islands[0], islands[-1]) for r in ranks if r > 1],
                      ["--set", "parallel.writer_rank=never"])
    # With a function's evaluations the loop outruns its writer and waits for it; walkers of
    # 0.02 s episodes make a generation longer than its write, as 5 s episodes do at scale, so
    # what is left to the loop is handing each generation over.
    print("writer rank at the largest island count (walkers of 0.02 s)", file=sys.stderr)
    writer_rank = series(evowalk, out, args.repeats, 5, [(2, islands[-1])],
                         ["--set", "parallel.writer_rank=always", "--set", "task.kind=walker",
                          "--set", "sim.max_time=0.02", "--set", "sim.progress_window=0"],
                         prefix="writer_")
    rate = walker_rate(evowalk, out, args.repeats)

    print_table("per generation on rank 0, ms (median of %d runs; kB in: gathered)" % args.repeats,
                {**by_islands, **by_ranks})
    print_table("rank 0 as a writer rank (parallel.writer_rank = always), 2 ranks, walkers of "
                "0.02 s, 5 generations", writer_rank)

    # Fits: per island for the work every rank repeats, per individual for the writer.
    xs = islands
    breed_a, breed_b = fit_linear(xs, [by_islands[(1, i)]["breeding"] for i in xs])
    migr_a, migr_b = fit_linear(xs, [by_islands[(1, i)]["migration"] for i in xs])
    writer_a, writer_b = fit_linear([i * POPULATION for i in xs],
                                    [by_islands[(1, i)]["writer"] for i in xs])
    # Communication against R. With more ranks than cores each rank has cores / R of a core, and
    # the gather (copies in shared memory) is CPU work: its wall time times cores / R is what it
    # costs a rank that has its own core. Fitted against the megabytes each rank receives and
    # log2 R (the steps of a collective), over both island counts.
    cores = len(os.sched_getaffinity(0))
    rs = [r for r in ranks if r > 1]
    share = {r: min(1.0, cores / r) for r in rs}
    points = [(r, i) for i in (islands[0], islands[-1]) for r in rs]
    mb = [by_ranks[p]["gathered_kb"] / 1000 for p in points]
    gather = [by_ranks[p]["gather"] * share[p[0]] for p in points]
    design = np.column_stack([mb, [math.log2(p[0]) for p in points]])
    (per_mb, per_step), *_ = np.linalg.lstsq(design, np.asarray(gather), rcond=None)
    if per_step < 0:  # no cost per step to be seen: the copies alone
        per_step = 0.0
        (per_mb,), *_ = np.linalg.lstsq(design[:, :1], np.asarray(gather), rcond=None)
    stop = statistics.median(by_ranks[p]["stop_check"] * share[p[0]] for p in points)
    big = islands[-1]
    print("fits (ms)")
    print(f"  breeding  = {breed_a:.3f} + {1000 * breed_b:.2f} us x islands")
    print(f"  migration = {migr_a:.3f} + {1000 * migr_b:.3f} us x islands")
    print(f"  writer    = {writer_a:.3f} + {1000 * writer_b:.3f} us x individuals")
    print(f"  gather    = {per_mb:.3f} x MB received + {per_step:.4f} x log2 R "
          f"(wall x cores / R, {cores} cores)")
    for p, g_ms in zip(points, gather):
        print(f"    R={p[0]:<3} islands={p[1]:<5} {g_ms:8.3f} ms measured x share, "
              f"{per_mb * by_ranks[p]['gathered_kb'] / 1000 + per_step * math.log2(p[0]):8.3f} fitted")
    print(f"  stop      = {stop:.3f} (median of wall x cores / R)")
    # Each rank receives the results of the evaluations the others made: (R - 1) / R of them.
    per_result = [1000 * by_ranks[(r, big)]["gathered_kb"] /
                  ((r - 1) / r * by_ranks[(r, big)]["evaluations"]) for r in rs]
    result_bytes = statistics.median(per_result)
    print(f"  gathered  = (R - 1) / R x evaluations x {result_bytes:.1f} B "
          f"(per result at each R: {', '.join(f'{b:.1f}' for b in per_result)})")
    print()

    # The projection: 1,024 ranks of one thread, 1,024 islands of 30, 5 s episodes.
    R, I = 1024, 1024
    steps = 5 * 240
    evaluation = 1000 * POPULATION * steps / rate  # ms: each rank's 30 episodes
    wr = writer_rank[(2, big)]
    received = (R - 1) / R * I * (POPULATION - 2) * result_bytes  # elites are not evaluated again
    terms = {
        "evaluation, 30 episodes of 5 s on one thread": evaluation,
        "rank 0's share moved to the others (writer rank)": evaluation / (R - 1),
        "breeding every island": breed_a + breed_b * I,
        "migration": migr_a + migr_b * I,
        "gather: copies (fit)": per_mb * received / 1e6,
        "gather: collective steps (fit, log2 R)": per_step * math.log2(R),
        "gather: network at 10 GB/s (assumed, not measured)": received / 10e9 * 1000,
        "stop check (measured)": stop,
        "log write left to the loop (measured with a writer rank)": wr["write"],
    }
    total = sum(terms.values())
    print(f"projection: {R} ranks, {I} islands of {POPULATION}, 5 s episodes "
          f"({rate:.0f} steps/s per thread measured here), ms per generation")
    for name, value in terms.items():
        print(f"  {name:<58} {value:9.2f}")
    print(f"  {'generation':<58} {total:9.2f}")
    print(f"  parallel efficiency (evaluation / generation)              {evaluation / total:9.3f}")
    faster = evaluation / 2
    print(f"  with threads twice as fast ({2 * rate:.0f} steps/s): "
          f"{faster / (total - evaluation - evaluation / (R - 1) + faster * R / (R - 1)):.3f}")
    print(f"  each rank receives {received / 1e6:.1f} MB per generation; the run ends with "
          f"a wait of {wr['write_final']:.0f} ms for the writer's last generation (once)")
    writer = writer_a + writer_b * I * POPULATION
    print(f"  writer thread on rank 0: {writer:.0f} ms per generation, "
          f"{'within' if writer < evaluation else 'beyond'} the evaluation's {evaluation:.0f} ms")


if __name__ == "__main__":
    main()
