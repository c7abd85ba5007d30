#!/usr/bin/python3
"""evowalk's walker against the same walker in MuJoCo, per core, and what Bullet's speed options
cost in fidelity.

Each configuration is one run of the peer benchmark (evowalk-peer-mujoco --json): GENOMES
episodes of STEPS steps (the seed's default genome, then random ones), evowalk's evaluation and
MuJoCo's two ways of running the drive interleaved REPEATS times, so every speed ratio is paired
within one run on one machine load.

  configurations   Bullet in double precision at each of ITERATIONS solver iterations (10 is
                   evowalk's default), and in single precision at 10 (the float build,
                   evowalk-peer-mujoco-float, if built)
  reference        Bullet in double precision at REFERENCE iterations: a solve close to
                   converged, against which fidelity is measured

Fidelity, per configuration, over the episodes:
  contacts         contact points Bullet holds per step, mean
  joint gap        per step the widest gap at a hinge's pivot between its two bodies (a solved
                   step closes it; MuJoCo's joint coordinates have none), mean over the steps, mm
  penetration      per step the deepest point of the walker below the ground, mean, mm
  past limit       the furthest any joint went past its limit, degrees
  rank corr.       Spearman rank correlation of the distance each genome walked with the
                   reference's: what selection sees, whether the ranking of genomes holds
  median |dd|      median absolute difference in that distance from the reference's, m
  falls agree      share of episodes whose fall (body below half its start height) agrees
The reference's own speed is measured too. MuJoCo's own penetration and limit figures are printed
from the reference's run.

Usage: jobs/studies/mujoco_peer.py [--peer build/release/evowalk-peer-mujoco] [--genomes 64]
       [--steps 1200] [--repeats 3] [--iterations 10,7,6,5,4] [--reference 50] [--json FILE]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

from scipy import stats


def run_peer(binary, iterations, args):
    command = [binary, "--json", "--genomes", str(args.genomes), "--steps", str(args.steps),
               "--repeats", str(args.repeats), "--iterations", str(iterations)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"mujoco_peer: {' '.join(command)} failed ({done.returncode}): {done.stderr}")
    return json.loads(done.stdout)


def fidelity(report, reference):
    """Rank correlation, median |difference| of distance, and agreement on falls (genome k of
    one run is genome k of the other)."""
    ours = report["evowalk"]["distances"]
    theirs = reference["evowalk"]["distances"]
    rho = stats.spearmanr(ours, theirs).statistic
    gap = statistics.median(abs(a - b) for a, b in zip(ours, theirs))
    falls = report["evowalk"]["falls"]
    agree = sum(a == b for a, b in zip(falls, reference["evowalk"]["falls"])) / len(falls)
    return rho, gap, agree


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--peer", default="build/release/evowalk-peer-mujoco")
    parser.add_argument("--genomes", type=int, default=64)
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--iterations", default="10,7,6,5,4")
    parser.add_argument("--reference", type=int, default=50)
    parser.add_argument("--json", help="also write every run's report to this file")
    args = parser.parse_args()

    configurations = [("double", int(n)) for n in args.iterations.split(",")]
    float_peer = args.peer + "-float"
    if os.path.exists(float_peer):
        configurations.append(("float", 10))
    else:
        print(f"({float_peer} not built: no single-precision row)")

    reference = run_peer(args.peer, args.reference, args)
    reports = []
    for precision, iterations in configurations:
        binary = float_peer if precision == "float" else args.peer
        reports.append(((precision, iterations), run_peer(binary, iterations, args)))

    print(f"{args.genomes} episodes of {args.steps} steps per measurement, medians of "
          f"{args.repeats}; MuJoCo {reference['mujoco_version']}; fidelity against Bullet double "
          f"at {args.reference} iterations")
    header = (f"{'Bullet':<22} {'steps/s':>8} {'/ Euler':>8} {'/ implicit':>10} "
              f"{'contacts':>8} {'gap mm':>7} {'pen. mm':>7} {'limit':>6} "
              f"{'rank corr.':>10} {'|dd| m':>7} {'falls agree':>11} {'fallen':>6}")
    print(header)
    rows = [((f"double, {args.reference} (reference)"), reference)]
    rows += [(f"{p}, {n} iterations", r) for (p, n), r in reports]
    for label, r in rows:
        rho, gap, agree = fidelity(r, reference)
        e = r["evowalk"]
        print(f"{label:<22} {r['evowalk_steps_per_s']:>8.0f} {r['evowalk_over_mujoco_euler']:>8.3f} "
              f"{r['evowalk_over_mujoco_implicit']:>10.3f} {e['contacts_per_step']:>8.2f} "
              f"{e['joint_gap_mm']:>7.3f} "
              f"{e['penetration_mm']:>7.3f} {e['limit_excess_deg']:>6.2f} {rho:>10.3f} {gap:>7.3f} "
              f"{agree:>11.2f} {e['fallen']:>6.2f}")
    for name in ("euler", "implicit"):
        m = reference[f"mujoco_{name}"]
        print(f"MuJoCo {name} in the reference's run: {m['steps_per_s']:.0f} steps/s, penetration "
              f"{m['penetration_mm']:.3f} mm, past limit {m['limit_excess_deg']:.2f} deg, fallen "
              f"{m['fallen']:.2f}, {m['contacts_per_step']:.1f} contacts and "
              f"{m['rows_per_step']:.1f} constraint rows per step, {m['warnings']} warnings")
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"reference": reference,
                       "runs": [{"precision": p, "iterations": n, "report": r}
                                for (p, n), r in reports]}, out, indent=1)


if __name__ == "__main__":
    main()
