#!/usr/bin/python3
"""What `[terrain] collision = "vertices"` changes on rough ground, against Bullet's own
triangles and against a converged solve of them.

Configurations: a ground contact ("triangles", Bullet's heightfield, or "vertices", evowalk's
own) and a number of solver iterations (10, the default, or REFERENCE, a solve close to
converged). The reference is Bullet's triangles at REFERENCE iterations.

  random genomes   GENOMES random walkers of the task (random search's first generation, on the
                   first of the seeds, which keys them and their ground), each
                   evaluated under every configuration: the rank correlation of the distance
                   each walked with the reference's (what selection sees), the median absolute
                   difference of that distance, and the median difference of the body's mean
                   height (how high the ground holds it), each against the reference.
                   The reference's own spread is that of triangles at 10 iterations against it:
                   a configuration as close as that is as faithful as evowalk's default.
  evolved gaits    the task's GA run on each seed under each ground contact at 10 iterations;
                   each run's best walker then evaluated again under the other contact and under
                   the reference. Best speeds, median [IQR] over the seeds; and whether the gaits
                   evolved on "vertices" walk as fast under the reference as those evolved on
                   "triangles" (Mann-Whitney U, two-sided, and the Vargha-Delaney A12).

Usage: jobs/studies/rough_fidelity.py [--evowalk build/release/evowalk] [--job
       jobs/tasks/rough_speed.toml] [--out /tmp/rough_fidelity] [--genomes 96] [--seeds 1:10]
       [--reference 50] [--jobs 2]
"""

import argparse
import concurrent.futures
import json
import os
import subprocess
import sys

import h5py
import numpy as np
from scipy import stats

CONTACTS = ("triangles", "vertices")


def a12(x, y):
    """Vargha-Delaney A12: the chance that a draw of x beats a draw of y (ties count half)."""
    x, y = np.asarray(x)[:, None], np.asarray(y)[None, :]
    return float((np.sum(x > y) + 0.5 * np.sum(x == y)) / (x.size * y.size))


def median_iqr(values):
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return f"{q2:.3f} [{q1:.3f}, {q3:.3f}]"


def evowalk(args, *command):
    done = subprocess.run([args.evowalk, *command], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"rough_fidelity: evowalk {' '.join(command)} failed ({done.returncode}): "
                 f"{done.stderr}")
    return done.stdout


def settings(contact, iterations):
    return ["--set", f'terrain.collision="{contact}"', "--set", f"sim.solver_iterations={iterations}"]


def resolved_job(args, contact, iterations, seed):
    """The task's job under one configuration and run seed (which keys its ground), resolved by
    `evowalk check` into a file."""
    path = os.path.join(args.out, f"job-{contact}-{iterations}-seed{seed}.toml")
    with open(path, "w") as out:
        out.write(evowalk(args, "check", args.job, *settings(contact, iterations), "--set",
                          f"run.seed={seed}"))
    return path


def run(args, name, extra):
    """One `evowalk run` of the task into OUT/NAME (resumed if already complete): its run.h5."""
    evowalk(args, "run", args.job, "--out", args.out, "--quiet", "--set", f'run.name="{name}"',
            "--set", "parallel.threads=1", *extra)
    return os.path.join(args.out, name, "run.h5")


def random_walkers(args, seed, contact, iterations):
    """Distance and mean height of each of the random genomes of run seed `seed` (which keys them
    and their ground) under one configuration."""
    path = run(args, f"random-{contact}-{iterations}-seed{seed}",
               settings(contact, iterations) + ["--set", f"run.seed={seed}",
                                                "--set", 'algorithm.kind="random_search"',
                                                "--set", "run.generations=1",
                                                "--set", f"ga.population={args.genomes}"])
    with h5py.File(path, "r") as f:
        return {k: f[f"population/{k}"][0, 0, :] for k in ("distance", "mean_height", "genome")}


def best_of(args, seed, contact):
    """The best genome of the task's GA run on `seed` under `contact`, and its logged speed."""
    path = run(args, f"ga-{contact}-seed{seed}",
               settings(contact, 10) + ["--set", f"run.seed={seed}"])
    with h5py.File(path, "r") as f:
        fitness = f["population/fitness"][...]
        where = np.unravel_index(np.argmax(fitness), fitness.shape)
        return f["population/genome"][where], float(fitness[where])


def speed_of(args, job, genome):
    text = ",".join(repr(float(v)) for v in genome)
    return json.loads(evowalk(args, "evaluate", "--job", job, "--genome", text, "--json"))["fitness"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--job", default="jobs/tasks/rough_speed.toml")
    parser.add_argument("--out", default="/tmp/rough_fidelity")
    parser.add_argument("--genomes", type=int, default=96)
    parser.add_argument("--seeds", default="1:10")
    parser.add_argument("--reference", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2, help="runs at once, one thread each")
    args = parser.parse_args()
    first, last = (int(s) for s in args.seeds.split(":"))
    seeds = range(first, last + 1)
    os.makedirs(args.out, exist_ok=True)
    configurations = [(c, n) for c in CONTACTS for n in (10, args.reference)]
    reference = ("triangles", args.reference)

    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        walkers = dict(zip(configurations,
                           pool.map(lambda c: random_walkers(args, first, *c), configurations)))
        cells = [(s, c) for c in CONTACTS for s in seeds]
        bests = dict(zip(cells, pool.map(lambda sc: best_of(args, *sc), cells)))
        unders = [(c, 10) for c in CONTACTS] + [reference]
        jobs = {(u, s): resolved_job(args, *u, s) for u in unders for s in seeds}
        tasks = [(cell, under) for cell in cells for under in unders]
        speeds = dict(zip(tasks, pool.map(
            lambda t: speed_of(args, jobs[(t[1], t[0][0])], bests[t[0]][0]), tasks)))

    ref = walkers[reference]
    for genomes in (w["genome"] for w in walkers.values()):
        assert np.array_equal(genomes, ref["genome"]), "the random genomes differ between runs"
    print(f"{args.genomes} random walkers of {args.job}, seed {first}; against Bullet's "
          f"triangles at {args.reference} iterations")
    print(f"{'contact, iterations':<22} {'rank corr.':>10} {'|dd| m':>7} {'height mm':>9}")
    for c in configurations:
        w = walkers[c]
        rho = stats.spearmanr(w["distance"], ref["distance"]).statistic
        gap = np.median(np.abs(w["distance"] - ref["distance"]))
        height = np.median(w["mean_height"] - ref["mean_height"]) * 1000
        print(f"{c[0] + ', ' + str(c[1]):<22} {rho:>10.3f} {gap:>7.3f} {height:>+9.2f}")

    print(f"\nthe GA's best walker, seeds {args.seeds}: speed in body lengths per second, median "
          "[IQR]")
    under_names = [f"under {c}, {n}" for c, n in unders]
    print(f"{'evolved on':<12} {'logged':>22} " + " ".join(f"{n:>24}" for n in under_names))
    for contact in CONTACTS:
        logged = [bests[(s, contact)][1] for s in seeds]
        row = [median_iqr([speeds[((s, contact), u)] for s in seeds]) for u in unders]
        print(f"{contact:<12} {median_iqr(logged):>22} " + " ".join(f"{r:>24}" for r in row))
    for contact in CONTACTS:
        for s in seeds:
            assert speeds[((s, contact), (contact, 10))] == bests[(s, contact)][1], \
                f"seed {s}, {contact}: the best did not replay its logged speed"
    on_ref = {c: [speeds[((s, c), reference)] for s in seeds] for c in CONTACTS}
    u, p = stats.mannwhitneyu(on_ref["vertices"], on_ref["triangles"], alternative="two-sided")
    print(f"under the reference, evolved on vertices against on triangles: U = {u:.0f}, "
          f"p = {p:.3g}, A12 = {a12(on_ref['vertices'], on_ref['triangles']):.2f}")
    for contact in CONTACTS:
        print(f"{contact} per seed, logged -> under the reference: " + ", ".join(
            f"{bests[(s, contact)][1]:.3f}->{speeds[((s, contact), reference)]:.3f}"
            for s in seeds))


if __name__ == "__main__":
    main()
