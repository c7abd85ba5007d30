#!/usr/bin/python3
"""Intelligent Trial and Error against its baselines: maps x damages, each adapted four ways.

Every map (a run.h5 of a MAP-Elites run, such as each repeat of studies/adapt_maps.toml) meets
every damage of DAMAGES. For each (map, damage) `evowalk adapt` runs:
- ite: the map and a Gaussian process, at most TRIALS trials (stopping at alpha);
- best: the map's best elite on the damaged walker, unadapted (one trial);
- random and ga at equal cost: as many trials as ite spent there, elites drawn uniformly from
  the map, or the GA from scratch on the damaged walker (seeded by the map's seed);
- random_max and ga_max: the same at TRIALS trials.
With --ceiling, also every elite of the map once (random at as many trials as the map has
elites): the best the map holds for that damage, which ite's score is reported against.
A (map, damage)'s score under a method is the best fitness of its trials (the flat_speed task:
body lengths per second). The tables give each method's median and IQR per damage and over all,
ite's trials, and ite against each other method: two-sided Mann-Whitney U p-value and the
Vargha-Delaney A12 (ite's scores larger), over every (map, damage). The goals (issue 25): ite's
median at least twice best's; at most TRIALS trials, median at most 10; ahead of random and ga at
p < 0.01. Every adaptation is logged in OUT/map-SEED/DAMAGE/METHOD.h5 and skipped when run again.

Usage: jobs/studies/adapt_study.py --maps out/adapt_maps [--evowalk build/release/evowalk]
       [--out out/adapt_study] [--trials 20] [--damages all] [--jobs 2] [--json FILE] [--ceiling]
       [--alpha 0.9] [--kappa 0.05] [--length 0.2] [--variance 1]
"""

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
try:  # from the repository
    from analysis import significance
except ImportError:  # installed (cmake --install), beside the package evowalk_analysis
    from evowalk_analysis import significance

# The five damages: a --damage spec each.
DAMAGES = {
    "missing_front_left": "missing_lower,leg=front_left",
    "missing_hind_right": "missing_lower,leg=hind_right",
    "locked_front_right_elbow": "locked,leg=front_right,joint=elbow,angle=0",
    "weak_hind_left_shoulder": "weak,leg=hind_left,joint=shoulder,fraction=0.1",
    "short_front_right": "short,leg=front_right,fraction=0.3",
}
METHODS = ["ite", "best", "random", "ga", "random_max", "ga_max"]


def maps_in(path):
    """The maps: path itself if a run.h5, else every run.h5 below it, by seed."""
    path = Path(path)
    logs = [path] if path.is_file() else sorted(path.glob("*/run.h5"))
    if not logs:
        sys.exit(f"adapt_study.py: no run.h5 in {path}")
    seeded = []
    for log in logs:
        with h5py.File(log, "r", swmr=True) as f:
            seeded.append((int(f.attrs["seed"]), log))
    return sorted(seeded)


def adapt(args, log, out, damage, method, trials, seed):
    """One adaptation (skipped if its log exists); its log's path."""
    if out.exists():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    kind = method.removesuffix("_max")
    command = [args.evowalk, "adapt", str(log), "--damage", DAMAGES[damage], "--method", kind,
               "--trials", str(trials), "--seed", str(seed), "--out", str(out) + ".part",
               "--alpha", str(args.alpha), "--kappa", str(args.kappa),
               "--length", str(args.length), "--variance", str(args.variance)]  # fmt: skip
    Path(str(out) + ".part").unlink(missing_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        sys.exit(f"adapt_study.py: {' '.join(command)} failed:\n{done.stdout}{done.stderr}")
    os.replace(str(out) + ".part", out)
    return out


def score(log):
    """(best fitness of the trials, trials, the map's best intact fitness)."""
    with h5py.File(log, "r") as f:
        return float(np.max(f["trial/fitness"][()])), len(f["trial/fitness"]), \
            float(np.max(f["map/fitness"][()]))  # fmt: skip


def run_condition(args, seed, log, damage):
    """Every method on one (map, damage): {method: (score, trials)}."""
    where = Path(args.out) / f"map-{seed}" / damage
    results = {}
    for method in ["ite", "best"]:
        trials = args.trials if method == "ite" else 1
        results[method] = score(adapt(args, log, where / f"{method}.h5", damage, method, trials,
                                      seed))  # fmt: skip
    spent = results["ite"][1]
    for method in ["random", "ga", "random_max", "ga_max"]:
        trials = args.trials if method.endswith("_max") else spent
        results[method] = score(adapt(args, log, where / f"{method}.h5", damage, method, trials,
                                      seed))  # fmt: skip
    if args.ceiling:
        results["ceiling"] = score(adapt(args, log, where / "ceiling.h5", damage, "random_max",
                                         100_000, seed))  # fmt: skip
    return results


def fmt_median(values):
    median, q1, q3 = significance.median_iqr(values)
    return f"{median:.3f} [{q1:.3f}, {q3:.3f}]"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--maps", required=True)
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/adapt_study")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--damages", default="all")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json")
    parser.add_argument("--alpha", type=float, default=0.9)
    parser.add_argument("--kappa", type=float, default=0.05)
    parser.add_argument("--length", type=float, default=0.2)
    parser.add_argument("--variance", type=float, default=1.0)
    parser.add_argument("--ceiling", action="store_true")
    args = parser.parse_args()
    damages = list(DAMAGES) if args.damages == "all" else args.damages.split(",")
    for d in damages:
        if d not in DAMAGES:
            sys.exit(f"adapt_study.py: --damages: '{d}' is not one of {', '.join(DAMAGES)}")
    maps = maps_in(args.maps)
    conditions = [(seed, log, d) for seed, log in maps for d in damages]
    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda c: run_condition(args, *c), conditions))

    print(f"{len(maps)} maps (seeds {', '.join(str(s) for s, _ in maps)}) x {len(damages)} "
          f"damages, at most {args.trials} trials; alpha {args.alpha}, kappa {args.kappa}, "
          f"length {args.length}, variance {args.variance}")  # fmt: skip
    intact = [r["ite"][2] for r in results]
    print(f"the maps' best intact fitness: {fmt_median(intact)} (median [IQR] over conditions)")
    header = f"| damage | {' | '.join(METHODS)} | ite trials (median, max) |"
    print("\n" + header + "\n" + "|---" * (len(METHODS) + 2) + "|")
    rows = {}
    for d in damages + ["all"]:
        chosen = [r for (_, _, dd), r in zip(conditions, results) if d in ("all", dd)]
        rows[d] = {m: [r[m][0] for r in chosen] for m in METHODS}
        trials = [r["ite"][1] for r in chosen]
        cells = " | ".join(fmt_median(rows[d][m]) for m in METHODS)
        print(f"| {d} | {cells} | {np.median(trials):g}, {max(trials)} |")
    ite = rows["all"]["ite"]
    print("\n| ite against | median ite | median other | U | p | A12 |\n|---|---|---|---|---|---|")
    tests = {}
    for other in METHODS[1:]:
        u, p = significance.mann_whitney(ite, rows["all"][other])
        a = significance.a12(ite, rows["all"][other])
        tests[other] = {"u": u, "p": p, "a12": a}
        print(f"| {other} | {np.median(ite):.3f} | {np.median(rows['all'][other]):.3f} | {u:g} "
              f"| {p:.3g} | {a:.3f} |")  # fmt: skip
    best = np.array(rows["all"]["best"])
    ratio = np.array(ite)[best > 0] / best[best > 0]
    trials = [r["ite"][1] for r in results]
    goals = {
        "median ite >= 2 x median best": bool(np.median(ite) >= 2 * np.median(best)),
        f"every ite within {args.trials} trials, median <= 10": bool(np.median(trials) <= 10),
        "ite ahead of random, p < 0.01": bool(np.median(ite) > np.median(rows["all"]["random"])
                                             and tests["random"]["p"] < 0.01),  # fmt: skip
        "ite ahead of ga, p < 0.01": bool(np.median(ite) > np.median(rows["all"]["ga"])
                                         and tests["ga"]["p"] < 0.01),  # fmt: skip
    }
    if args.ceiling:
        ceiling = np.array([r["ceiling"][0] for r in results])
        share = np.array(ite) / ceiling
        print(f"\nthe best elite of the map for each damage (every elite tried): "
              f"{fmt_median(ceiling)}; ite reaches {fmt_median(share)} of it")  # fmt: skip
    print(f"\nite / best per condition (best > 0, {ratio.size} of {best.size}): median "
          f"{np.median(ratio):.2f}; ite trials: median {np.median(trials):g}, max {max(trials)}")
    for goal, met in goals.items():
        print(f"goal: {goal}: {'met' if met else 'MISSED'}")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "maps": [s for s, _ in maps], "damages": damages, "trials": args.trials,
            "scores": rows, "ite_trials": trials, "tests": tests, "goals": goals,
            "median_ratio": float(np.median(ratio)) if ratio.size else None}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
