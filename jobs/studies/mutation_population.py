#!/usr/bin/python3
"""The mutation x population sweep at equal cost (jobs/mutation_population.toml): its table, and
the claims registered for it, tested on a sweep of fresh seeds.

For every cell (mutation rate x population) of SWEEP: the median and IQR of the final best
fitness over the repeats, the Holm-corrected two-sided Mann-Whitney p-value against the best
cell (the correction over the other cells; * below 0.05), the evaluations the cell's runs spent,
and the runtime to the target fitness: the evaluations by which half of the repeats had reached
it (the median of the cell's runtime ECDF) and the share of repeats that did. Then the pooled
effect of each key, and each registered claim with its median, IQR, U, p (Holm over the claims)
and A12, and whether it holds: the direction claimed and p < 0.05.

Usage: jobs/studies/mutation_population.py SWEEP [--target 1.0] [--claims]
  SWEEP     a sweep directory of jobs/mutation_population.toml, such as out/mutation_population
  --claims  test the registered claims on SWEEP (run it on seeds that were not used to find them:
            evowalk run jobs/mutation_population.toml --set run.seed=101 --out out/confirm)
"""

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
try:  # from the repository
    from analysis import load_sweep, significance
    from analysis.sweep import cells, cost, runtime_to_target, versus_best_cell
except ImportError:  # installed (cmake --install), beside the package evowalk_analysis
    from evowalk_analysis import load_sweep, significance
    from evowalk_analysis.sweep import cells, cost, runtime_to_target, versus_best_cell

RATE, POPULATION = "ga.mutation_rate", "ga.population"

# Registered before the sweep of fresh seeds was run (docs/results.md says when and on what):
# (name, cells of group a, cells of group b), each cell a (rate, population); a claim says the
# final best of a's runs exceeds b's.
CLAIMS = [
    ("at population 12, mutation rate 0.2 beats 0.01", [(0.2, 12)], [(0.01, 12)]),
    ("over every population, mutation rate 0.2 beats 0.01",
     [(0.2, 12), (0.2, 24), (0.2, 48)], [(0.01, 12), (0.01, 24), (0.01, 48)]),
    ("over every population, mutation rate 0.5 beats 0.01",
     [(0.5, 12), (0.5, 24), (0.5, 48)], [(0.01, 12), (0.01, 24), (0.01, 48)]),
]


def values(sweep, wanted):
    """The final best of every run in the cells `wanted` (a list of (rate, population))."""
    groups = cells(sweep)
    out = []
    for key in wanted:
        out += [p.final_best for p in groups[key] if p.final_best is not None]
    return out


def describe(sample):
    median, q25, q75 = significance.median_iqr(sample)
    return f"{median:.3f} [{q25:.3f}, {q75:.3f}]"


def table(sweep, target):
    best, p_values = versus_best_cell(sweep, "final_best")
    rates, populations = sweep.values(RATE), sweep.values(POPULATION)
    groups = cells(sweep)
    print(f"sweep {sweep.path}: {len(sweep.points)} points; {cost(sweep)}")
    print(f"final best fitness, median [IQR] over {sweep.repeats} repeats; p: Holm-corrected "
          "Mann-Whitney against the best cell; then the evaluations to fitness "
          f"{target:g} (runtime ECDF median, share reached)\n")  # fmt: skip
    print("| population \\ mutation rate | " + " | ".join(f"{r:g}" for r in rates) + " |")
    print("|---" * (len(rates) + 1) + "|")
    for population in populations:
        spent = sorted({p.evaluations for r in rates for p in groups[(r, population)]})
        row = [f"{population} ({spent[0]}" + (f"-{spent[-1]}" if len(spent) > 1 else "")
               + " evaluations)"]  # fmt: skip
        for rate in rates:
            key = (rate, population)
            finals = values(sweep, [key])
            runtime, share, _ = runtime_to_target(groups[key])
            to_target = f"{runtime:.0f}" if math.isfinite(runtime) else "not reached"
            if key == best:
                entry = f"**{describe(finals)}** (best cell)"
            else:
                star = " *" if p_values[key] < significance.ALPHA else ""
                entry = f"{describe(finals)}, p = {p_values[key]:.2g}{star}"
            row.append(f"{entry}; {to_target}, {share:.0%}")
        print("| " + " | ".join(row) + " |")
    print()
    for key, levels in ((RATE, rates), (POPULATION, populations)):
        groups_of_key = {}
        for level in levels:
            wanted = [c for c in groups if c[0 if key == RATE else 1] == level]
            groups_of_key[f"{key} = {level:g}"] = values(sweep, wanted)
        print(f"pooled over the other key, by {key}:")
        for name, sample in groups_of_key.items():
            print(f"  {name:24s} n = {len(sample):3d}  {describe(sample)}")
        for c in significance.pairwise(groups_of_key):
            print(f"  {c.a} vs {c.b}: U = {c.u:.0f}, p = {c.p:.3g}, p (Holm) = {c.p_holm:.3g}, "
                  f"A12 = {c.a12:.3f}")  # fmt: skip
        print()


def claims(sweep):
    if not CLAIMS:
        print("no claims registered yet")
        return 0
    tests = []
    for name, a_cells, b_cells in CLAIMS:
        a, b = values(sweep, a_cells), values(sweep, b_cells)
        u, p = significance.mann_whitney(a, b)
        tests.append((name, a, b, u, p, significance.a12(a, b)))
    adjusted = significance.holm([t[4] for t in tests])
    held = 0
    print(f"registered claims on {sweep.path} (seeds "
          f"{min(p.seed for p in sweep.points)}-{max(p.seed for p in sweep.points)}):")
    for (name, a, b, u, p, effect), p_holm in zip(tests, adjusted):
        holds = effect > 0.5 and p_holm < significance.ALPHA
        held += holds
        print(f"- {name}: a {describe(a)} (n = {len(a)}), b {describe(b)} (n = {len(b)}); "
              f"U = {u:.0f}, p = {p:.3g}, p (Holm over {len(tests)}) = {p_holm:.3g}, "
              f"A12 = {effect:.3f}: {'holds' if holds else 'does not hold'}")  # fmt: skip
    print(f"{held} of {len(tests)} claims hold")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep")
    parser.add_argument("--target", type=float, default=1.0)
    parser.add_argument("--claims", action="store_true")
    args = parser.parse_args()
    sweep = load_sweep(args.sweep, args.target)
    table(sweep, args.target)
    return claims(sweep) if args.claims else 0


if __name__ == "__main__":
    sys.exit(main())
