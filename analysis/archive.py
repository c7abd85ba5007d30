"""A MAP-Elites island's archive on the command line: the island meant, the logged individual
that is the elite of a cell, and the table `archive --text` prints."""

from . import stats
from .errors import AnalysisError
from .load import cell_text


def island_of(run, island=None):
    """`island` if given (its archive checks it), else the first island that runs MAP-Elites."""
    if island is not None:
        return island
    if not run.map_elites_islands:
        raise AnalysisError(f"{run.path}: no island runs map_elites, so there is no archive (the "
                            f"islands run {', '.join(dict.fromkeys(run.algorithms))})")  # fmt: skip
    return run.map_elites_islands[0]


def cell_location(run, island, cell, generation=None):
    """The stats.Location of the elite of `cell` (one index per descriptor) in the archive of
    `island` after `generation` (default: the last): the logged individual it is."""
    generation = stats.checked_generation(run, generation)
    archive = run.map_elites_archive_after(island, generation)
    try:
        elite = archive.elite(0, cell)
    except ValueError as error:
        raise AnalysisError(f"{run.path}: island {island}'s archive: {error}") from None
    if elite is None:
        filled = int(archive.filled[0].sum())
        raise AnalysisError(f"{run.path}: cell {cell_text(cell)} of island {island}'s archive is "
                            f"empty after generation {generation}: it has no elite ({filled} of "
                            f"{archive.grid.cells} cells are filled; archive --text lists "
                            "them)")  # fmt: skip
    return stats.location(run, elite.generation, island, elite.index)


def table(run, island, generation, command):
    """The lines `archive --text` prints about island `island`'s archive after `generation`:
    its descriptors, coverage, QD-score and best cell, how to replay an elite (`command` is how
    the analysis is run), then one row per filled cell in row-major order: its indices, the
    elite's descriptor values, fitness, and the generation and index it was logged at."""
    archive = run.map_elites_archive_after(island, generation)
    grid = archive.grid
    elites = archive.elites(0)
    best = archive.best(0)
    lines = [f"{run.path}: island {island}'s MAP-Elites archive after generation {generation} "
             f"(generations 0 to {run.generations - 1} logged)"]  # fmt: skip
    for k, (name, unit, low, high) in enumerate(zip(grid.names, grid.units, grid.lower,
                                                    grid.upper)):  # fmt: skip
        where = (" (a CVT's cells)" if grid.is_cvt
                 else f" in {grid.bins[k]} cells of {(high - low) / grid.bins[k]:g}")  # fmt: skip
        lines.append(f"descriptor {name}{f' ({unit})' if unit else ''}: [{low:g}, {high:g}]"
                     f"{where}")  # fmt: skip
    if grid.is_cvt:
        lines.append(f"cells: a centroidal Voronoi tessellation of {grid.cells} cells, each the "
                     "region nearest to its centre (archive/centre)")  # fmt: skip
    lines += [
        f"coverage: {len(elites)} of {grid.cells} cells filled "
        f"({100 * len(elites) / grid.cells:.1f}%)",
        f"QD-score: {archive.qd_score[0]:.6g} (the sum over the filled cells of fitness "
        f"- qd_offset, qd_offset = {grid.qd_offset:g})",
    ]
    if best is None:
        lines.append("best cell: none, the archive is empty")
        return lines
    lines += [
        f"best cell: {cell_text(best.cell)}, fitness {best.fitness:.6g} (generation "
        f"{best.generation}, index {best.index})",
        f"replay an elite: evowalk evaluate --from {run.path} --generation G --island {island} "
        "--index P",
    ]
    if not run.is_function:
        lines.append(f"animate one: {command} animate {run.path} --island {island} --cell "
                     f"{'c' if grid.is_cvt else ','.join('ijkl'[: len(grid.bins)])}")  # fmt: skip
    header = ["cell", *grid.names, "fitness", "generation", "index"]
    rows = [
        [cell_text(e.cell), *(f"{v:.6g}" for v in e.descriptors), f"{e.fitness:.6g}",
         str(e.generation), str(e.index)]
        for e in elites
    ]  # fmt: skip
    widths = [max(len(row[k]) for row in [header, *rows]) for k in range(len(header))]
    lines.append("")
    for row in [header, *rows]:
        cells = [row[0].ljust(widths[0])] + [v.rjust(w) for v, w in zip(row[1:], widths[1:])]
        lines.append("  ".join(cells))
    return lines
