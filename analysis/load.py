"""Reading a run log (run.h5), finished or still being written, into arrays with named axes."""

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .dependencies import missing_modules

try:
    import h5py
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError
from .lock import Writer, writer_alive

SCHEMA = "evowalk-run"
ORIGIN_MIGRANT = 3  # population/origin of an immigrant
# The newest this analysis reads (3 added algorithm/, 4 the budget, 5 [log], 6 archive/).
SCHEMA_VERSION = 7
# Version 2 added the scenario/ group, present when every evaluation runs several scenarios.
OLDEST_SCHEMA_VERSION = 1

GENERATION, ISLAND, INDIVIDUAL = "generation", "island", "individual"
GENE, PARENT = "gene", "parent"
STATE = "state"  # the axis of algorithm/state: an island's state, NaN-padded to the widest
POPULATION_AXES = (GENERATION, ISLAND, INDIVIDUAL)
SCENARIO = "scenario"
SCENARIO_AXES = POPULATION_AXES + (SCENARIO,)
# The per-scenario datasets that describe a scenario, not an individual in it; damaged_leg only
# in logs of a damage whose leg each scenario draws ([damage] leg = "drawn", schema 6).
_SCENARIO_SETTINGS = ("seed", "friction_scale", "mass_scale", "damaged_leg")

MIGRATION_COLUMNS = (
    ("generation", np.int64),
    ("source_island", np.int64),
    ("source_index", np.int64),
    ("target_island", np.int64),
    ("target_index", np.int64),
    ("fitness", np.float64),
)

# The population/ datasets that are not per-individual metrics.
_NOT_METRICS = ("genome", "fitness", "origin", "parents", "genome_kept")
# population/genome_kept's codes: what the log keeps of each genome ([log] genomes, schema 5).
GENOME_DROPPED, GENOME_STORED, GENOME_REGENERABLE = 0, 1, 2

# Axes of the generation/ datasets the log holds.
GENERATION_DATASETS = {
    "best_fitness": (GENERATION,),
    "island_best": (GENERATION, ISLAND),
    "island_mean": (GENERATION, ISLAND),
    "evaluations": (GENERATION,),
    "wall_seconds": (GENERATION,),
    "evaluation_seconds": (GENERATION,),
}


# The algorithm of a job without an [algorithm] table. Which algorithms exist is evowalk's
# registry's business: the log names each island's (algorithm/name), and its state's fields.
DEFAULT_ALGORITHM = "ga"
CMAES = "cmaes"
MAP_ELITES = "map_elites"
# The algorithms that fill a MAP-Elites archive (the job's [map_elites] cells), which the log
# keeps in archive/ and the analysis draws alike.
ARCHIVE_ALGORITHMS = (MAP_ELITES, "cma_me", "cma_mae")
# The walker's gait descriptors a MAP-Elites archive can be laid over (besides genes), and their
# units: the mean duty factor of the two front legs and of the two hind legs, the speed, the mean
# body height, the mean tilt, and each leg's duty factor.
LEGS = ("front_left", "front_right", "hind_left", "hind_right")
GAIT_DESCRIPTORS = {"front_duty": "", "hind_duty": "", "speed": "m/s", "height": "m",
                    "tilt": "deg", **{f"{leg}_duty": "" for leg in LEGS}}  # fmt: skip
# The tasks of [task] kind: the walker (the default when the job has no [task] table), or a
# benchmark function of x0..x{dimension-1}, of which the fitness is -f(x).
WALKER = "walker"
FUNCTIONS = ("sphere", "rosenbrock", "rastrigin", "ackley", "ellipsoid", "lp_sphere")


@dataclass(frozen=True)
class Task:
    """What a run evaluates: the walker, or a benchmark function f of `dimension` variables
    (fitness = -f(x), 0 at the optimum, f >= 0; every physics metric is 0)."""

    kind: str  # WALKER or one of FUNCTIONS
    dimension: int | None = None  # the function's variables; None for the walker

    @property
    def is_function(self):
        return self.kind != WALKER

    def __str__(self):
        return f"{self.kind} ({self.dimension}-D)" if self.is_function else self.kind


def task_of(job):
    """The task of a parsed job: its [task] table, or the walker when it has none."""
    table = job.get("task", {})
    kind = str(table.get("kind", WALKER))
    if kind == WALKER:
        return Task(WALKER)
    return Task(kind, int(table["dimension"]) if "dimension" in table else None)


def algorithms_of(job, islands):
    """Each island's algorithm by the job text: algorithm.islands if the job lists them, else
    [algorithm] kind (default "ga") on every island."""
    table = job.get("algorithm", {})
    names = table.get("islands")
    if names is None:
        return [str(table.get("kind", DEFAULT_ALGORITHM))] * islands
    return [str(name) for name in names]


@dataclass(frozen=True)
class CmaesState:
    """One CMA-ES island's logged state over the generations: row g is the state after it
    absorbed generation g (after g + 1 updates in a run that never restarted its search), the
    one that samples generation g + 1. Coordinates are those of the unit box, gene k normalised
    as (x - lower) / (upper - lower); a permutation gene (the walker's leg_order_*) is a random
    key there. With IPOP restarts (cmaes.restarts > 0) the search is the current one: restart
    counts the restarts so far, and its lambda is ga.population * 2 ** restart, so that one update
    spans 2 ** restart generations; pending is how many genotypes of the unfinished update
    wait in the state."""

    mean: np.ndarray  # [generation, gene], in the unit box
    sigma: np.ndarray  # [generation], a fraction of each gene's range
    p_sigma: np.ndarray  # [generation, gene]
    p_c: np.ndarray  # [generation, gene]
    covariance: np.ndarray  # [generation, gene, gene]; for sep-CMA its diagonal [generation, gene]
    updates: np.ndarray  # [generation], int64: of the current search
    separable: bool
    restart: np.ndarray  # [generation], int64: 0 without IPOP
    pending: np.ndarray  # [generation], int64: 0 without IPOP


@dataclass(frozen=True)
class StateField:
    """One field of an island's algorithm state, as algorithm/state's field_* attributes name it:
    value k of occurrence r is at offset + r * stride + k of the island's state row, for k <
    count and r < repeat (repeat above 1: a field of a record, such as an archive's cell)."""

    name: str
    offset: int
    count: int
    repeat: int = 1
    stride: int = 0


# The attributes of algorithm/state that name its fields, one entry per field of every island.
STATE_FIELD_ATTRIBUTES = ("field_island", "field_name", "field_offset", "field_count",
                          "field_repeat", "field_stride")  # fmt: skip


def state_fields_in_order(layout):
    """StateFields laid one after the other from (name, count) pairs, for the logs written before
    algorithm/state named its fields (the layouts below rebuild what the writer wrote then)."""
    fields, offset = [], 0
    for name, count in layout:
        fields.append(StateField(name, offset, count, 1, count))
        offset += count
    return fields


def decode_state(rows, fields):
    """Logged state rows [generation, value] by field name: [generation, count] for a field of
    repeat 1, else [generation, repeat, count]. Raises ValueError for a field past the rows."""
    rows = np.asarray(rows, dtype=float)
    named = {}
    for f in fields:
        index = f.offset + f.stride * np.arange(f.repeat)[:, None] + np.arange(f.count)[None, :]
        if index.size and (index.min() < 0 or index.max() >= rows.shape[1]):
            raise ValueError(f"field {f.name} reaches value {index.max()} of a state of "
                             f"{rows.shape[1]}")  # fmt: skip
        values = rows[:, index]
        named[f.name] = values[:, 0, :] if f.repeat == 1 else values
    return named


# The columns of archive/ besides its values, one row per changed cell.
ARCHIVE_COLUMNS = ("generation", "island", "cell")


def _archive_rows(changes, island, cells, generations):
    """The archive/ rows of `generations` generations, checked against the counts: (the row each
    generation ends at, whether each row is the island's, each row's cell). Raises ValueError if
    the rows are not the changes the counts say."""
    counts = np.asarray(changes["changes"], dtype=np.int64)[:generations]
    ends = np.cumsum(counts.sum(axis=1))
    total = int(ends[-1]) if len(ends) else 0
    if any(len(changes[name]) < total for name in ARCHIVE_COLUMNS + ("value",)):
        raise ValueError(f"archive/ has fewer rows than the {total} changes archive/changes "
                         "counts")  # fmt: skip
    if np.any(counts < 0) or np.any(counts[:, island] > cells):
        raise ValueError(f"archive/changes holds a count below 0 or above the {cells} cells")
    rows = np.repeat(np.arange(len(counts)), counts.sum(axis=1))
    expected_island = np.concatenate(
        [np.repeat(np.arange(counts.shape[1]), row) for row in counts] or [np.zeros(0, int)])
    generation = np.asarray(changes["generation"][:total])
    where = np.asarray(changes["island"][:total])
    cell = np.asarray(changes["cell"][:total])
    bad = (generation != rows) | (where != expected_island)
    mine = where == island
    bad |= mine & ((cell < 0) | (cell >= cells))
    if bad.any():
        k = int(np.argmax(bad))
        raise ValueError(f"archive/ row {k} is generation {generation[k]}, island {where[k]}, "
                         f"cell {cell[k]}: not a change archive/changes counts")  # fmt: skip
    return ends, mine, cell


def rebuild_archive(changes, island, cells, cell_size, generations, last_only=False):
    """One island's archive after each of `generations` generations [generation, cells *
    cell_size] from the archive/ datasets as read (`changes`: archive/changes [generation,
    island] and archive/generation, island, cell, value): every cell NaN, then the rows of
    generations 0 to g in order; with last_only, the archive after the last of them alone [1,
    cells * cell_size]. Raises ValueError if the rows are not the changes the counts say."""
    ends, mine, cell = _archive_rows(changes, island, cells, generations)
    total = int(ends[-1]) if len(ends) else 0
    values = np.asarray(changes["value"][:total])[:, :cell_size]
    state = np.full((cells, cell_size), np.nan)
    if last_only:
        # Each cell's last row: numpy leaves open which of repeated indices an assignment keeps.
        take = np.nonzero(mine)[0][::-1]
        _, first_of_reversed = np.unique(cell[take], return_index=True)
        take = take[first_of_reversed]
        state[cell[take]] = values[take]
        return state.reshape(1, -1)
    out = np.empty((generations, cells * cell_size))
    start = 0
    for g in range(generations):
        end = int(ends[g])
        take = np.nonzero(mine[start:end])[0] + start
        state[cell[take]] = values[take]
        out[g] = state.reshape(-1)
        start = end
    return out


def archive_totals(changes, island, cells, generations, qd_offset):
    """One island's coverage and QD-score after each of `generations` generations, both
    [generation], from the archive/ rows without rebuilding the archive: each row's first value
    (a filled cell's fitness) replaces what its cell held. The memory is the cells' fitness alone,
    whatever the generations; ValueError as rebuild_archive."""
    ends, mine, cell = _archive_rows(changes, island, cells, generations)
    total = int(ends[-1]) if len(ends) else 0
    fitness_of_row = np.asarray(changes["value"][:total, 0]) if total else np.zeros(0)
    held = np.full(cells, np.nan)
    coverage, score = np.empty(generations), np.empty(generations)
    filled, points = 0, 0.0
    start = 0
    for g in range(generations):
        end = int(ends[g])
        take = np.nonzero(mine[start:end])[0] + start
        before, after = held[cell[take]], fitness_of_row[take]
        filled += int(np.count_nonzero(~np.isnan(after)) - np.count_nonzero(~np.isnan(before)))
        points += float(np.nansum(after - qd_offset) - np.nansum(before - qd_offset))
        held[cell[take]] = after
        coverage[g] = filled / cells
        score[g] = points if filled else 0.0
        start = end
    return coverage, score


def cmaes_fields_of_old_logs(n, width, ipop_values=0):
    """The fields of a CMA-ES state of `width` values and n genes in a log written before
    algorithm/state named its fields: mean (n), sigma, p_sigma (n), p_c (n), C (the upper triangle
    column by column, n (n + 1) / 2 values, or for sep-CMA its diagonal, n values), update count;
    then, for IPOP, `ipop_values` more (ipop_state_size). Which C it is follows from the size (for
    n = 1 both are one value); raises ValueError if it fits neither."""
    base = width - ipop_values
    full, separable = 3 * n + 2 + n * (n + 1) // 2, 4 * n + 2
    if base not in (full, separable):
        extra = f" and {ipop_values} of IPOP" if ipop_values else ""
        raise ValueError(f"a CMA-ES state of {n} genes has {full} values (or {separable} if "
                         f"separable){extra}, not {width}")  # fmt: skip
    covariance = ("covariance_diagonal", n) if base == separable != full else (
        "covariance", n * (n + 1) // 2)  # fmt: skip
    fields = state_fields_in_order([("mean", n), ("sigma", 1), ("p_sigma", n), ("p_c", n),
                                    covariance, ("updates", 1)])  # fmt: skip
    if ipop_values:
        fields += [StateField(name, base + k, 1, 1, 1)
                   for k, name in enumerate(("restart", "pending", "best", "stalled"))]  # fmt: skip
        slots, slot = (ipop_values - 4) // (n + 2), n + 2
        first = base + 4
        fields += [StateField("slot/genotype", first, n, slots, slot),
                   StateField("slot/fitness", first + n, 1, slots, slot),
                   StateField("slot/injected", first + n + 1, 1, slots, slot)]  # fmt: skip
    return fields


def decode_cmaes(rows, n, ipop_values=0, fields=None):
    """The CmaesState of logged state rows [generation, value] of an n-gene CMA-ES, by the fields
    the log names (algorithm/state's attributes), or for a log without them by the layout of
    cmaes_fields_of_old_logs with `ipop_values` of IPOP. Raises ValueError if the rows do not
    hold such a state."""
    rows = np.asarray(rows, dtype=float)
    if fields is None:
        fields = cmaes_fields_of_old_logs(n, rows.shape[1], ipop_values)
    named = decode_state(rows, fields)
    missing = {"mean", "sigma", "p_sigma", "p_c", "updates"} - set(named)
    if missing or not {"covariance", "covariance_diagonal"} & set(named):
        raise ValueError(f"a CMA-ES state names no {', '.join(sorted(missing)) or 'covariance'}")
    g = len(rows)
    sep = "covariance_diagonal" in named
    if sep:
        covariance = named["covariance_diagonal"].copy()
    else:
        packed = named["covariance"]
        if packed.shape[1] != n * (n + 1) // 2:
            raise ValueError(f"a CMA-ES covariance of {n} genes has {n * (n + 1) // 2} values, "
                             f"not {packed.shape[1]}")  # fmt: skip
        covariance = np.zeros((g, n, n))
        upper_i, upper_j = [], []
        for j in range(n):  # column by column, rows 0..j of column j
            upper_i += range(j + 1)
            upper_j += [j] * (j + 1)
        covariance[:, upper_i, upper_j] = packed
        covariance[:, upper_j, upper_i] = packed
    zeros = np.zeros(g, dtype=np.int64)
    restart = named["restart"][:, 0].astype(np.int64) if "restart" in named else zeros
    pending = named["pending"][:, 0].astype(np.int64) if "pending" in named else zeros
    return CmaesState(named["mean"].copy(), named["sigma"][:, 0].copy(), named["p_sigma"].copy(),
                      named["p_c"].copy(), covariance, named["updates"][:, 0].astype(np.int64),
                      sep, restart, pending)  # fmt: skip


def ipop_state_size(n, population, restarts):
    """The values IPOP adds to a CMA-ES state of n genes: 4, then (2 ** restarts - 1) *
    population slots of n + 2 (a pending genotype, its fitness, whether it was injected); 0
    without restarts."""
    if restarts == 0:
        return 0
    return 4 + (2**restarts - 1) * population * (n + 2)


@dataclass(frozen=True)
class MapElitesGrid:
    """The cells of a MAP-Elites archive, from the job's [map_elites] table: descriptor k's range
    [lower[k], upper[k]] cut into bins[k] equal cells (a value outside the range counts in the
    edge cell), prod(bins) cells in all, in row-major order (the first descriptor varies
    slowest: numpy's C order of an array of shape bins)."""

    names: tuple  # each descriptor: a gait descriptor (GAIT_DESCRIPTORS) or a gene's name
    units: tuple  # each descriptor's unit, "" if it has none
    bins: tuple  # cells along each descriptor; a CVT's: (cells,), one index per cell
    lower: tuple
    upper: tuple
    qd_offset: float  # QD-score = sum over the filled cells of (fitness - qd_offset)
    # A CVT (map_elites.cells above 0): its centres [cell, descriptor] from archive/centre, each
    # cell the region nearest to its centre; None for a grid.
    centres: np.ndarray | None = field(default=None, compare=False)

    @property
    def cells(self):
        return math.prod(self.bins)

    @property
    def is_cvt(self):
        return self.centres is not None

    def cell_index(self, values):
        """The flat cell index of descriptor values [..., descriptor] (finite), as a MAP-Elites
        island finds it: a grid's bins (a value outside its range in the edge bin, row-major), or
        a CVT's nearest centre by the squared distance summed over the descriptors in order, ties
        to the lower index."""
        values = np.asarray(values, dtype=float)
        if not self.is_cvt:
            cell = np.zeros(values.shape[:-1], dtype=np.int64)
            for k, (bins, low, high) in enumerate(zip(self.bins, self.lower, self.upper)):
                at = np.clip(np.floor((values[..., k] - low) / (high - low) * bins), 0, bins - 1)
                cell = cell * bins + np.where(np.isfinite(at), at, 0).astype(np.int64)
            return cell
        flat = values.reshape(-1, values.shape[-1])
        cell = np.empty(len(flat), dtype=np.int64)
        for start in range(0, len(flat), 256):
            chunk = flat[start : start + 256]
            distance = np.zeros((len(chunk), len(self.centres)))
            for k in range(flat.shape[1]):
                distance += (chunk[:, None, k] - self.centres[None, :, k]) ** 2
            cell[start : start + len(chunk)] = np.argmin(distance, axis=1)
        return cell.reshape(values.shape[:-1])

    def cell_size(self, genes):
        """The values of one cell in algorithm/state: fitness, generation, index, the descriptors
        and the genome."""
        return 3 + len(self.names) + genes


def map_elites_grid(job, gene_names, gene_units, centres=None):
    """The MapElitesGrid of a parsed job's [map_elites] table (as the resolved job writes it,
    every key given), with `centres` [cell, descriptor] for a CVT (archive/centre of a MAP-Elites
    island); raises ValueError if the table is missing or does not hold together."""
    table = job.get("map_elites")
    if not isinstance(table, dict):
        raise ValueError("the job has no [map_elites] table")
    missing = [k for k in ("descriptors", "bins", "lower", "upper") if k not in table]
    if missing:
        raise ValueError(f"[map_elites] has no {', '.join(missing)}")
    names = tuple(str(name) for name in table["descriptors"])
    if not 1 <= len(names) <= 4:
        raise ValueError(f"map_elites.descriptors names {len(names)} descriptors, not 1 to 4")
    columns = {key: table[key] for key in ("bins", "lower", "upper")}
    for key, values in columns.items():
        if len(values) != len(names):
            raise ValueError(f"map_elites.{key} has {len(values)} entries for {len(names)} "
                             "descriptors")  # fmt: skip
    bins = tuple(int(b) for b in columns["bins"])
    lower, upper = tuple(map(float, columns["lower"])), tuple(map(float, columns["upper"]))
    if min(bins) < 1 or any(not low < high for low, high in zip(lower, upper)):
        raise ValueError("every descriptor needs at least one bin and lower below upper")
    cvt_cells = int(table.get("cells", 0))
    if cvt_cells > 0:
        if centres is None or np.shape(centres) != (cvt_cells, len(names)):
            raise ValueError(f"a CVT of {cvt_cells} cells needs its centres ({cvt_cells} x "
                             f"{len(names)}, archive/centre), got "
                             f"{None if centres is None else np.shape(centres)}")  # fmt: skip
        bins = (cvt_cells,)
    # A gene's unit as genome/unit writes it: "1" for none.
    units = {name: "" if unit == "1" else unit for name, unit in zip(gene_names, gene_units)}
    return MapElitesGrid(
        names=names,
        units=tuple(GAIT_DESCRIPTORS.get(name, units.get(name, "")) for name in names),
        bins=bins,
        lower=lower,
        upper=upper,
        qd_offset=float(table.get("qd_offset", 0.0)),
        centres=np.asarray(centres, dtype=float) if cvt_cells > 0 else None,
    )


@dataclass(frozen=True)
class Elite:
    """The elite of one cell of a MAP-Elites archive: logged individual `index` of generation
    `generation` of the island (population/genome[generation, island, index])."""

    cell: tuple  # its indices, one per descriptor
    fitness: float
    generation: int
    index: int
    descriptors: np.ndarray  # [descriptor]: its values, before clamping into the range
    genome: np.ndarray  # [gene]


@dataclass(frozen=True)
class MapElitesArchive:
    """One MAP-Elites island's archive over the generations: row g is the archive after
    generation g was inserted into it (the last row is the final archive). Each cell holds the
    fittest individual so far whose descriptors fell in it, or nothing: NaN, and -1 for its
    generation and index."""

    grid: MapElitesGrid
    fitness: np.ndarray  # [generation, *bins]
    source_generation: np.ndarray  # [generation, *bins] int64: the generation the elite was in
    source_index: np.ndarray  # [generation, *bins] int64: its index in that generation
    descriptors: np.ndarray  # [generation, *bins, descriptor], before clamping into the ranges
    genomes: np.ndarray  # [generation, *bins, gene]

    @property
    def filled(self):
        """Whether each cell holds an elite: [generation, *bins]."""
        return ~np.isnan(self.fitness)

    @property
    def coverage(self):
        """The fraction of the cells filled: [generation]."""
        return self.filled.reshape(len(self.fitness), -1).mean(axis=1)

    @property
    def qd_score(self):
        """The sum over the filled cells of (fitness - qd_offset): [generation], 0 when empty."""
        score = np.where(self.filled, self.fitness - self.grid.qd_offset, 0.0)
        return score.reshape(len(self.fitness), -1).sum(axis=1)

    def elite(self, generation, cell):
        """The Elite of `cell` (one index per descriptor) after generation `generation` (a row),
        or None if the cell is empty; ValueError if the cell is not one of the grid's."""
        grid = self.grid
        cell = tuple(int(k) for k in cell)
        if len(cell) != len(grid.bins):
            raise ValueError(f"cell {cell_text(cell)} has {len(cell)} "
                             f"ind{'ex' if len(cell) == 1 else 'ices'}, but the archive has "
                             f"{len(grid.bins)} descriptors ({', '.join(grid.names)}): one index "
                             "each")  # fmt: skip
        if not all(0 <= k < b for k, b in zip(cell, grid.bins)):
            ranges = ", ".join(f"0 to {b - 1} along {name}"
                               for name, b in zip(grid.names, grid.bins))  # fmt: skip
            raise ValueError(f"cell {cell_text(cell)} is out of range: the archive has cells "
                             f"{ranges}")  # fmt: skip
        where = (generation, *cell)
        if np.isnan(self.fitness[where]):
            return None
        return Elite(cell, float(self.fitness[where]), int(self.source_generation[where]),
                     int(self.source_index[where]), self.descriptors[where],
                     self.genomes[where])  # fmt: skip

    def elites(self, generation):
        """Every Elite after generation `generation` (a row), in row-major order of the cells."""
        cells = np.argwhere(self.filled[generation])
        return [self.elite(generation, cell) for cell in cells]

    def best(self, generation):
        """The fittest Elite after generation `generation` (the first of equals in row-major
        order), or None if the archive is empty."""
        return max(self.elites(generation), key=lambda elite: elite.fitness, default=None)


def cell_text(cell):
    """A cell's indices as messages and tables write them: (3, 4), or (3) for one."""
    return f"({', '.join(str(int(k)) for k in cell)})"


def map_elites_fields_of_old_logs(grid, genes):
    """The fields of a MAP-Elites archive over `grid` with `genes` genes in a log written before
    algorithm/state named its fields: grid.cells cells in row-major order, each [fitness,
    generation, index, descriptors, genome]."""
    width = grid.cell_size(genes)
    layout = [("fitness", 1), ("generation", 1), ("index", 1), ("descriptors", len(grid.names)),
              ("genome", genes)]  # fmt: skip
    return [StateField(f"cell/{f.name}", f.offset, f.count, grid.cells, width)
            for f in state_fields_in_order(layout)]  # fmt: skip


def decode_map_elites(rows, grid, genes, fields=None, first_generation=0):
    """The MapElitesArchive of logged state rows [generation, value] of a MAP-Elites island
    over `grid` with `genes` genes, by the fields the log names (algorithm/state's attributes),
    or for a log without them by map_elites_fields_of_old_logs; every value of an empty cell NaN.
    Row r is the archive after generation first_generation + r. Raises ValueError if the rows
    are not that archive or a filled cell names no logged individual of its past."""
    rows = np.asarray(rows, dtype=float)
    width = grid.cell_size(genes)
    if fields is None:
        if rows.shape[1] != grid.cells * width:
            raise ValueError(f"a MAP-Elites archive of {grid.cells} cells "
                             f"({' x '.join(map(str, grid.bins))}) with {len(grid.names)} "
                             f"descriptors and {genes} genes has {grid.cells * width} values "
                             f"({grid.cells} x {width}), not {rows.shape[1]}")  # fmt: skip
        fields = map_elites_fields_of_old_logs(grid, genes)
    named = decode_state(rows, fields)
    expected = {"cell/fitness": 1, "cell/generation": 1, "cell/index": 1,
                "cell/descriptors": len(grid.names), "cell/genome": genes}  # fmt: skip
    shapes = {name: named[name].shape[1:] if name in named else None for name in expected}
    if any(shapes[name] != (grid.cells, count) for name, count in expected.items()):
        raise ValueError(f"the archive's fields {shapes} do not fit {grid.cells} cells "
                         f"({' x '.join(map(str, grid.bins))}) of {len(grid.names)} descriptors "
                         f"and {genes} genes")  # fmt: skip
    cells = np.concatenate([named[name] for name in expected], axis=2)
    cells = cells.reshape(len(rows), *grid.bins, width)
    fitness = cells[..., 0]
    filled = ~np.isnan(fitness)
    sources = cells[filled][:, 1:3]
    valid = np.all((sources >= 0) & (sources == np.round(sources)), axis=1)
    # an elite of generation g or before
    valid &= sources[:, 0] <= np.nonzero(filled)[0] + first_generation
    if not valid.all():
        where = np.argwhere(filled)[np.argmin(valid)]
        generation, index = sources[np.argmin(valid)]
        raise ValueError(f"cell {cell_text(where[1:])} after generation "
                         f"{where[0] + first_generation} names "
                         f"generation {generation:g}, index {index:g}: no individual logged by "
                         "then")  # fmt: skip
    source = np.where(filled[..., None], cells[..., 1:3], -1).astype(np.int64)
    d = len(grid.names)
    return MapElitesArchive(
        grid=grid,
        fitness=fitness.copy(),
        source_generation=source[..., 0],
        source_index=source[..., 1],
        descriptors=cells[..., 3 : 3 + d].copy(),
        genomes=cells[..., 3 + d :].copy(),
    )


@dataclass(frozen=True)
class NamedArray:
    """A numpy array with a name for each axis, e.g. ("generation", "island", "individual")."""

    values: np.ndarray
    dims: tuple

    def __post_init__(self):
        if len(self.dims) != self.values.ndim:
            raise ValueError(f"{len(self.dims)} axis names for an array of {self.values.ndim} axes")

    def __array__(self, dtype=None):
        return self.values if dtype is None else self.values.astype(dtype)

    @property
    def shape(self):
        return self.values.shape

    def axis(self, name):
        """The position of the axis called `name`."""
        if name not in self.dims:
            raise ValueError(f"no axis {name!r}; the axes are {', '.join(self.dims)}")
        return self.dims.index(name)

    def sel(self, **indices):
        """Indexes axes by name, e.g. sel(generation=-1, island=0); an integer drops its axis."""
        key = [slice(None)] * len(self.dims)
        for name, index in indices.items():
            key[self.axis(name)] = index
        dims = tuple(d for d, k in zip(self.dims, key) if not isinstance(k, (int, np.integer)))
        return NamedArray(self.values[tuple(key)], dims)


@dataclass
class Run:
    """A run log: header, job, provenance and every complete generation (nothing beyond)."""

    path: Path
    schema_version: int
    evowalk_version: str
    git_commit: str
    seed: int
    islands: int
    population: int  # individuals per island
    scenarios: int  # scenarios per evaluation (1 in logs of schema version 1)
    status: str  # running, complete, stopped or failed
    generations: int  # complete generations: the length of every generation axis
    job_text: str  # the resolved job, TOML
    job: dict
    provenance: dict
    gene_names: list
    gene_units: list
    lower: np.ndarray  # [gene]
    upper: np.ndarray  # [gene]
    generation: dict  # generation/<name> as NamedArray: best_fitness, island_best, ...
    migrations: np.ndarray  # one record per migrant, fields MIGRATION_COLUMNS
    origin_names: list  # origin code -> name: random, elite, offspring, migrant
    termination_names: list  # termination code -> name
    # scenario/damaged_leg's codes -> leg names ([damage] leg = "drawn"); empty without it.
    damaged_leg_names: list = field(default_factory=list)
    task: Task = Task(WALKER)  # from the job text
    # Each island's algorithm (a name of evowalk's registry): algorithm/name where the log has it (schema
    # 3), else from the job text (algorithm.islands, else [algorithm] kind).
    algorithms: list = field(default_factory=list)
    # algorithm/state_size [island] (0: no state, as a GA's); zeros when there is no algorithm/.
    algorithm_state_size: np.ndarray | None = None
    # Each island's StateFields, from algorithm/state's field_* attributes; empty for a log
    # written before the log named them (the decoders then use the layouts of old logs).
    algorithm_state_fields: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)  # metric -> unit
    # Per individual; None when loaded with population=False.
    genome: NamedArray | None = None  # [generation, island, individual, gene]
    fitness: NamedArray | None = None  # [generation, island, individual]
    metrics: dict | None = None  # population/<metric> [generation, island, individual]
    origin: NamedArray | None = None  # codes into origin_names
    parents: NamedArray | None = None  # [generation, island, individual, parent]: rows or -1
    # With several scenarios: scenario/<metric> [generation, island, individual, scenario], the
    # fitness among them; and scenario/seed, friction_scale, mass_scale [generation, scenario].
    # With one, the population's own metrics with a scenario axis of length 1, and no settings.
    scenario_metrics: dict | None = None
    scenario_settings: dict | None = None
    # algorithm/state [generation, island, state], NaN-padded to the widest island's state; None
    # when the log has no algorithm/state (no island's algorithm has state besides an archive)
    # or population=False.
    algorithm_state: NamedArray | None = None
    # Each island's archive (schema 6): algorithm/archive_cells and archive_cell_size [island]
    # (zeros for none, and for logs before 6, which held archives in algorithm/state), the
    # StateFields of one cell (archive/value's attributes; offsets within the cell), and
    # archive/ as read (changes [generation, island], generation, island, cell, value), None
    # without archives or with population=False. _state_rows rebuilds an island's archive.
    archive_cells: np.ndarray | None = None
    archive_cell_size: np.ndarray | None = None
    # archive/centre [island, cell, descriptor]: the point each cell stands for (a grid's bin
    # centres, a CVT's centres), NaN-padded; None without archive/.
    archive_centres: np.ndarray | None = None
    archive_cell_fields: dict = field(default_factory=dict)
    archive_changes: dict | None = None
    # The process writing the log when it was read (writer_alive), None if there was none.
    writer: Writer | None = None
    # The root attributes of a run with a budget of evaluations (schema 4): the budget
    # (run.evaluations) and the rule by which it ends the run; None for a run without one.
    evaluation_budget: int | None = None
    budget_rule: str | None = None
    # What the log keeps of each genome ([log] genomes): "all" (every genome, population/genome;
    # every log before schema 5), "keys" or "elites" (only some: kept/). Under the latter two,
    # `genome` is NaN where the log did not store the genome, genome_kept says why (codes
    # GENOME_DROPPED, GENOME_STORED, GENOME_REGENERABLE; `evowalk evaluate --from` makes a
    # regenerable one again), `kept` holds kept/ as read (generation, island, index, genome) and
    # `latest` latest/ under "elites" (generation [2], genome [2, island, individual, gene]).
    genome_policy: str = "all"
    # What the log keeps of each algorithm state ([log] state, schema 7): "all", or "latest",
    # whose states are latest/state [3, island, state] (row g % 3: generation g) and
    # latest/state_generation [3], in `latest`, and `algorithm_state` None.
    state_policy: str = "all"
    genome_kept: NamedArray | None = None  # [generation, island, individual]
    genome_kept_names: list = field(default_factory=list)
    kept: dict | None = None
    latest: dict | None = None

    @property
    def evaluations_spent(self):
        """The evaluations of every complete generation, summed."""
        return int(self.generation["evaluations"].values.sum())

    @property
    def interrupted(self):
        """The log says running, but no process was writing it: the writer was killed."""
        return self.status == "running" and self.writer is None

    @property
    def name(self):
        return self.job["run"]["name"]

    @property
    def fitness_threshold(self):
        return float(self.job["run"]["fitness_threshold"])

    @property
    def max_generations(self):
        return int(self.job["run"]["generations"])

    @property
    def is_function(self):
        """The task is a benchmark function (fitness = -f), not the walker."""
        return self.task.is_function

    @property
    def cmaes_islands(self):
        """The islands that run CMA-ES, in order."""
        return [i for i, name in enumerate(self.algorithms) if name == CMAES]

    @property
    def map_elites_islands(self):
        """The islands that fill a MAP-Elites archive (MAP-Elites, CMA-ME, CMA-MAE), in order."""
        return [i for i, name in enumerate(self.algorithms) if name in ARCHIVE_ALGORITHMS]

    @property
    def map_elites_grid(self):
        """The MapElitesGrid of the job's [map_elites] table (see map_elites_grid)."""
        centres = None
        if self.archive_centres is not None and self.map_elites_islands:
            cells = int(self.job.get("map_elites", {}).get("cells", 0))
            dims = len(self.job.get("map_elites", {}).get("descriptors", []))
            centres = self.archive_centres[self.map_elites_islands[0], :cells, :dims]
        try:
            return map_elites_grid(self.job, self.gene_names, self.gene_units, centres)
        except (TypeError, ValueError) as error:
            raise AnalysisError(f"{self.path}: the job's [map_elites] is unreadable "
                                f"({error})") from None  # fmt: skip

    @property
    def mixed_algorithms(self):
        """Whether the islands run different algorithms."""
        return len(set(self.algorithms)) > 1

    def island_label(self, island):
        """"island 2", or "island 2 (cmaes)" when the islands run different algorithms."""
        if self.mixed_algorithms:
            return f"island {island} ({self.algorithms[island]})"
        return f"island {island}"

    def _state_rows(self, island, algorithm, what, rebuild=True):
        """The logged state rows [generation, value] of an island that runs `algorithm`, or one
        of a tuple of them (else an AnalysisError saying it has no `what`); with rebuild False,
        only those checks. An archive's rows are its cells alone (_archive_fields names them):
        the state beside it (CMA-ME's emitters) may be logged for the latest generations only."""
        if not 0 <= island < self.islands:
            raise AnalysisError(f"{self.path}: island {island} is out of range: the log has "
                                f"islands 0 to {self.islands - 1}")  # fmt: skip
        algorithms = algorithm if isinstance(algorithm, tuple) else (algorithm,)
        if self.algorithms[island] not in algorithms:
            names = ", ".join(algorithms[:-1]) + " or " * (len(algorithms) > 1) + algorithms[-1]
            raise AnalysisError(f"{self.path}: island {island} runs {self.algorithms[island]}, "
                                f"not {names}: it has no {what}")  # fmt: skip
        cells = int(self.archive_cells[island]) if self.archive_cells is not None else 0
        if (self.algorithm_state is None and cells == 0) or (cells and not self.archive_changes):
            raise AnalysisError(f"{self.path}: no algorithm state was read (load_run with "
                                "population=True reads it)")  # fmt: skip
        if not rebuild:
            return None
        size = int(self.algorithm_state_size[island])
        rows = (self.algorithm_state.values[:, island, :size] if self.algorithm_state is not None
                else np.zeros((self.generations, 0)))  # fmt: skip
        if cells == 0:
            return rows
        try:
            return rebuild_archive(self.archive_changes, island, cells,
                                   int(self.archive_cell_size[island]), self.generations)
        except ValueError as error:
            raise AnalysisError(f"{self.path}: archive/ of island {island}: {error}") from None

    def _state_fields(self, island):
        """The StateFields of an island's state as _state_rows gives it: algorithm/state's, or
        for an island with an archive (schema 6 on) its cells' alone; None for a log that names
        none."""
        cell = self.archive_cell_fields.get(island)
        if cell is None:
            return self.algorithm_state_fields.get(island)
        cells, stride = int(self.archive_cells[island]), int(self.archive_cell_size[island])
        return [StateField(f.name, f.offset, f.count, cells, stride) for f in cell]

    def cmaes_state(self, island):
        """The CmaesState of a CMA-ES island over the complete generations (see decode_cmaes)."""
        rows = self._state_rows(island, CMAES, "CMA-ES state")
        try:
            cmaes = self.job.get("cmaes", {})
            fields = self._state_fields(island)
            ipop = 0 if fields else ipop_state_size(len(self.gene_names),
                                                    int(self.job["ga"]["population"]),
                                                    int(cmaes.get("restarts", 0)))  # fmt: skip
            return decode_cmaes(rows, len(self.gene_names), ipop, fields)
        except ValueError as error:
            message = f"{self.path}: algorithm/state of island {island}: {error}"
            raise AnalysisError(message) from None

    def cmaes_sigma(self, island):
        """A CMA-ES island's step size sigma over the generations [generation], as a fraction of
        each gene's range."""
        return NamedArray(self.cmaes_state(island).sigma, (GENERATION,))

    def cmaes_mean(self, island, unit_box=True):
        """A CMA-ES island's mean over the generations [generation, gene]: in the unit box as
        logged, or with unit_box=False scaled to each gene's range (lower + mean (upper -
        lower); for a permutation gene, whose coordinate is a random key, that means nothing)."""
        mean = self.cmaes_state(island).mean
        if not unit_box:
            mean = self.lower + mean * (self.upper - self.lower)
        return NamedArray(mean, (GENERATION, GENE))

    def map_elites_archive(self, island):
        """The MapElitesArchive of a MAP-Elites island over the complete generations (see
        decode_map_elites), over the job's map_elites_grid."""
        rows = self._state_rows(island, ARCHIVE_ALGORITHMS, "MAP-Elites archive")
        grid = self.map_elites_grid
        try:
            fields = self._state_fields(island)
            return decode_map_elites(rows, grid, len(self.gene_names), fields)
        except ValueError as error:
            message = f"{self.path}: algorithm/state of island {island}: {error}"
            raise AnalysisError(message) from None

    def map_elites_archive_after(self, island, generation):
        """The MapElitesArchive of a MAP-Elites island after `generation` alone: one row, which
        a map's archive of schema 6 rebuilds from archive/'s rows without the archive of every
        generation (for a map of 10^4 cells and as many generations, tens of GB)."""
        if not 0 <= generation < self.generations:
            raise AnalysisError(f"{self.path}: generation {generation} is out of range: the log "
                                f"has generations 0 to {self.generations - 1}")  # fmt: skip
        cells = int(self.archive_cells[island]) if self.archive_cells is not None else 0
        if cells == 0 or not self.archive_changes:
            rows = self._state_rows(island, ARCHIVE_ALGORITHMS, "MAP-Elites archive")
            rows = rows[generation : generation + 1]
        else:
            self._state_rows(island, ARCHIVE_ALGORITHMS, "MAP-Elites archive", rebuild=False)
            try:
                rows = rebuild_archive(self.archive_changes, island, cells,
                                       int(self.archive_cell_size[island]), generation + 1,
                                       last_only=True)  # fmt: skip
            except ValueError as error:
                raise AnalysisError(f"{self.path}: archive/ of island {island}: {error}") from None
        try:
            return decode_map_elites(rows, self.map_elites_grid, len(self.gene_names),
                                     self._state_fields(island), generation)  # fmt: skip
        except ValueError as error:
            message = f"{self.path}: algorithm/state of island {island}: {error}"
            raise AnalysisError(message) from None

    def coverage(self, island):
        """The fraction of a MAP-Elites island's cells filled, after each generation
        [generation]."""
        return NamedArray(self._archive_totals(island)[0], (GENERATION,))

    def qd_score(self, island):
        """A MAP-Elites island's QD-score, the sum over its filled cells of (fitness -
        map_elites.qd_offset), after each generation [generation]."""
        return NamedArray(self._archive_totals(island)[1], (GENERATION,))

    def _archive_totals(self, island):
        """(coverage, QD-score) of a MAP-Elites island: from archive/'s rows where the log keeps
        them (schema 6), never rebuilding the archive of every generation, which a map of 10^4
        cells over 10^4 generations would not fit in memory; else from the decoded archive."""
        cells = int(self.archive_cells[island]) if self.archive_cells is not None else 0
        if cells == 0 or not self.archive_changes:
            archive = self.map_elites_archive(island)
            return archive.coverage, archive.qd_score
        self._state_rows(island, ARCHIVE_ALGORITHMS, "MAP-Elites archive", rebuild=False)
        try:
            return archive_totals(self.archive_changes, island, cells, self.generations,
                                  self.map_elites_grid.qd_offset)  # fmt: skip
        except ValueError as error:
            raise AnalysisError(f"{self.path}: archive/ of island {island}: {error}") from None


def load_run(path, population=True):
    """Reads a run log; with population=False, only its header and generation/ datasets."""
    with RunLog(path) as log:
        return log.read(population)


class RunLog:
    """An open run log, finished or still being written (SWMR): read() sees what is complete."""

    def __init__(self, path):
        self.path = Path(path)
        self._file = _open_hdf5(self.path)
        try:
            self._check_schema()
        except BaseException:
            self._file.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._file.close()

    def refresh(self):
        """The status and the number of complete generations now, as (status, generations)."""
        # Status first: a run that reads as finished has logged its last generation already.
        status = _text(self._read("status"))
        generations = int(self._read("generations_completed"))
        if generations < 0:
            raise AnalysisError(f"{self.path}: generations_completed is negative ({generations})")
        return status, generations

    def writer(self):
        """The process writing the log now (see lock.writer_alive), or None."""
        return writer_alive(self.path)

    def read(self, population=True):
        """Everything the log holds about its complete generations."""
        # The writer first: a writer that ends cleanly marks the log before it drops its lock.
        writer = self.writer()
        status, n = self.refresh()
        attrs = self._file.attrs
        islands, individuals = int(attrs["islands"]), int(attrs["population"])
        job_text = _text(self._read("job"))
        try:
            job = tomllib.loads(job_text)
            provenance = json.loads(_text(self._read("provenance")))
        except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
            raise AnalysisError(f"{self.path}: unreadable job or provenance ({error})") from None
        generation = {}
        for name, dims in GENERATION_DATASETS.items():
            row = (islands,) * (len(dims) - 1)
            generation[name] = NamedArray(self._read(f"generation/{name}", n, row), dims)
        names = self._strings("genome/name")
        # genome/unit is not part of the contract (DESIGN.md): an older writer may lack it.
        units = self._strings("genome/unit") if "genome/unit" in self._file else [""] * len(names)
        run = Run(
            path=self.path,
            schema_version=int(attrs["schema_version"]),
            evowalk_version=_text(attrs.get("evowalk_version", "")),
            git_commit=_text(attrs.get("git_commit", "")),
            seed=int(attrs.get("seed", 0)),
            islands=islands,
            population=individuals,
            scenarios=int(attrs.get("scenarios", 1)),
            status=status,
            generations=n,
            job_text=job_text,
            job=job,
            provenance=provenance,
            gene_names=names,
            gene_units=units,
            lower=self._read("genome/lower"),
            upper=self._read("genome/upper"),
            generation=generation,
            migrations=self._migrations(n, (islands, individuals)),
            origin_names=self._names("population/origin"),
            termination_names=self._names("population/termination"),
            task=self._task(job),
            writer=writer,
            evaluation_budget=(int(attrs["evaluation_budget"]) if "evaluation_budget" in attrs
                               else None),
            budget_rule=_text(attrs["budget_rule"]) if "budget_rule" in attrs else None,
            genome_policy=_text(attrs.get("genome_policy", "all")),
            state_policy=_text(attrs.get("state_policy", "all")),
        )  # fmt: skip
        self._read_algorithms(run)
        if population:
            self._read_population(run)
            self._read_algorithm_state(run)
        return run

    def _task(self, job):
        try:
            return task_of(job)
        except (TypeError, ValueError) as error:
            raise AnalysisError(f"{self.path}: the job's [task] is unreadable ({error})") from None

    def _read_algorithms(self, run):
        """Each island's algorithm and state size: algorithm/ if the log has it, else the job's."""
        if "algorithm" not in self._file:
            run.algorithms = algorithms_of(run.job, run.islands)
            run.algorithm_state_size = np.zeros(run.islands, dtype=np.int64)
            if len(run.algorithms) != run.islands:
                raise AnalysisError(f"{self.path}: the job's algorithm.islands names "
                                    f"{len(run.algorithms)} algorithms for {run.islands} "
                                    "islands")  # fmt: skip
            return
        run.algorithms = self._strings("algorithm/name")
        run.algorithm_state_size = np.asarray(self._read("algorithm/state_size"), dtype=np.int64)
        for name, values in (("name", run.algorithms), ("state_size", run.algorithm_state_size)):
            if len(values) != run.islands:
                raise AnalysisError(f"{self.path}: algorithm/{name} has {len(values)} entries "
                                    f"for {run.islands} islands")  # fmt: skip
        run.algorithm_state_fields = {}
        for name in ("algorithm/state", "latest/state"):
            if name in self._file:
                run.algorithm_state_fields = self._fields_of(name, run.islands)
        if "algorithm/archive_cells" in self._file:
            run.archive_cells = np.asarray(self._read("algorithm/archive_cells"), dtype=np.int64)
            run.archive_cell_size = np.asarray(self._read("algorithm/archive_cell_size"),
                                               dtype=np.int64)  # fmt: skip
            if len(run.archive_cells) != run.islands or len(run.archive_cell_size) != run.islands:
                raise AnalysisError(f"{self.path}: algorithm/archive_cells and archive_cell_size "
                                    f"need {run.islands} entries, one per island")  # fmt: skip
            run.archive_cell_fields = self._fields_of("archive/value", run.islands)
            run.archive_centres = self._read("archive/centre")
            if run.archive_centres.ndim != 3 or len(run.archive_centres) != run.islands:
                raise AnalysisError(f"{self.path}: archive/centre has shape "
                                    f"{run.archive_centres.shape}, expected ({run.islands}, "
                                    "cells, descriptors)")  # fmt: skip

    def _fields_of(self, dataset, islands):
        """Each island's StateFields from the field_* attributes of `dataset` ({}
        without)."""
        attrs = self._dataset(dataset).attrs
        if STATE_FIELD_ATTRIBUTES[0] not in attrs:
            return {}
        columns = [attrs.get(name) for name in STATE_FIELD_ATTRIBUTES]
        if any(c is None or len(c) != len(columns[0]) for c in columns):
            names = ", ".join(STATE_FIELD_ATTRIBUTES)
            raise AnalysisError(f"{self.path}: {dataset}'s attributes {names} are not one "
                                "table")  # fmt: skip
        fields = {}
        island, name, *numbers = columns
        for i, n, offset, count, repeat, stride in zip(island, name, *numbers):
            if not 0 <= int(i) < islands:
                raise AnalysisError(f"{self.path}: {dataset}'s field_island {int(i)} is "
                                    f"not an island of 0 to {islands - 1}")  # fmt: skip
            fields.setdefault(int(i), []).append(
                StateField(_text(n), int(offset), int(count), int(repeat), int(stride)))
        return fields

    def _read_algorithm_state(self, run):
        if "archive" in self._file:
            names = ("changes",) + ARCHIVE_COLUMNS + ("value",)
            run.archive_changes = {name: self._read(f"archive/{name}") for name in names[1:]}
            run.archive_changes["changes"] = self._read("archive/changes", run.generations,
                                                        (run.islands,))  # fmt: skip
        if "latest/state" in self._file:
            run.latest = dict(run.latest or {}, state=self._read("latest/state"),
                              state_generation=self._read("latest/state_generation"))  # fmt: skip
        if "algorithm/state" not in self._file:
            return
        width = self._dataset("algorithm/state").shape[-1]
        if run.algorithm_state_size.max(initial=0) > width or run.algorithm_state_size.min() < 0:
            raise AnalysisError(f"{self.path}: algorithm/state_size does not fit algorithm/state "
                                f"({width} values an island)")  # fmt: skip
        values = self._read("algorithm/state", run.generations, (run.islands, width))
        run.algorithm_state = NamedArray(values, (GENERATION, ISLAND, STATE))

    def _read_genomes(self, run):
        """population/genome, or under a genome policy other than "all" the genomes of kept/
        in place, NaN elsewhere, with population/genome_kept and latest/."""
        n, row = run.generations, (run.islands, run.population)
        genes = len(run.gene_names)
        if run.genome_policy == "all":
            values = self._read("population/genome", n, row + (genes,))
            run.genome = NamedArray(values, POPULATION_AXES + (GENE,))
            return
        if run.genome_policy not in ("keys", "elites"):
            raise AnalysisError(f"{self.path}: genome_policy is {run.genome_policy!r}, expected "
                                "'keys' or 'elites'")  # fmt: skip
        codes = self._read("population/genome_kept", n, row)
        run.genome_kept = NamedArray(codes, POPULATION_AXES)
        run.genome_kept_names = self._names("population/genome_kept")
        stored = np.argwhere(codes == GENOME_STORED)  # row order: generation, island, index
        kept = {name: self._read(f"kept/{name}") for name in ("generation", "island", "index")}
        kept["genome"] = self._read("kept/genome")
        if min(len(c) for c in kept.values()) < len(stored) or kept["genome"].shape[1:] != (
            genes,
        ):
            raise AnalysisError(f"{self.path}: kept/ does not hold the genomes "
                                "population/genome_kept stores: damaged")  # fmt: skip
        kept = {name: values[: len(stored)] for name, values in kept.items()}
        where = np.stack([kept["generation"], kept["island"], kept["index"]], axis=1)
        if not np.array_equal(where, stored):
            raise AnalysisError(f"{self.path}: kept/'s coordinates are not the rows "
                                "population/genome_kept stores: damaged")  # fmt: skip
        genome = np.full((n, *row, genes), np.nan)
        genome[tuple(stored.T)] = kept["genome"]
        run.genome = NamedArray(genome, POPULATION_AXES + (GENE,))
        run.kept = kept
        if run.genome_policy == "elites":
            run.latest = {"generation": self._read("latest/generation"),
                          "genome": self._read("latest/genome")}  # fmt: skip

    def _read_population(self, run):
        n, row = run.generations, (run.islands, run.population)
        self._read_genomes(run)
        run.fitness = NamedArray(self._read("population/fitness", n, row), POPULATION_AXES)
        run.origin = NamedArray(self._read("population/origin", n, row), POPULATION_AXES)
        run.parents = NamedArray(
            self._read("population/parents", n, row + (2,)), POPULATION_AXES + (PARENT,)
        )
        run.metrics = {}
        # Names only: HDF5 refuses to refresh a dataset that is open twice.
        for name in [k for k in self._dataset("population") if k not in _NOT_METRICS]:
            values = self._read(f"population/{name}", n, row)
            run.metrics[name] = NamedArray(values, POPULATION_AXES)
            unit = self._dataset(f"population/{name}").attrs.get("unit")
            if unit is not None:
                run.units[name] = _text(unit)
        run.scenario_metrics, run.scenario_settings = {}, {}
        if run.scenarios == 1:
            for name, values in [("fitness", run.fitness)] + list(run.metrics.items()):
                run.scenario_metrics[name] = NamedArray(values.values[..., None], SCENARIO_AXES)
            return
        k = run.scenarios
        for name in [m for m in self._dataset("scenario") if m not in _SCENARIO_SETTINGS]:
            values = self._read(f"scenario/{name}", n, row + (k,))
            run.scenario_metrics[name] = NamedArray(values, SCENARIO_AXES)
        if "damaged_leg" in self._dataset("scenario"):
            run.damaged_leg_names = self._names("scenario/damaged_leg")
        for name in [m for m in _SCENARIO_SETTINGS if m in self._dataset("scenario")]:
            run.scenario_settings[name] = NamedArray(
                self._read(f"scenario/{name}", n, (k,)), (GENERATION, SCENARIO)
            )

    def _migrations(self, n, row):
        columns = {name: self._read(f"migration/{name}") for name, _ in MIGRATION_COLUMNS}
        # One row per immigrant (origin 3) of the complete generations, in generation order; the
        # rows after them belong to a generation still being written, or cut short (a full
        # disk), and may hold anything.
        rows = int(np.count_nonzero(self._read("population/origin", n, row) == ORIGIN_MIGRANT))
        if min(len(c) for c in columns.values()) < rows:
            raise AnalysisError(f"{self.path}: migration/ has fewer rows than immigrants: damaged")
        table = np.zeros(rows, dtype=list(MIGRATION_COLUMNS))
        for name, _ in MIGRATION_COLUMNS:
            table[name] = columns[name][:rows]
        return table

    def _check_schema(self):
        attrs = self._file.attrs
        if "schema" not in attrs:
            raise AnalysisError(f"{self.path}: not an evowalk run log (no schema attribute)")
        schema = _text(attrs["schema"])
        if schema != SCHEMA:
            raise AnalysisError(
                f'{self.path}: not an evowalk run log (schema is "{schema}", expected "{SCHEMA}")'
            )
        if "schema_version" not in attrs:
            raise AnalysisError(f"{self.path}: no schema_version attribute")
        version = int(attrs["schema_version"])
        if not OLDEST_SCHEMA_VERSION <= version <= SCHEMA_VERSION:
            raise AnalysisError(
                f"{self.path}: unsupported schema_version {version} "
                f"(this analysis reads {OLDEST_SCHEMA_VERSION} to {SCHEMA_VERSION})"
            )
        for name in ("islands", "population"):
            if name not in attrs or int(attrs[name]) < 1:
                raise AnalysisError(f"{self.path}: attribute {name} is not a positive count")

    def _dataset(self, name):
        try:
            return self._file[name]
        except KeyError:
            raise AnalysisError(f"{self.path}: no {name}: not a complete run log") from None

    def _read(self, name, generations=None, row=None):
        """A dataset as it is now; with `generations`, its first rows, checking the shape."""
        dataset = self._dataset(name)
        try:
            dataset.refresh()
            if generations is None:
                return dataset[()]
            if dataset.shape[1:] != tuple(row) or dataset.shape[0] < generations:
                expected = ", ".join([f"{generations} or more", *map(str, row)])
                raise AnalysisError(
                    f"{self.path}: {name} has shape {dataset.shape}, expected ({expected})"
                )
            return dataset[:generations]
        except OSError as error:
            raise AnalysisError(f"{self.path}: cannot read {name} ({error})") from None

    def _strings(self, name):
        return [_text(v) for v in self._read(name)]

    def _names(self, name):
        return [_text(v) for v in self._dataset(name).attrs.get("names", [])]


def _open_hdf5(path):
    if not path.exists():
        raise AnalysisError(f"{path}: no such file")
    if path.is_dir():
        raise AnalysisError(f"{path}: is a directory, expected a run log (run.h5)")
    if not h5py.is_hdf5(path):
        raise AnalysisError(f"{path}: not an HDF5 file, expected an evowalk run log")
    try:
        return h5py.File(path, "r", libver="latest", swmr=True)
    except OSError as error:
        raise AnalysisError(f"{path}: cannot open ({error})") from None


def _text(value):
    """A string stored by HDF5 (str, bytes or a 0-d array of either), without NUL padding."""
    if isinstance(value, np.ndarray):
        value = value[()]
    if isinstance(value, bytes):
        value = value.decode("utf-8", errors="replace")
    return str(value).rstrip("\0")
