#!/usr/bin/python3
"""pyribs' sphere benchmark: evowalk's quality-diversity algorithms against pyribs' table.

Each ALGORITHM runs jobs/lp_sphere_map_elites.toml (the 100-D linear-projection sphere, a 100 x
100 archive, 540 solutions an iteration for 10,000 iterations) with its own settings, once per
seed, as OUT/ALGORITHM-seedS/run.h5, two runs at a time; a complete run is skipped, and a cut
short one resumed, when the script runs again. For each algorithm the table gives the mean and sd over the seeds of the final
QD-score (pyribs': the sum of its 0-100 objective over the filled cells) and coverage, against
pyribs' mean of 20 trials (docs/examples/sphere.md), and whether each is within 5% of pyribs'.

Usage: jobs/studies/pyribs_sphere.py [--evowalk build/release/evowalk] [--out out/pyribs_sphere]
       [--algorithms map_elites,line_map_elites] [--seeds 1:10] [--jobs 2]
"""

import argparse
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPOSITORY))
try:  # from the repository
    from analysis import load_run
except ImportError:  # installed (cmake --install), beside the package evowalk_analysis
    from evowalk_analysis import load_run

JOB = REPOSITORY / "jobs" / "lp_sphere_map_elites.toml"
# Each algorithm: its --set assignments on the job, and pyribs' (QD-score, coverage %) over 20
# trials at 10,000 iterations.
# CMA-ME and CMA-MAE are pyribs' 15 emitters of 36 samples, sigma0 0.5 (0.0025 of the box), with
# only the latest generations' emitter states logged (680 kB a generation otherwise).
ALGORITHMS = {
    "map_elites": ([], (416_111.64, 50.72)),
    "line_map_elites": (["map_elites.line_sigma=0.2"], (491_013.92, 60.44)),
    "cma_me": (['algorithm.kind="cma_me"', "cma_me.emitters=15", "cma_me.sigma0=0.0025",
                'log.state="latest"'], (456_678.01, 55.84)),
    "cma_mae": (['algorithm.kind="cma_mae"', "cma_mae.emitters=15", "cma_mae.sigma0=0.0025",
                 "cma_mae.learning_rate=0.01", "cma_mae.threshold_min=-100",
                 'log.state="latest"'], (633_368.55, 81.02)),
}  # fmt: skip
# The same with pyribs' rank-one covariance update (c1^2 for c1), which its table was made with.
for _name in ("cma_me", "cma_mae"):
    _sets, _reference = ALGORITHMS[_name]
    ALGORITHMS[_name + "_pyribs"] = (_sets + [f'{_name}.rank_one="pyribs"'], _reference)


def run(args, algorithm, seed):
    """One trial (skipped if complete); its final (QD-score, coverage %)."""
    name = f"{algorithm}-seed{seed}"
    sets = ALGORITHMS[algorithm][0] + [f"run.seed={seed}", f"run.name={name}"]
    command = [args.evowalk, "run", str(JOB), "--out", args.out, "--quiet"]
    for assignment in sets:
        command += ["--set", assignment]
    path = Path(args.out) / name / "run.h5"
    if not (path.exists() and load_run(path, population=False).status == "complete"):
        # One thread a trial: the trials run side by side.
        environment = dict(os.environ, OMP_NUM_THREADS="1")
        done = subprocess.run(command, capture_output=True, text=True, env=environment)
        if done.returncode != 0:
            sys.exit(f"pyribs_sphere.py: {' '.join(command)} failed:\n{done.stderr}")
    log = load_run(path)
    return float(log.qd_score(0).values[-1]), 100 * float(log.coverage(0).values[-1])


def seeds_of(text):
    first, _, last = text.partition(":")
    return list(range(int(first), int(last or first) + 1))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/pyribs_sphere")
    parser.add_argument("--algorithms", default=",".join(ALGORITHMS))
    parser.add_argument("--seeds", default="1:10")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    algorithms = args.algorithms.split(",")
    for a in algorithms:
        if a not in ALGORITHMS:
            sys.exit(f"pyribs_sphere.py: --algorithms: '{a}' is not one of {', '.join(ALGORITHMS)}")
    trials = [(a, s) for a in algorithms for s in seeds_of(args.seeds)]
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda t: run(args, *t), trials))
    print("| algorithm | trials | QD-score, mean +- sd | pyribs | within 5% | coverage, mean +- sd "
          "| pyribs | within 5% |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    for a in algorithms:
        mine = np.array([r for (b, _), r in zip(trials, results) if b == a])
        qd, coverage = mine[:, 0], mine[:, 1]
        ref_qd, ref_coverage = ALGORITHMS[a][1]
        sd = lambda v: v.std(ddof=1) if len(v) > 1 else float("nan")  # noqa: E731
        near = lambda v, ref: "yes" if abs(v.mean() - ref) <= 0.05 * ref else "NO"  # noqa: E731
        print(f"| {a} | {len(mine)} | {qd.mean():,.0f} +- {sd(qd):,.0f} | {ref_qd:,.0f} | "
              f"{near(qd, ref_qd)} ({100 * (qd.mean() / ref_qd - 1):+.2f}%) | "
              f"{coverage.mean():.2f} +- {sd(coverage):.2f}% | {ref_coverage:.2f}% | "
              f"{near(coverage, ref_coverage)} ({100 * (coverage.mean() / ref_coverage - 1):+.2f}%) |")  # fmt: skip


if __name__ == "__main__":
    main()
