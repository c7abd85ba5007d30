"""Figures derived from a run: best individuals, evaluations to the threshold, diversity."""

from dataclasses import dataclass

from .dependencies import missing_modules

try:
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError
from .load import GENERATION, ISLAND, NamedArray

# Above this many genomes, the pooled diversity of a generation is estimated from a sample.
DIVERSITY_SAMPLE = 2000
_BLOCK_ROWS = 256  # rows per block of the pairwise distances, to bound memory


@dataclass(frozen=True)
class Location:
    """One individual of a run, and its logged fitness."""

    generation: int
    island: int
    index: int
    fitness: float


def require_generations(run):
    """Raises AnalysisError unless the run has at least one complete generation."""
    if run.generations == 0:
        raise AnalysisError(f"{run.path}: the run has no complete generation yet")


def best_location(run, generation=None, island=None):
    """The fittest individual, over every generation and island unless one is given.

    Ties go to the earliest generation, island and index; NaN never wins (as `evowalk evaluate
    --best` chooses).
    """
    require_generations(run)
    fitness = run.fitness.values
    g0 = 0 if generation is None else _checked(generation, run.generations, "generation", run)
    i0 = 0 if island is None else _checked(island, run.islands, "island", run)
    part = fitness[
        slice(g0, None if generation is None else g0 + 1),
        slice(i0, None if island is None else i0 + 1),
    ]
    flat = np.where(np.isnan(part), -np.inf, part).argmax()
    g, i, p = np.unravel_index(flat, part.shape)
    return Location(g0 + int(g), i0 + int(i), int(p), float(part[g, i, p]))


def location(run, generation, island, index):
    """The individual at the given coordinates, each checked against the log."""
    require_generations(run)
    g = _checked(generation, run.generations, "generation", run)
    i = _checked(island, run.islands, "island", run)
    p = _checked(index, run.population, "index", run)
    return Location(g, i, p, float(run.fitness.values[g, i, p]))


def checked_generation(run, generation=None):
    """`generation`, checked against the log, or the last complete one if None."""
    require_generations(run)
    if generation is None:
        return run.generations - 1
    return _checked(generation, run.generations, "generation", run)


_RANGES = {
    "generation": "the log has generations",
    "island": "the log has islands",
    "index": "each island has individuals",
}


def _checked(value, count, what, run):
    if not 0 <= value < count:
        raise AnalysisError(
            f"{run.path}: {what} {value} is out of range: {_RANGES[what]} 0 to {count - 1}"
        )
    return int(value)


def best_so_far(run):
    """The best fitness up to and including each generation [generation]."""
    return np.fmax.accumulate(run.generation["best_fitness"].values)


def evaluations_to_threshold(run, threshold=None):
    """Evaluations performed until the best fitness first reached the threshold (the job's
    run.fitness_threshold by default), or None if it never did."""
    threshold = run.fitness_threshold if threshold is None else threshold
    reached = np.flatnonzero(run.generation["best_fitness"].values >= threshold)
    if reached.size == 0:
        return None
    return int(np.cumsum(run.generation["evaluations"].values)[reached[0]])


def best_metrics(run):
    """Each metric of the fittest individual of each generation: name -> [generation]."""
    fitness = run.fitness.values.reshape(run.generations, -1)
    best = np.where(np.isnan(fitness), -np.inf, fitness).argmax(axis=1)
    rows = np.arange(run.generations)
    return {
        name: metric.values.reshape(run.generations, -1)[rows, best]
        for name, metric in run.metrics.items()
    }


def fitness_percentiles(run, percentiles):
    """Percentiles of the fitness of every individual of every island: [percentile, generation]."""
    fitness = run.fitness.values.reshape(run.generations, -1)
    return np.nanpercentile(fitness, percentiles, axis=1)


def diversity(run):
    """Mean distance between two genomes, each gene scaled to its range, divided by the square root
    of the gene count (so 0 is a clone population and 1 the largest spread possible).

    Returns (per island [generation, island], pooled over the islands [generation]).
    """
    span = run.upper - run.lower
    scaled = (run.genome.values - run.lower) / np.where(span > 0, span, 1.0)
    scaled /= np.sqrt(scaled.shape[-1])
    per_island = np.array(
        [[_mean_pairwise_distance(island) for island in generation] for generation in scaled]
    ).reshape(run.generations, run.islands)
    rng = np.random.default_rng(0)
    pooled = []
    for generation in scaled:
        genomes = generation.reshape(-1, scaled.shape[-1])
        if len(genomes) > DIVERSITY_SAMPLE:
            genomes = genomes[rng.choice(len(genomes), DIVERSITY_SAMPLE, replace=False)]
        pooled.append(_mean_pairwise_distance(genomes))
    return NamedArray(per_island, (GENERATION, ISLAND)), NamedArray(np.array(pooled), (GENERATION,))


def _mean_pairwise_distance(x):
    """Mean Euclidean distance over all pairs of distinct rows of x."""
    n = len(x)
    if n < 2:
        return 0.0
    total = 0.0
    for start in range(0, n, _BLOCK_ROWS):
        block = x[start : start + _BLOCK_ROWS]
        total += np.sqrt(((block[:, None, :] - x[None, :, :]) ** 2).sum(axis=-1)).sum()
    return total / (n * (n - 1))
