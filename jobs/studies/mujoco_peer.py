#!/usr/bin/python3
"""evowalk's walker against the same walker in MuJoCo, per core, and what Bullet's solver
settings cost in fidelity.

Each configuration is one run of the peer benchmark (evowalk-peer-mujoco --json): GENOMES
episodes of STEPS steps (the seed's default genome, then random ones), evowalk's evaluation and
MuJoCo's two ways of running the drive interleaved REPEATS times, so every speed ratio is paired
within one run on one machine load.

  configurations   one row each, named SOLVER ITERATIONS [+OPTION]...: SOLVER is "si" (Bullet's
                   sequential impulse solver, evowalk's default) or "nncg" (its NNCG solver),
                   ITERATIONS its iterations; an OPTION is "sorX" (sim.sor = X), "warmX"
                   (sim.warm_starting = X), "random" (sim.row_order = "randomized") or "float"
                   (Bullet in single precision: the float build, evowalk-peer-mujoco-float,
                   skipped where it is not built). "si10" is evowalk's default. CONFIGURATIONS
                   lists them, with commas: by default si10, si7, si5 with sor and
                   warm-starting variants and a randomized row order, nncg10, nncg7, nncg5, and
                   si10+float
  reference        "si" in double precision at REFERENCE iterations: a solve close to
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
  invalid          share of episodes that blew up (invalid, fitness 0: NNCG on this walker)
The reference's own speed is measured too. MuJoCo's own penetration and limit figures are printed
from the reference's run.

Usage: jobs/studies/mujoco_peer.py [--peer build/release/evowalk-peer-mujoco] [--genomes 64]
       [--steps 1200] [--repeats 3] [--configurations si10,nncg7,si5+sor1.3,...]
       [--reference 50] [--json FILE]
"""

import argparse
import dataclasses
import json
import os
import re
import statistics
import subprocess
import sys

from scipy import stats

SOLVERS = {"si": "sequential_impulse", "nncg": "nncg"}
DEFAULT_CONFIGURATIONS = ("si10,si7,si5,si7+sor1.3,si5+sor1.3,si7+warm0.95,si7+warm1,si5+warm1,"
                          "si7+random,si5+random,nncg10,nncg7,nncg5,si10+float")


@dataclasses.dataclass(frozen=True)
class Configuration:
    """One row: Bullet's solver settings and precision; None leaves a setting at the job's."""
    name: str
    solver: str
    iterations: int
    sor: float | None = None
    warm_starting: float | None = None
    randomized: bool = False
    float_precision: bool = False

    def options(self):
        """The peer benchmark's options for this configuration."""
        out = ["--solver", SOLVERS[self.solver], "--iterations", str(self.iterations)]
        if self.sor is not None:
            out += ["--sor", str(self.sor)]
        if self.warm_starting is not None:
            out += ["--warm-starting", str(self.warm_starting)]
        if self.randomized:
            out += ["--row-order", "randomized"]
        return out


def configuration(name):
    """The configuration NAME spells (see the module's help), or exit naming what is wrong."""
    head, *extras = name.split("+")
    found = re.fullmatch(r"(si|nncg)(\d+)", head)
    if not found:
        sys.exit(f"mujoco_peer: configuration {name!r}: expected SOLVER ITERATIONS first, SOLVER "
                 f"one of {', '.join(SOLVERS)} (such as si10 or nncg7)")
    settings = {"solver": found[1], "iterations": int(found[2])}
    for extra in extras:
        if extra in ("random", "float"):
            settings["randomized" if extra == "random" else "float_precision"] = True
        elif option := re.fullmatch(r"(sor|warm)(\d+(?:\.\d*)?)", extra):
            settings["sor" if option[1] == "sor" else "warm_starting"] = float(option[2])
        else:
            sys.exit(f"mujoco_peer: configuration {name!r}: {extra!r} is none of sorX, warmX, "
                     f"random, float")
    return Configuration(name, **settings)


def run_peer(binary, config, args):
    command = [binary, "--json", "--genomes", str(args.genomes), "--steps", str(args.steps),
               "--repeats", str(args.repeats), *config.options()]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"mujoco_peer: {' '.join(command)} failed ({done.returncode}): {done.stderr}")
    return json.loads(done.stdout)


def fidelity(report, reference):
    """Rank correlation (nan where every genome walked alike, as when all blew up), median
    |difference| of distance, and agreement on falls (genome k of one run is genome k of the
    other)."""
    ours = report["evowalk"]["distances"]
    theirs = reference["evowalk"]["distances"]
    rho = stats.spearmanr(ours, theirs).statistic if len(set(ours)) > 1 else float("nan")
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
    parser.add_argument("--configurations", default=DEFAULT_CONFIGURATIONS,
                        help="the rows, with commas (see the module's help for their names)")
    parser.add_argument("--reference", type=int, default=50)
    parser.add_argument("--json", help="also write every run's report to this file")
    args = parser.parse_args()

    configurations = [configuration(name) for name in args.configurations.split(",")]
    float_peer = args.peer + "-float"
    if not os.path.exists(float_peer) and any(c.float_precision for c in configurations):
        print(f"({float_peer} not built: no single-precision rows)")
        configurations = [c for c in configurations if not c.float_precision]

    reference_config = Configuration(f"si{args.reference}", "si", args.reference)
    reference = run_peer(args.peer, reference_config, args)
    reports = [(c, run_peer(float_peer if c.float_precision else args.peer, c, args))
               for c in configurations]

    print(f"{args.genomes} episodes of {args.steps} steps per measurement, medians of "
          f"{args.repeats}; MuJoCo {reference['mujoco_version']}; fidelity against Bullet double "
          f"at {args.reference} iterations")
    header = (f"{'configuration':<22} {'steps/s':>8} {'/ Euler':>8} {'/ implicit':>10} "
              f"{'contacts':>8} {'gap mm':>7} {'pen. mm':>7} {'limit':>6} "
              f"{'rank corr.':>10} {'|dd| m':>7} {'falls agree':>11} {'fallen':>6} "
              f"{'invalid':>7}")
    print(header)
    rows = [(f"{reference_config.name} (reference)", reference)]
    rows += [(c.name, r) for c, r in reports]
    for label, r in rows:
        rho, gap, agree = fidelity(r, reference)
        e = r["evowalk"]
        print(f"{label:<22} {r['evowalk_steps_per_s']:>8.0f} {r['evowalk_over_mujoco_euler']:>8.3f} "
              f"{r['evowalk_over_mujoco_implicit']:>10.3f} {e['contacts_per_step']:>8.2f} "
              f"{e['joint_gap_mm']:>7.3f} "
              f"{e['penetration_mm']:>7.3f} {e['limit_excess_deg']:>6.2f} {rho:>10.3f} {gap:>7.3f} "
              f"{agree:>11.2f} {e['fallen']:>6.2f} {e['invalid']:>7.2f}")
    for name in ("euler", "implicit"):
        m = reference[f"mujoco_{name}"]
        print(f"MuJoCo {name} in the reference's run: {m['steps_per_s']:.0f} steps/s, penetration "
              f"{m['penetration_mm']:.3f} mm, past limit {m['limit_excess_deg']:.2f} deg, fallen "
              f"{m['fallen']:.2f}, {m['contacts_per_step']:.1f} contacts and "
              f"{m['rows_per_step']:.1f} constraint rows per step, {m['warnings']} warnings")
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"reference": reference,
                       "runs": [{"configuration": c.name, "precision":
                                 "float" if c.float_precision else "double", "report": r}
                                for c, r in reports]}, out, indent=1)


if __name__ == "__main__":
    main()
