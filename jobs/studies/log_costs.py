#!/usr/bin/python3
"""What each genome policy ([log] genomes) costs the log at a thousand-gene population: bytes per
evaluation and the writer's time per generation, measured on 1 rank up to ISLANDS islands of 30
with GENES genes, fitted, and the 1,024-rank projection of runner_costs.py redone with them.

Every run is OpenAI-ES (the policy "keys" needs an algorithm that regenerates) on the sphere of
GENES dimensions, one island of 30 per rank at scale, a migrant per island every generation:
its evaluations take microseconds, so what a generation costs is the runner's and its log's.
Figures are per warm generation on rank 0 from the runs' JSON summaries (`--summary-json`): the
difference of a run of 3 x GENERATIONS generations and one of GENERATIONS, the median of REPEATS
pairs; bytes per evaluation is the size of the longer run's run.h5 over its evaluations.

The projection takes from runner_costs.py (docs/results.md, "Runner costs to 32 ranks") the terms
that do not depend on the genes, since only results are gathered: the gather at 2.08 ms per MB
received, the stop check, the network assumed at 10 GB/s. It measures here the walker's steps/s
(5 s episodes), and, at GENES genes, breeding and migration per island and, per policy, the
writer thread's time and the loop's hand-over (`write`) per individual. The writer runs on rank 0,
a writer rank at that scale: it costs the loop only what it takes beyond the others' evaluation.

The sharing (each island is bred by its owner rank, which sends what others need: docs/design.md)
is measured on 2 ranks, rank 0 a writer rank, at SHARING_ISLANDS islands, per warm generation
(as every figure per generation here: the difference of runs of 3 x GENERATIONS and
GENERATIONS generations), in its parts: waiting at the barriers, the
transfer, unpacking what rank 0 takes in and packing what it sends. The projection charges rank
0's unpacking of every other island's state and stored genomes, its packing of its own island,
and the transfer at 10 GB/s or as measured here in shared memory, whichever is slower.

Usage: jobs/studies/log_costs.py [--evowalk build/release/evowalk] [--out out/log_costs]
       [--repeats 3] [--genes 2000] [--islands 32,128,256] [--generations 4]
       [--policies all,keys,elites] [--sharing-islands 64,128,256] [--reuse]
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import h5py

sys.path.insert(0, str(Path(__file__).resolve().parent))
import runner_costs  # noqa: E402

POPULATION = runner_costs.POPULATION
JOB = """[run]
name = "log"
generations = {generations}
fitness_threshold = 1e9

[task]
kind = "sphere"
dimension = {genes}

[algorithm]
kind = "openai_es"

[ga]
population = {population}
elitism = 2

[islands]
count = {islands}
interval = 1

[log]
genomes = "{policy}"
"""
# From runner_costs.py's own study (docs/results.md): what does not depend on the genes.
GATHER_MS_PER_MB = 2.08
RESULT_BYTES = 200.0
STOP_MS = 1.03


def run(evowalk, out, name, islands, genes, generations, policy, ranks=1, extra=()):
    """One run on `ranks` ranks of one thread; its figures per generation on rank 0, and bytes
    per evaluation."""
    out.mkdir(parents=True, exist_ok=True)
    job = out / f"{name}.toml"
    job.write_text(JOB.format(generations=generations, genes=genes, population=POPULATION,
                              islands=islands, policy=policy))
    summary = out / f"{name}.summary.json"
    command = [evowalk, "run", str(job), "--out", str(out), "--quiet", "--restart",
               "--set", f"run.name={name}", "--set", "parallel.threads=1",
               "--summary-json", str(summary), *extra]
    env = {"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    if ranks > 1:
        command = ["mpirun", "-n", str(ranks), "--oversubscribe", "--bind-to", "none", *command]
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        sys.exit(f"log_costs.py: {name} failed:\n{done.stderr}")
    s = json.loads(summary.read_text())
    f = runner_costs.figures(s, generations)
    f["shared_mb"] = s["shared_bytes"] / generations / 1e6
    f["shared_mb_out"] = s["shared_bytes_out"] / generations / 1e6
    log = out / name / "run.h5"
    # What grows with the evaluations: every dataset's storage but latest/'s, whose two
    # generations a log holds whatever its length.
    sizes = {}
    with h5py.File(log, "r") as f_log:
        f_log.visititems(lambda n, d: sizes.__setitem__(n, d.id.get_storage_size())
                         if isinstance(d, h5py.Dataset) else None)
        kept = f_log["population/genome_kept"][()] if "population/genome_kept" in f_log else None
    latest = sum(v for n, v in sizes.items() if n.startswith("latest/"))
    # The rows whose genomes the log stores, per generation (every row under "all").
    f["stored_rows"] = (float((kept == 1).sum()) / kept.shape[0] if kept is not None
                        else float(islands * POPULATION))
    f["bytes_per_evaluation"] = (sum(sizes.values()) - latest) / s["evaluations"]
    f["latest_mb"] = latest / 1e6
    log.unlink()  # the largest are GBs
    return f


# Figures of a whole run, not of a generation: taken from the longer run as they are.
PER_RUN = ("write_final", "stored_rows", "bytes_per_evaluation", "latest_mb")


def warm(evowalk, out, name, islands, genes, generations, policy, repeats, ranks=1, extra=()):
    """Rank 0's figures per warm generation: the difference of runs of 3 x GENERATIONS and
    GENERATIONS generations over 2 x GENERATIONS, the median of REPEATS pairs (the whole-run
    figures from the longer run). A run's first generations size its buffers, and on this
    virtual machine fresh memory costs more than the copies into it, so the average over a
    short run is mostly that, which a long run pays once."""
    short, long = generations, 3 * generations
    pairs = []
    for r in range(repeats):
        f = [run(evowalk, out, f"{name}_g{g}_{r}", islands, genes, g, policy, ranks, extra)
             for g in (short, long)]
        pairs.append({k: f[1][k] if k in PER_RUN else (f[1][k] * long - f[0][k] * short)
                      / (long - short) for k in f[0]})
    return runner_costs.medians(pairs)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evowalk", default="build/release/evowalk")
    parser.add_argument("--out", default="out/log_costs")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--genes", type=int, default=2000)
    parser.add_argument("--islands", default="32,128,256")
    parser.add_argument("--generations", type=int, default=4,
                        help="the shorter run's; the longer runs 3 times as many")
    parser.add_argument("--policies", default="all,keys,elites")
    parser.add_argument("--sharing-islands", default="64,128,256",
                        help="island counts of the 2-rank runs that measure the sharing")
    parser.add_argument("--reuse", action="store_true",
                        help="take the figures an earlier run of the study left in OUT")
    args = parser.parse_args()
    evowalk = str(Path(args.evowalk).resolve())
    out = Path(args.out)
    islands = [int(i) for i in args.islands.split(",")]
    policies = args.policies.split(",")
    g, genes = args.generations, args.genes

    saved = out / "figures.json"
    if args.reuse and saved.exists():
        figures = json.loads(saved.read_text())
        table = {(p, int(i)): m for p, i, m in figures["table"]}
        sharing = {int(i): m for i, m in figures["sharing"]}
        rate = figures["rate"]
    else:
        table = {}
        for policy in policies:
            for i in islands:
                table[(policy, i)] = m = warm(evowalk, out, f"{policy}_i{i}", i, genes, g,
                                              policy, args.repeats)
                print(f"  {policy:<7} islands={i:<5} writer {m['writer']:.1f} ms, write "
                      f"{m['write']:.1f}, {m['bytes_per_evaluation']:.0f} B/evaluation",
                      file=sys.stderr)
        sharing = {}
        for i in [int(v) for v in args.sharing_islands.split(",")]:
            sharing[i] = m = warm(evowalk, out, f"share_i{i}", i, genes, g, "keys",
                                  args.repeats, ranks=2,
                                  extra=("--set", 'parallel.writer_rank="always"'))
            m["pack"] = (m["sharing"] - m["sharing_wait"] - m["sharing_transfer"]
                         - m["sharing_unpack"])
            print(f"  keys on 2 ranks, islands={i:<5} sharing {m['sharing']:.1f} ms a generation "
                  f"once warm", file=sys.stderr)
        rate = runner_costs.walker_rate(evowalk, out, args.repeats)
        saved.write_text(json.dumps({"table": [[p, i, m] for (p, i), m in table.items()],
                                     "sharing": [[i, m] for i, m in sharing.items()],
                                     "rate": rate}))

    print(f"per warm generation on rank 0, ms, {genes} genes, islands of {POPULATION}, 1 rank "
          f"(median of {args.repeats} differences of runs of {3 * g} and {g} generations)")
    print(f"{'policy':<8} {'islands':>8} {'wall':>9} {'breed':>8} {'migr':>7} {'write':>8} "
          f"{'writer':>9} {'B/eval':>9} {'latest MB':>10}")
    for (policy, i), m in table.items():
        print(f"{policy:<8} {i:>8} {m['wall']:>9.1f} {m['breeding']:>8.2f} "
              f"{m['migration']:>7.2f} {m['write']:>8.2f} {m['writer']:>9.1f} "
              f"{m['bytes_per_evaluation']:>9.0f} {m['latest_mb']:>10.1f}")
    print()

    # Rank 0's sharing once warm, on 2 ranks with rank 0 a writer rank: it sends the genomes of
    # its islands (I/2) to rank 1, which evaluates everything, and takes in the state and the
    # stored rows of rank 1's islands (I/2). Its parts: the wait at the barriers, the transfer
    # (the collectives, in shared memory here), the unpacking of what came and the packing of
    # what went (the rest).
    share_islands = sorted(sharing)
    rows = [sharing[i] for i in share_islands]
    print(f"\nsharing per warm generation on rank 0, keys, 2 ranks (rank 0 a writer rank), ms, "
          f"median of {args.repeats} differences of runs of {3 * g} and {g} generations")
    print(f"{'islands':>8} {'MB in':>7} {'MB out':>7} {'sharing':>8} {'wait':>7} {'transfer':>9} "
          f"{'unpack':>7} {'pack':>7} {'breed':>8}")
    for i, m in zip(share_islands, rows):
        print(f"{i:>8} {m['shared_mb']:>7.1f} {m['shared_mb_out']:>7.1f} {m['sharing']:>8.2f} "
              f"{m['sharing_wait']:>7.2f} {m['sharing_transfer']:>9.2f} "
              f"{m['sharing_unpack']:>7.2f} {m['pack']:>7.2f} {m['breeding']:>8.2f}")
    mb_in = [m["shared_mb"] for m in rows]
    mb_out = [m["shared_mb_out"] for m in rows]
    unpack_a, unpack_b = runner_costs.fit_linear(mb_in, [m["sharing_unpack"] for m in rows])
    pack_a, pack_b = runner_costs.fit_linear(mb_out, [m["pack"] for m in rows])
    transfer_a, transfer_b = runner_costs.fit_linear(
        [x + y for x, y in zip(mb_in, mb_out)], [m["sharing_transfer"] for m in rows])
    print(f"  fits: unpack = {unpack_a:.2f} ms + {unpack_b:.3f} ms per MB in; pack = "
          f"{pack_a:.2f} ms + {pack_b:.3f} ms per MB out; transfer (shared memory) = "
          f"{transfer_a:.2f} ms + {transfer_b:.3f} ms per MB in or out "
          f"({1 / max(transfer_b, 1e-9):.1f} GB/s)")
    print()

    R, I = 1024, 1024
    state_mb = (3 * genes + 2) * 8 / 1e6  # OpenAI-ES's: mean, Adam's m and v, step and count
    genome_mb = genes * 8 / 1e6
    evaluation = 1000 * POPULATION * 5 * 240 / rate
    received = (R - 1) / R * I * POPULATION * RESULT_BYTES
    individuals = [i * POPULATION for i in islands]
    # Breeding and migration do not depend on the policy, but on 1 rank the writer thread
    # competes with them for the cores: fitted to the least of the policies' at each count.
    # Breeding is work per island: its cost per island is the ratio of the sums (a line through
    # the origin), so that the noise of a fitted intercept does not become one island's cost.
    bred = [min(table[(p, i)]["breeding"] for p in policies) for i in islands]
    breed_per_island = sum(bred) / sum(islands)
    migr_a, migr_b = runner_costs.fit_linear(
        islands, [min(table[(p, i)]["migration"] for p in policies) for i in islands])
    common = {
        "evaluation, 30 episodes of 5 s on one thread": evaluation,
        "rank 0's share moved to the others (writer rank)": evaluation / (R - 1),
        f"breeding its own island ({genes} genes, per island)": breed_per_island * I / R,
        "migration (fit)": migr_a + migr_b * I,
        "gather: copies (runner_costs fit)": GATHER_MS_PER_MB * received / 1e6,
        "gather: network at 10 GB/s (assumed, not measured)": received / 10e9 * 1000,
        "stop check (runner_costs)": STOP_MS,
    }
    print(f"projection: {R} ranks, {I} islands of {POPULATION}, {genes} genes, 5 s episodes "
          f"({rate:.0f} steps/s per thread measured here), each rank breeding its own island, "
          f"ms per generation")
    for name, value in common.items():
        print(f"  {name:<58} {value:9.2f}")
    rest = sum(common.values())
    print(f"  {'policy':<10} {'B/eval':>8} {'GB/10^6 eval':>13} {'writer':>9} {'hand-over':>10} "
          f"{'to rank 0':>10} {'sharing':>9} {'log wait':>9} {'generation':>11} "
          f"{'efficiency':>11}")
    for policy in policies:
        w_a, w_b = runner_costs.fit_linear(individuals,
                                           [table[(policy, i)]["writer"] for i in islands])
        h_a, h_b = runner_costs.fit_linear(individuals,
                                           [table[(policy, i)]["write"] for i in islands])
        last = table[(policy, islands[-1])]
        bytes_per = last["bytes_per_evaluation"]
        writer = w_a + w_b * I * POPULATION
        # Rank 0, a writer rank, takes in every other island's state and the rows the policy
        # stores (measured per island on 1 rank), and sends the genomes of its own island to the
        # ranks dealt them; the others wait for it at the generation's end. Its packing and
        # unpacking as fitted above, the transfer over a network at an assumed 10 GB/s or in
        # shared memory as measured here, whichever is slower.
        stored_per_island = last["stored_rows"] / islands[-1]
        to_rank0 = (I - 1) * (state_mb + stored_per_island * genome_mb)
        from_rank0 = POPULATION * genome_mb
        transfer_ms = max((to_rank0 + from_rank0) / 10e3 * 1000,
                          transfer_a + transfer_b * (to_rank0 + from_rank0))
        sharing_ms = (max(0.0, unpack_a + unpack_b * to_rank0)
                      + max(0.0, pack_a + pack_b * from_rank0) + transfer_ms)
        # The loop hands each generation over (bounded by what the 1-rank runs measured, which
        # includes their wait for a writer slower than their loop), and waits when the writer
        # takes longer than a generation.
        handover = min(h_a + h_b * I * POPULATION, writer)
        before_log = rest + sharing_ms
        wait = max(handover, writer - before_log)
        total = before_log + wait
        print(f"  {policy:<10} {bytes_per:>8.0f} {bytes_per * 1e6 / 1e9:>13.2f} {writer:>9.0f} "
              f"{handover:>10.1f} {to_rank0:>10.1f} {sharing_ms:>9.1f} {wait:>9.1f} "
              f"{total:>11.1f} {evaluation / total:>11.3f}")
    print("  (writer: rank 0's writer thread per generation, fitted per individual; to rank 0: "
          "MB of states and stored genomes rank 0 takes in; sharing: rank 0's packing and "
          "unpacking as fitted above and the transfer at 10 GB/s or as measured here, whichever "
          "is slower; log wait: what the loop loses to the log)")


if __name__ == "__main__":
    main()
