#!/usr/bin/python3
"""What sensing buys: open-loop controllers against closed-loop ones at equal evaluations.

Each ARM is a controller with the algorithm that evolves it; each TASK a job of jobs/tasks/
(sensing_push: pushes every 2 s; sensing_rough: rough ground; sensing_heldout: rough ground,
trained on 3 grounds, scored on 100 held-out ones). Every (task, arm, seed) is one run of the
task's budget (run.evaluations, or --budget), in OUT/TASK/ARM/seed-S; runs go JOBS at a time, one
thread each, and a run already complete is skipped, so a stopped study resumes when run again.

A run's score is its best walker's mean fitness on 100 held-out scenarios, which the search never
saw (`evowalk evaluate --from RUN --best --scenarios 100 --scenario-seed 1000000 + S`): new
grounds on sensing_rough and sensing_heldout, new push directions and friction on sensing_push.
For each task the tables give every arm's median and IQR of that score and of the final best
fitness (on the training scenarios), and for each pair of arms the two-sided Mann-Whitney U
p-value and the Vargha-Delaney A12 (the first arm's scores larger). With --ablate-feedback, each
cpg arm's best walkers are scored again with their load feedback gene set to 0: what the
feedback the search evolved does for the gait it found.

Usage: jobs/studies/sensing_study.py [--evowalk build/release/evowalk] [--out out/sensing]
       [--tasks push,heldout] [--arms sine_ga,cpg_ga] [--seeds 1:10] [--budget N] [--jobs 2]
       [--ablate-feedback]
"""

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
try:  # from the repository
    from analysis import load_run, significance
except ImportError:  # installed (cmake --install), beside the package evowalk_analysis
    from evowalk_analysis import load_run, significance

# Each arm: its controller and algorithm, as --set assignments.
ARMS = {
    "sine_ga": ['controller.kind="sine"', 'algorithm.kind="ga"'],
    "sine_cmaes": ['controller.kind="sine"', 'algorithm.kind="cmaes"'],
    "seed_ga": ['controller.kind="seed"', 'algorithm.kind="ga"'],
    "cpg_ga": ['controller.kind="cpg"', 'algorithm.kind="ga"'],
    "cpg_open_ga": ['controller.kind="cpg"', 'algorithm.kind="ga"',
                    'controller.ranges.feedback=[0.0, 0.0]'],
    "cpg_cmaes": ['controller.kind="cpg"', 'algorithm.kind="cmaes"'],
    "linear_ga": ['controller.kind="linear"', 'algorithm.kind="ga"'],
    "mlp16_ga": ['controller.kind="mlp"', "controller.hidden=[16]", 'algorithm.kind="ga"'],
    "linear_pgpe": ['controller.kind="linear"', 'algorithm.kind="pgpe"', 'pgpe.start="centre"'],
    "linear_openai_es": ['controller.kind="linear"', 'algorithm.kind="openai_es"',
                         'openai_es.start="centre"'],
    "mlp16_pgpe": ['controller.kind="mlp"', "controller.hidden=[16]", 'algorithm.kind="pgpe"',
                   'pgpe.start="centre"'],
    "mlp_pgpe": ['controller.kind="mlp"', 'algorithm.kind="pgpe"', 'pgpe.start="centre"'],
}
TASKS = ("push", "rough", "heldout")
HELD_OUT = 100
HELD_OUT_SEED = 1_000_000


def seeds_of(text):
    first, count = (int(v) for v in text.split(":"))
    return list(range(first, first + count))


def run_one(args, task, arm, seed):
    """Runs (or resumes, or skips) one run; returns its held-out score and its final best."""
    out = Path(args.out) / task / arm / f"seed-{seed}"
    command = [args.evowalk, "run", f"jobs/tasks/sensing_{task}.toml", "--quiet", "--out", str(out),
               "--set", f"run.seed={seed}"]
    if args.budget:
        command += ["--set", f"run.evaluations={args.budget}"]
    for assignment in ARMS[arm]:
        command += ["--set", assignment]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed:\n{done.stdout}{done.stderr}")
    log = out / f"sensing_{task}" / "run.h5"
    best = float(load_run(log, population=False).generation["best_fitness"].values.max())
    return held_out_mean(args, ["--from", str(log), "--best"], seed), best


def held_out_mean(args, walker, seed):
    """The mean fitness of the walker that `walker` (evaluate's options) names over the HELD_OUT
    scenarios keyed by HELD_OUT_SEED + seed."""
    command = [args.evowalk, "evaluate", *walker, "--json", "--scenarios", str(HELD_OUT),
               "--scenario-seed", str(HELD_OUT_SEED + seed)]
    held = subprocess.run(command, env=dict(os.environ, OMP_NUM_THREADS="1"),
                          capture_output=True, text=True)
    if held.returncode != 0:
        raise SystemExit(f"{' '.join(command[:4])} failed:\n{held.stdout}{held.stderr}")
    scenarios = json.loads(held.stdout)["scenarios"]
    return sum(s["fitness"] for s in scenarios) / len(scenarios)


def without_feedback(args, task, arm, seed):
    """The held-out score of the run's best cpg walker with its load feedback gene set to 0."""
    log = Path(args.out) / task / arm / f"seed-{seed}" / f"sensing_{task}" / "run.h5"
    with h5py.File(log, "r") as f:
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in f["genome/name"][()]]
        fitness = f["population/fitness"][()]
        where = np.unravel_index(np.nanargmax(fitness), fitness.shape)
        genome = f["population/genome"][where].copy()
        job = f["job"][()]
    genome[names.index("feedback")] = 0.0
    job_file = log.with_name("feedback_off.toml")
    job_file.write_text(job.decode() if isinstance(job, bytes) else str(job))
    return held_out_mean(args, ["--job", str(job_file), "--genome",
                                ",".join(repr(float(v)) for v in genome)], seed)


def print_table(title, seeds, arms, scores):
    """Each arm's median and IQR of `scores` (arm -> values), then every pair's U, p and A12."""
    print(f"\n{title}, seeds {seeds[0]}-{seeds[-1]}")
    for arm in arms:
        median, q1, q3 = significance.median_iqr(scores[arm])
        print(f"  {arm:18s} median {median:.4f}  IQR [{q1:.4f}, {q3:.4f}]")
    for a, b in itertools.combinations(arms, 2):
        x, y = scores[a], scores[b]
        u, p = significance.mann_whitney(x, y)
        print(f"  {a} vs {b}: U = {u:.1f}, p = {p:.3g}, A12 = {significance.a12(x, y):.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/sensing")
    parser.add_argument("--tasks", default="push,heldout")
    parser.add_argument("--arms", default="sine_ga,cpg_ga")
    parser.add_argument("--seeds", default="1:10", help="FIRST:COUNT")
    parser.add_argument("--budget", type=int, default=0, help="evaluations (default: the task's)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time")
    parser.add_argument("--ablate-feedback", action="store_true",
                        help="also score each cpg arm's best walkers with their load feedback 0")
    args = parser.parse_args()
    tasks = args.tasks.split(",")
    arms = args.arms.split(",")
    for name in tasks:
        if name not in TASKS:
            parser.error(f"--tasks: no task {name!r}; expected some of {', '.join(TASKS)}")
    for name in arms:
        if name not in ARMS:
            parser.error(f"--arms: no arm {name!r}; expected some of {', '.join(ARMS)}")
    seeds = seeds_of(args.seeds)
    work = list(itertools.product(tasks, arms, seeds))
    with ThreadPoolExecutor(args.jobs) as pool:
        scores = list(pool.map(lambda w: run_one(args, *w), work))
    held, best = {}, {}
    for (task, arm, seed), (score, final) in zip(work, scores):
        held.setdefault(task, {}).setdefault(arm, []).append(score)
        best.setdefault(task, {}).setdefault(arm, []).append(final)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "scores.json").write_text(json.dumps(
        {"seeds": seeds, "budget": args.budget or "the task's", "held_out": held,
         "final_best": best}, indent=1))
    for task in tasks:
        print_table(f"{task}: mean fitness on {HELD_OUT} held-out scenarios", seeds, arms,
                    held[task])
        print_table(f"{task}: final best (training scenarios)", seeds, arms, best[task])
        for arm in arms if args.ablate_feedback else ():
            if 'controller.kind="cpg"' not in ARMS[arm] or "feedback" in " ".join(ARMS[arm]):
                continue
            with ThreadPoolExecutor(args.jobs) as pool:
                off = list(pool.map(lambda seed: without_feedback(args, task, arm, seed), seeds))
            drops = [a - b for a, b in zip(held[task][arm], off)]
            median, q1, q3 = significance.median_iqr(off)
            print(f"  {arm} with its feedback set to 0: median {median:.4f}  IQR [{q1:.4f}, "
                  f"{q3:.4f}]; paired drop median {statistics.median(drops):.4f}, lower on "
                  f"{sum(d > 0 for d in drops)} of {len(drops)} seeds")


if __name__ == "__main__":
    main()
