"""Figures of a run (fitness, or f = -fitness of a function task; diversity; CMA-ES step sizes;
MAP-Elites coverage, QD-score and archives; gait metrics) and of a sweep (heatmaps, curves)."""

import io
import math

from .dependencies import missing_modules

try:
    import numpy as np
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle
    from matplotlib.ticker import (FuncFormatter, LogFormatterSciNotation, MaxNLocator,
                                   PercentFormatter)  # fmt: skip
except ImportError as error:
    raise missing_modules(__name__, error) from None

from . import significance, stats
from .errors import AnalysisError
from .sweep import (
    cost,
    equal_cost,
    facets,
    heatmap_axes,
    median_and_range,
    runtime_to_target,
    threshold,
    versus_best_cell,
)

DPI = 100
NESTED_BINS = 5  # per descriptor, in the nested grid of a 4-descriptor map
# Figure sizes in inches: the run figure, its parts on their own, one sweep heatmap, ...
RUN_SIZE = (12.0, 16.0)  # a walker's run
FUNCTION_RUN_SIZE = (12.0, 7.0)  # a function task's run: no gait panels
SIGMA_HEIGHT = RUN_SIZE[1] / 6.6  # added to either for the CMA-ES step-size panel (one row)
QD_HEIGHT = SIGMA_HEIGHT  # added for MAP-Elites' coverage and QD-score panels (one row)
ARCHIVE_RATIO = 1.6  # a row of MAP-Elites archives is this many rows of the step-size panel
ARCHIVE_HEIGHT = ARCHIVE_RATIO * SIGMA_HEIGHT  # added per row of (two) archives
MAX_RUN_ARCHIVES = 4  # the run figure draws the archives of the first 4 MAP-Elites islands
FITNESS_SIZE = (12.0, 5.0)
DIVERSITY_SIZE = (12.0, 3.5)
SIGMA_SIZE = (12.0, 3.5)
QD_SIZE = (12.0, 3.5)
ARCHIVE_SIZE = (7.0, 5.5)
METRICS_SIZE = (12.0, 10.0)
HEATMAP_SIZE = (6.5, 4.5)
CURVES_SIZE = (12.0, 5.0)
COMPARE_SIZE = (7.0, 5.0)  # one panel of compare_figure

BAND = (10, 90)  # percentiles of the population's fitness shaded behind the curves
# A function task's f = -fitness is drawn on a logarithmic axis, clipped from below at this (an
# exact optimum is f = 0).
F_FLOOR = 1e-16
MAX_ISLAND_LEGEND = 8  # islands beyond this are drawn but not named in the legend
# The heatmaps' explanation of their marks (see _marks).
MARKS_NOTE = (
    f"\nred outline: best cell; *: p < {significance.ALPHA} against it (Mann-Whitney, Holm)"
)

# The gait panels: title, unit and the metrics drawn in each.
METRIC_PANELS = (
    ("distance", "m", ("distance",)),
    ("speed", "m/s", ("speed",)),
    ("body height", "m", ("mean_height", "min_height")),
    ("tilt from upright", "deg", ("mean_tilt", "max_tilt")),
    (
        "leg activity",
        "rad/s",
        (
            "leg_activity_front_left",
            "leg_activity_front_right",
            "leg_activity_hind_left",
            "leg_activity_hind_right",
        ),
    ),
    ("energy", "J", ("energy",)),
    ("cost of transport", "", ("cost_of_transport",)),
    ("worst excursion past a joint limit", "deg", ("max_limit_excess",)),
)


def new_figure(size):
    """A figure drawn by Agg, independent of pyplot and of any display."""
    figure = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save(figure, path, dpi=DPI):
    """Writes the figure to a file; its format follows the file's extension."""
    try:
        figure.savefig(path, dpi=dpi)
    except (OSError, ValueError) as error:
        raise AnalysisError(f"{path}: cannot write the figure ({error})") from None


def png_bytes(figure, dpi=DPI):
    """The figure as PNG data."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def run_figure_size(run):
    """The run figure's size in inches: RUN_SIZE for the walker, FUNCTION_RUN_SIZE for a function
    task, either SIGMA_HEIGHT taller when an island runs CMA-ES, and QD_HEIGHT and ARCHIVE_HEIGHT
    per row of archives taller when islands run MAP-Elites."""
    width, height = FUNCTION_RUN_SIZE if run.is_function else RUN_SIZE
    height += SIGMA_HEIGHT * bool(run.cmaes_islands) + QD_HEIGHT * bool(run.map_elites_islands)
    return width, height + ARCHIVE_HEIGHT * math.ceil(len(_run_archives(run)) / 2)


def _run_archives(run):
    """The MAP-Elites islands whose archives the run figure draws: the first MAX_RUN_ARCHIVES."""
    return run.map_elites_islands[:MAX_RUN_ARCHIVES]


def run_figure(run):
    """Fitness (for a function task: f = -fitness on a log scale), diversity, the step size of
    each CMA-ES island (if any), the coverage and QD-score of each MAP-Elites island and the
    archives of the first MAX_RUN_ARCHIVES after the last generation, two a row (if any) and,
    for the walker, the best individual's gait metrics over the generations. A function task has
    no gait: its physics metrics are all 0, and not drawn."""
    stats.require_generations(run)
    figure = new_figure(run_figure_size(run))
    sigma, qd = bool(run.cmaes_islands), bool(run.map_elites_islands)
    archives = _run_archives(run)
    archive_rows = math.ceil(len(archives) / 2)
    gait_rows = 0 if run.is_function else math.ceil(len(METRIC_PANELS) / 2)
    ratios = (1.6, 1) + (1,) * (sigma + qd) + (ARCHIVE_RATIO,) * archive_rows + (1,) * gait_rows
    grid = figure.add_gridspec(len(ratios), 2, height_ratios=ratios)
    draw_fitness(figure.add_subplot(grid[0, :]), run)
    draw_diversity(figure.add_subplot(grid[1, :]), run)
    row = 2
    if sigma:
        draw_sigma(figure.add_subplot(grid[row, :]), run)
        row += 1
    if qd:
        draw_coverage(figure.add_subplot(grid[row, 0]), run)
        draw_qd_score(figure.add_subplot(grid[row, 1]), run)
        row += 1
    if archives:
        # A grid of their own: the colour bars leave the other panels' margins alone.
        cells = grid[row : row + archive_rows, :].subgridspec(archive_rows, 2)
        for k, island in enumerate(archives):
            draw_archive(figure.add_subplot(cells[k // 2, k % 2]), run, island)
    row += archive_rows
    if gait_rows:
        metric_axes = [figure.add_subplot(grid[row + k // 2, k % 2])
                       for k in range(len(METRIC_PANELS))]  # fmt: skip
        draw_metrics(metric_axes, run)
    title = _run_title(run)
    if len(run.map_elites_islands) > len(archives):
        title += (f"\narchives of the first {len(archives)} MAP-Elites islands only; the archive "
                  "command draws any island's")  # fmt: skip
    figure.suptitle(title)
    return figure


def fitness_figure(run):
    """The fitness curves alone."""
    return _single(FITNESS_SIZE, draw_fitness, run)


def diversity_figure(run):
    """The diversity curves alone."""
    return _single(DIVERSITY_SIZE, draw_diversity, run)


def sigma_figure(run):
    """The step size of each CMA-ES island alone (the run must have one)."""
    if not run.cmaes_islands:
        raise AnalysisError(f"{run.path}: no island runs CMA-ES: there is no step size to draw")
    return _single(SIGMA_SIZE, draw_sigma, run)


def qd_figure(run):
    """The coverage and QD-score of each MAP-Elites island alone (the run must have one)."""
    if not run.map_elites_islands:
        raise AnalysisError(f"{run.path}: no island runs MAP-Elites: there is no coverage or "
                            "QD-score to draw")  # fmt: skip
    stats.require_generations(run)
    figure = new_figure(QD_SIZE)
    draw_coverage(figure.add_subplot(1, 2, 1), run)
    draw_qd_score(figure.add_subplot(1, 2, 2), run)
    return figure


def archive_figure(run, island, generation=None):
    """The archive of a MAP-Elites island after `generation` (default: the last) alone."""
    stats.require_generations(run)
    figure = new_figure(ARCHIVE_SIZE)
    draw_archive(figure.add_subplot(), run, island, generation)
    return figure


def metrics_figure(run):
    """The gait metrics of the best individual of each generation alone."""
    stats.require_generations(run)
    figure = new_figure(METRICS_SIZE)
    rows = math.ceil(len(METRIC_PANELS) / 2)
    draw_metrics([figure.add_subplot(rows, 2, k + 1) for k in range(len(METRIC_PANELS))], run)
    return figure


def _single(size, draw, run):
    stats.require_generations(run)
    figure = new_figure(size)
    draw(figure.add_subplot(), run)
    return figure


def _run_title(run):
    """"name: 2 islands x 12, 15 generations, complete" for the GA on the walker (as before
    algorithms and tasks had names); otherwise the algorithm and the task come first, e.g.
    "sphere: cmaes on sphere (10-D), 1 island x 10, ..." (each island's algorithm in parentheses
    when they differ: "3 islands (cmaes, ga, random_search) x 6")."""
    names = [_algorithm_name(run, name) for name in run.algorithms]
    islands = f"{run.islands} island{'s' * (run.islands > 1)}"
    if run.mixed_algorithms:
        islands += f" ({', '.join(names)})"
    algorithm = names[0] if names and not run.mixed_algorithms else ""
    if algorithm == "ga" and not run.is_function:
        algorithm = ""
    task = str(run.task) if run.is_function else ""
    what = f"{algorithm} on {task}" if algorithm and task else algorithm or task
    return (
        f"{run.name}: {what + ', ' if what else ''}{islands} x {run.population}, "
        f"{run.generations} generation{'s' * (run.generations > 1)}, {run.status}"
    )


def _algorithm_name(run, name):
    """An algorithm as the title names it: "sep-cmaes" for CMA-ES with cmaes.separable."""
    if name == "cmaes" and run.job.get("cmaes", {}).get("separable", False):
        return "sep-cmaes"
    return name


def _f(fitness):
    """f = -fitness of a function task, clipped at F_FLOOR for a logarithmic axis."""
    return np.maximum(-np.asarray(fitness, dtype=float), F_FLOOR)


def _island_colors(count):
    cmap = colormaps["tab10"] if count <= 10 else colormaps["viridis"]
    return [cmap(i if count <= 10 else i / max(count - 1, 1)) for i in range(count)]


def draw_fitness(ax, run):
    """Best and mean fitness per island and overall, a percentile band, migrations marked; for a
    function task, the same of f = -fitness on a logarithmic axis (draw_function_value)."""
    if run.is_function:
        draw_function_value(ax, run)
        return
    _draw_fitness_lines(ax, run, lambda fitness: fitness, marker_size=None)
    # The job is resolved: every key is there.
    highest = run.job["fitness"]["distance_weight"] + run.job["fitness"]["speed_weight"]
    if run.fitness_threshold <= highest:
        ax.axhline(run.fitness_threshold, color="tab:red", lw=1, ls="-.", label="threshold")
    ax.set_ylabel("fitness")
    ax.set_title("fitness")
    _generation_axis(ax, run)
    ax.legend(fontsize="small", bbox_to_anchor=(1.01, 1), loc="upper left")


def draw_function_value(ax, run):
    """A function task's f = -fitness (0 at the optimum), the lower the better, on a logarithmic
    axis clipped at F_FLOOR: best and mean per island and overall, best so far, the population's
    BAND percentile band, migrants, and the threshold (f = -run.fitness_threshold) if above 0."""
    _draw_fitness_lines(ax, run, _f, marker_size=_marker_size(run))
    low, high = stats.fitness_percentiles(run, BAND)  # of fitness: f's high and low
    drawn = [_f(run.generation["best_fitness"].values), _f(high), _f(low)]
    if -run.fitness_threshold > F_FLOOR:
        ax.axhline(-run.fitness_threshold, color="tab:red", lw=1, ls="-.",
                   label=f"threshold (f = {-run.fitness_threshold:g})")  # fmt: skip
        drawn.append([-run.fitness_threshold])
    _log_axis(ax, drawn)
    ax.set_ylabel("f = -fitness (log)")
    ax.set_title(f"{run.task}: f = -fitness, the lower the better (0 at the optimum; drawn "
                 f"clipped at {F_FLOOR:g})")  # fmt: skip
    _generation_axis(ax, run)
    ax.legend(fontsize="small", bbox_to_anchor=(1.01, 1), loc="upper left")


def _draw_fitness_lines(ax, run, value, marker_size):
    """value(fitness) over the generations: the population's BAND percentile band, each island's
    best and mean (several islands), the best, the mean and the best so far, and the migrants."""
    g = np.arange(run.generations)
    low, high = stats.fitness_percentiles(run, BAND)
    band = f"population {BAND[0]}-{BAND[1]}th percentile"
    ax.fill_between(g, value(low), value(high), color="0.85", label=band)
    colors = _island_colors(run.islands)
    named = run.islands <= MAX_ISLAND_LEGEND
    if run.islands > 1:
        island_best = run.generation["island_best"].values
        island_mean = run.generation["island_mean"].values
        for i, color in enumerate(colors):
            label = run.island_label(i)
            best, mean = (f"{label} best", f"{label} mean") if named else (None, None)
            ax.plot(g, value(island_best[:, i]), color=color, lw=1, label=best)
            ax.plot(g, value(island_mean[:, i]), color=color, lw=1, ls="--", label=mean)
    mean = np.nanmean(run.fitness.values.reshape(run.generations, -1), axis=1)
    ax.plot(g, value(run.generation["best_fitness"].values), color="black", lw=2, marker=".",
            markersize=marker_size, label="best")  # fmt: skip
    ax.plot(g, value(mean), color="black", lw=1.5, ls="--", label="mean")
    ax.plot(g, value(stats.best_so_far(run)), color="black", lw=1, ls=":", label="best so far")
    _draw_migrations(ax, run, colors, value)


def _draw_migrations(ax, run, colors, value):
    """A dotted line at each generation with migrants, a cross per migrant at value(fitness)."""
    migrations = run.migrations
    if len(migrations):
        for generation in np.unique(migrations["generation"]):
            ax.axvline(generation, color="0.6", lw=0.6, ls=":", zorder=0)
        ax.scatter(migrations["generation"], value(migrations["fitness"]), marker="x", s=25,
                   zorder=3, color=[colors[t] for t in migrations["target_island"]],
                   label="migrant (colour: target island)")  # fmt: skip


def _draw_islands(ax, run, islands, values_of):
    """values_of(i) [generation] of each of `islands` over the generations, in the island's
    colour, labelled with its algorithm where the legend has room."""
    g = np.arange(run.generations)
    colors = _island_colors(run.islands)
    for i in islands:
        label = run.island_label(i) if run.islands <= MAX_ISLAND_LEGEND else None
        ax.plot(g, values_of(i), color=colors[i], lw=1.5, marker=".",
                markersize=_marker_size(run), label=label)  # fmt: skip


def draw_sigma(ax, run):
    """The step size sigma of each CMA-ES island after each generation's update (a fraction of
    each gene's range: the unit box's), on a logarithmic axis, in the island's colour."""
    _draw_islands(ax, run, run.cmaes_islands, lambda i: run.cmaes_sigma(i).values)
    _log_axis(ax, [run.cmaes_sigma(i).values for i in run.cmaes_islands])
    ax.set_ylabel("sigma (log)")
    title = "CMA-ES step size sigma, as a fraction of each gene's range"
    # IPOP restarts: a dotted line at each generation whose update restarted the search.
    colors = _island_colors(run.islands)
    restarted = False
    for i in run.cmaes_islands:
        restart = run.cmaes_state(i).restart
        for g in np.flatnonzero(np.diff(restart) > 0) + 1:
            ax.axvline(g, color=colors[i], ls=":", lw=1)
            restarted = True
    ax.set_title(title + (" (dotted: IPOP restarts)" if restarted else ""))
    _generation_axis(ax, run)
    ax.legend(fontsize="small", bbox_to_anchor=(1.01, 1), loc="upper left")


def draw_coverage(ax, run):
    """The share of the archive's cells filled of each MAP-Elites island over the generations,
    in the island's colour."""
    _draw_islands(ax, run, run.map_elites_islands, lambda i: run.coverage(i).values)
    ax.set_ylim(bottom=0)
    ax.yaxis.set_major_formatter(PercentFormatter(1.0))
    ax.set_ylabel("cells filled")
    ax.set_title(f"MAP-Elites coverage: the share of the {run.map_elites_grid.cells} cells "
                 "filled", fontsize="medium")  # fmt: skip
    _generation_axis(ax, run)
    ax.legend(fontsize="small")


def draw_qd_score(ax, run):
    """The QD-score of each MAP-Elites island over the generations, in the island's colour."""
    _draw_islands(ax, run, run.map_elites_islands, lambda i: run.qd_score(i).values)
    ax.set_ylabel("QD-score")
    ax.set_title(f"MAP-Elites QD-score: the sum over the filled cells of "
                 f"{_less_offset(run.map_elites_grid.qd_offset)}", fontsize="medium")  # fmt: skip
    _generation_axis(ax, run)
    ax.legend(fontsize="small")


def _less_offset(qd_offset):
    """ "fitness - 2", "fitness + 1" (for qd_offset = -1) or "fitness" (0)."""
    if qd_offset == 0:
        return "fitness"
    return f"fitness {'-' if qd_offset > 0 else '+'} {abs(qd_offset):g}"


def draw_archive(ax, run, island, generation=None):
    """The archive of a MAP-Elites island after `generation` (default: the last) as a heatmap of
    each cell's fitness (for a function task: f = -fitness in logarithmic colours, lower is
    better) over the descriptors' ranges, empty cells blank and the best cell outlined in red.
    The first descriptor runs along x, the second along y (one descriptor: a strip; three: each
    cell of the first two shows the best over the third; four: nested, as Cully et al. draw a
    gait map, each cell of the first two a grid of the third along x and the fourth along y);
    the top and right axes count the cells of the first two."""
    generation = stats.checked_generation(run, generation)
    # The archive after that generation alone: row 0.
    archive = run.map_elites_archive_after(island, generation)
    grid = archive.grid
    if grid.is_cvt:
        _draw_cvt_archive(ax, run, island, archive, generation)
        return
    image = _archive_image(archive.fitness[0], grid.bins)
    function = run.is_function
    if function:
        image = _f(image)  # NaN stays NaN
    cmap = colormaps["viridis_r" if function else "viridis"].copy()
    cmap.set_bad("white")
    finite = image[np.isfinite(image)]
    low, high = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    if function:
        norm = LogNorm(low, high if high > low else low * 10)
    else:
        norm = Normalize(low, high)
    x_range = (grid.lower[0], grid.upper[0])
    y_range = (grid.lower[1], grid.upper[1]) if len(grid.bins) > 1 else (0.0, 1.0)
    shown = ax.imshow(image, origin="lower", extent=x_range + y_range, aspect="auto", cmap=cmap,
                      norm=norm, interpolation="nearest")  # fmt: skip
    if finite.size:
        bar = ax.figure.colorbar(shown, ax=ax, pad=0.02)
        bar.set_label("f = -fitness (log)" if function else "fitness")
        if function:
            bar.ax.yaxis.set_minor_formatter(_minor_log_labels())
    best = archive.best(0)
    if best is not None:
        column, row = _archive_pixel(best.cell, grid.bins)
        width = (x_range[1] - x_range[0]) / image.shape[1]
        height = (y_range[1] - y_range[0]) / image.shape[0]
        ax.add_patch(Rectangle((x_range[0] + column * width, y_range[0] + row * height),
                               width, height, fill=False, edgecolor="red", lw=2,
                               zorder=3))  # fmt: skip
    if len(grid.bins) == 4:  # the outer cells' edges
        for k in range(1, grid.bins[0]):
            ax.axvline(x_range[0] + k * (x_range[1] - x_range[0]) / grid.bins[0], color="0.4",
                       lw=0.8)  # fmt: skip
        for k in range(1, grid.bins[1]):
            ax.axhline(y_range[0] + k * (y_range[1] - y_range[0]) / grid.bins[1], color="0.4",
                       lw=0.8)  # fmt: skip
    ax.set_xlabel(_descriptor_label(grid, 0))
    _cell_axis(ax, "x", x_range, grid.bins[0])
    if len(grid.bins) > 1:
        ax.set_ylabel(_descriptor_label(grid, 1))
        _cell_axis(ax, "y", y_range, grid.bins[1])
    else:
        ax.set_yticks([])
    filled = int(archive.filled[0].sum())
    title = (f"{run.island_label(island)}: archive after generation {generation}\n{filled} of "
             f"{grid.cells} cells filled ({100 * filled / grid.cells:.1f}%), QD-score "
             f"{archive.qd_score[0]:.4g}; red outline: the best cell")  # fmt: skip
    if len(grid.bins) == 3:
        title += f"\ncolour: the best over {_descriptor_label(grid, 2)}"
    if len(grid.bins) == 4:
        title += (f"\nwithin each cell: {_descriptor_label(grid, 2)} along x, "
                  f"{_descriptor_label(grid, 3)} along y")  # fmt: skip
    ax.set_title(title, fontsize="medium")


def nested_grid(points, values, lower, upper, bins=NESTED_BINS):
    """The paper's picture of a 4-D map as a 2-D image: descriptors 0 and 1 choose the outer
    square, 2 and 3 the pixel within it (bins per descriptor). Each pixel holds the highest value
    of the points in it (NaN where none). Returns (image of (bins^2, bins^2), each point's (row,
    column) in it)."""
    points = np.asarray(points, dtype=float)
    scaled = (points - lower) / (np.asarray(upper) - lower)
    index = np.clip(np.floor(scaled * bins).astype(int), 0, bins - 1)
    rows = index[:, 1] * bins + index[:, 3]
    cols = index[:, 0] * bins + index[:, 2]
    image = np.full((bins * bins, bins * bins), np.nan)
    for r, c, v in zip(rows, cols, values):
        if np.isnan(image[r, c]) or v > image[r, c]:
            image[r, c] = v
    return image, rows, cols


def draw_nested(ax, names, image, bins=NESTED_BINS, label="fitness", norm=None):
    """Draws nested_grid's image with the outer squares' lines and the axes named."""
    shown = ax.imshow(image, origin="lower", cmap=colormaps["viridis"], norm=norm,
                      interpolation="nearest", extent=(0, bins * bins, 0, bins * bins))  # fmt: skip
    for k in range(1, bins):
        ax.axhline(k * bins, color="white", linewidth=1.2)
        ax.axvline(k * bins, color="white", linewidth=1.2)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xlabel(f"{names[0]} (outer) / {names[2]} (inner)")
    ax.set_ylabel(f"{names[1]} (outer) / {names[3]} (inner)")
    bar = ax.figure.colorbar(shown, ax=ax, pad=0.02)
    bar.set_label(label)
    return shown


def _draw_nested_cvt(ax, run, island, archive, generation, cells):
    """A 4-descriptor CVT archive as Cully et al. draw a gait map: the nested grid of its filled
    cells' centres (about cells^(1/4) bins per descriptor, at most 10), each square the best."""
    grid = archive.grid
    bins = int(min(10, max(2, math.ceil(grid.cells**0.25))))
    fitness = archive.fitness[0][cells]
    image, _, _ = nested_grid(grid.centres[cells], fitness, grid.lower, grid.upper, bins)
    draw_nested(ax, [_descriptor_label(grid, k) for k in range(4)], image, bins)
    count = len(cells)
    ax.set_title(f"{run.island_label(island)}: archive after generation {generation}\n{count} of "
                 f"{grid.cells} CVT cells filled ({100 * count / grid.cells:.1f}%), QD-score "
                 f"{archive.qd_score[0]:.4g}\nnested grid of {bins}^4 squares: each the "
                 "best of the cells whose centres fall in it", fontsize="medium")  # fmt: skip


def _draw_cvt_archive(ax, run, island, archive, generation):
    """draw_archive's picture of a CVT archive: each filled cell a dot at its centre on the
    first two descriptors, coloured by its fitness (the best drawn last, on top, and ringed in
    red); with more descriptors, the cells whose centres fall behind each other show the best."""
    grid = archive.grid
    fitness = archive.fitness[0]
    filled = np.isfinite(fitness)
    cells = np.nonzero(filled)[0]
    if len(grid.names) == 4:
        _draw_nested_cvt(ax, run, island, archive, generation, cells)
        return
    order = cells[np.argsort(fitness[cells], kind="stable")]  # the best last
    function = run.is_function
    shown_values = _f(fitness[order]) if function else fitness[order]
    cmap = colormaps["viridis_r" if function else "viridis"]
    y = 1 if len(grid.names) > 1 else None
    centres = grid.centres
    xs = centres[order, 0]
    ys = centres[order, y] if y is not None else np.zeros(len(order))
    size = max(2.0, 4000.0 / grid.cells)
    if len(order):
        norm = LogNorm() if function and np.all(shown_values > 0) else Normalize()
        shown = ax.scatter(xs, ys, c=shown_values, s=size, cmap=cmap, norm=norm, linewidths=0)
        bar = ax.figure.colorbar(shown, ax=ax, pad=0.02)
        bar.set_label("f = -fitness (log)" if function else "fitness")
        best = order[-1]
        ax.scatter([centres[best, 0]], [centres[best, y] if y is not None else 0.0], s=8 * size,
                   facecolors="none", edgecolors="red", linewidths=1.5, zorder=3)  # fmt: skip
    ax.set_xlim(grid.lower[0], grid.upper[0])
    ax.set_xlabel(_descriptor_label(grid, 0))
    if y is not None:
        ax.set_ylim(grid.lower[y], grid.upper[y])
        ax.set_ylabel(_descriptor_label(grid, y))
    else:
        ax.set_yticks([])
    count = int(filled.sum())
    title = (f"{run.island_label(island)}: archive after generation {generation}\n{count} of "
             f"{grid.cells} CVT cells filled ({100 * count / grid.cells:.1f}%), QD-score "
             f"{archive.qd_score[0]:.4g}\ndots: the filled cells' centres; red ring: "
             "the best")  # fmt: skip
    if len(grid.names) > 2:
        title += f"\n{len(grid.names) - 2} more descriptors behind: the best cell drawn on top"
    ax.set_title(title, fontsize="medium")


def _archive_image(fitness, bins):
    """An archive's fitness [cells along each descriptor] as the image draw_archive shows,
    [y, x]: see there."""
    if len(bins) == 1:
        return fitness[None, :]
    if len(bins) == 3:
        fitness = np.fmax.reduce(fitness, axis=2)  # NaN only where all three are empty
    if len(bins) == 4:
        b0, b1, b2, b3 = bins
        return fitness.transpose(1, 3, 0, 2).reshape(b1 * b3, b0 * b2)
    return fitness.T


def _archive_pixel(cell, bins):
    """The (column, row) of draw_archive's image that shows `cell`."""
    if len(bins) == 1:
        return cell[0], 0
    if len(bins) == 4:
        return cell[0] * bins[2] + cell[2], cell[1] * bins[3] + cell[3]
    return cell[0], cell[1]


def _descriptor_label(grid, k):
    """ "speed (m/s): 10 cells over [-0.5, 2]"; a CVT's: "speed (m/s) over [-0.5, 2]"."""
    unit = f" ({grid.units[k]})" if grid.units[k] else ""
    cells = "" if grid.is_cvt else f": {grid.bins[k]} cells"
    return f"{grid.names[k]}{unit}{cells} over [{grid.lower[k]:g}, {grid.upper[k]:g}]"


def _cell_axis(ax, axis, value_range, bins):
    """A secondary axis on top (x) or on the right (y) numbering the cells along a descriptor,
    at their centres: the indices of `animate --cell`."""
    low, high = value_range
    width = (high - low) / bins
    functions = (lambda v: (v - low) / width - 0.5, lambda k: low + (k + 0.5) * width)
    if axis == "x":
        cells = ax.secondary_xaxis("top", functions=functions)
        cells.xaxis.set_major_locator(MaxNLocator(integer=True))
        cells.set_xlabel("cell index", fontsize="small")
    else:
        cells = ax.secondary_yaxis("right", functions=functions)
        cells.yaxis.set_major_locator(MaxNLocator(integer=True))
        cells.set_ylabel("cell index", fontsize="small")


def draw_diversity(ax, run):
    """Mean normalised distance between genomes, per island and pooled over the islands; for a
    function task on a logarithmic axis (clipped at F_FLOOR), since a search that converges
    there, as CMA-ES does, shrinks it by orders of magnitude."""
    g = np.arange(run.generations)
    per_island, pooled = stats.diversity(run)
    per_island, pooled = per_island.values, pooled.values
    if run.is_function:
        per_island, pooled = np.maximum(per_island, F_FLOOR), np.maximum(pooled, F_FLOOR)
    if run.islands > 1:
        named = run.islands <= MAX_ISLAND_LEGEND
        for i, color in enumerate(_island_colors(run.islands)):
            label = run.island_label(i) if named else None
            ax.plot(g, per_island[:, i], color=color, lw=1, label=label)
    ax.plot(g, pooled, color="black", lw=2, marker=".",
            markersize=_marker_size(run) if run.is_function else None,
            label="all islands" if run.islands > 1 else "population")  # fmt: skip
    title = "diversity: mean distance between genomes, genes scaled to their ranges"
    if run.is_function:
        _log_axis(ax, [per_island, pooled])
        ax.set_ylabel("mean distance (log)")
        ax.set_title(f"{title} (log scale)")
    else:
        ax.set_ylabel("mean distance")
        ax.set_title(title)
        ax.set_ylim(bottom=0)
    _generation_axis(ax, run)
    ax.legend(fontsize="small", bbox_to_anchor=(1.01, 1), loc="upper left")


def draw_metrics(axes, run):
    """One panel per entry of METRIC_PANELS: the metrics of each generation's best individual."""
    best = stats.best_metrics(run)
    g = np.arange(run.generations)
    for ax, (title, unit, names) in zip(axes, METRIC_PANELS):
        for name in names:
            if name in best:
                values = np.where(np.isfinite(best[name]), best[name], np.nan)
                ax.plot(g, values, marker=".", lw=1.2, label=name.replace("leg_activity_", ""))
        ax.set_title(f"best individual: {title}", fontsize="medium")
        ax.set_ylabel(unit)
        _generation_axis(ax, run)
        if len(names) > 1:
            ax.legend(fontsize="x-small", ncol=2)


def _marker_size(run):
    """Smaller markers on the new (function, sigma) curves of a long run, where they crowd."""
    return 4 if run.generations > 100 else 6


def _log_axis(ax, values):
    """A logarithmic y axis for `values` (arrays); where they span less than a factor of 10
    (where matplotlib would label the minor ticks as 2.9x10^-1), plain labels (0.29); up to two
    decades, labels at 2 and 5 x 10^k too."""
    ax.set_yscale("log")
    finite = np.concatenate([np.ravel(v) for v in values]) if values else np.array([])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    if finite.size and finite.max() < 10 * finite.min():
        plain = FuncFormatter(lambda v, _: f"{v:.3g}")
        ax.yaxis.set_major_formatter(plain)
        ax.yaxis.set_minor_formatter(plain)
    else:
        ax.yaxis.set_minor_formatter(_minor_log_labels())


def _minor_log_labels():
    """Labels of a log axis's minor ticks (2 and 5 x 10^k) where it spans at most two decades."""
    return LogFormatterSciNotation(labelOnlyBase=False, minor_thresholds=(2, 0.5))


def _generation_axis(ax, run):
    ax.set_xlabel("generation")
    ax.set_xlim(-0.5, max(run.generations - 0.5, 0.5))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(alpha=0.3)


def sweep_figure(sweep, x=None, y=None):
    """Heatmaps over two swept keys (x, y) of the median final best fitness and the median
    evaluations to the threshold over the repeats; one row of two per value of the other keys.
    The best cell of the sweep is outlined, and an asterisk marks each cell that differs from it
    significantly (see _marks)."""
    x, y = heatmap_axes(sweep, x, y)
    groups = facets(sweep, x, y)
    function = sweep.is_function
    best_cell = _function_best_cell if function else _best_cell
    best_title = ("median final best f = -fitness (log colour, lower is better)" if function
                  else "median final best fitness")  # fmt: skip
    if not equal_cost(sweep):
        # Cells that spent different evaluations: each says what it spent.
        best_cell = _with_cost(best_cell)
    best_marks = _marks(sweep, "final_best")
    evaluations_marks = _marks(sweep, "evaluations_to_threshold")
    width, height = HEATMAP_SIZE
    figure = new_figure((2 * width, height * len(groups)))
    for row, facet in enumerate(groups):
        where = "".join(f"\n{k} = {_value(v)}" for k, v in facet.fixed.items())
        best_ax = figure.add_subplot(len(groups), 2, 2 * row + 1)
        evals_ax = figure.add_subplot(len(groups), 2, 2 * row + 2)
        title = best_title + where + MARKS_NOTE
        _heatmap(best_ax, sweep, facet, x, y, best_cell, "viridis_r" if function else "viridis",
                 title, best_marks, log=function)  # fmt: skip
        title = (f"evaluations to fitness {_threshold(sweep)}: runtime ECDF's median, share "
                 "reached" + where + MARKS_NOTE)  # fmt: skip
        _heatmap(evals_ax, sweep, facet, x, y, _evaluations_cell, "viridis_r", title,
                 evaluations_marks)  # fmt: skip
    title = f"sweep {sweep.name}: {len(sweep.points)} points, {sweep.repeats} repeats each"
    cost_text = cost(sweep)
    if cost_text is not None:
        title += f"; {cost_text}"
    if sweep.overrides:
        title += "\n--set " + ", ".join(sweep.overrides)
    figure.suptitle(title)
    return figure


def _marks(sweep, metric):
    """The best cell of the sweep for `metric` and the cells that differ from it significantly
    (Holm-corrected Mann-Whitney p < significance.ALPHA), as parameter tuples: (best, {cells})."""
    best, p_values = versus_best_cell(sweep, metric)
    return best, {cell for cell, p in p_values.items() if p < significance.ALPHA}


def _threshold(sweep):
    value = threshold(sweep.points, sweep.target)
    return "threshold" if value is None else _value(value)


def _with_cost(cell_value):
    """cell_value with a last line of annotation: the median evaluations the cell's points
    spent."""
    def annotated(points):
        value, text = cell_value(points)
        spent = [p.evaluations for p in points if p.evaluations is not None]
        return value, text + (f"\n{np.median(spent):.0f} evals" if spent else "")
    return annotated


def _best_cell(points):
    """Median final best fitness of a cell, and its annotation: the range over the repeats."""
    median, low, high = median_and_range([p.final_best for p in points])
    if math.isnan(median):
        return median, "no data"
    counted = sum(p.final_best is not None for p in points)
    return median, f"{median:.3f}\n{low:.3f}-{high:.3f}\n(n={counted})"


def _function_best_cell(points):
    """A function task's cell: the median final best f = -fitness (clipped at F_FLOOR, for the
    logarithmic colours), and its annotation: the median, the range over the repeats."""
    median, low, high = median_and_range([p.final_best for p in points])
    if math.isnan(median):
        return median, "no data"
    counted = sum(p.final_best is not None for p in points)
    # An en dash between the extremes: a hyphen would read as the sign of an exponent's.
    return max(-median, F_FLOOR), f"{-median:.3g}\n{-high:.3g}\u2013{-low:.3g}\n(n={counted})"


def _evaluations_cell(points):
    """Evaluations to the threshold: the runtime ECDF's median (sweep.runtime_to_target; "not
    reached" where fewer than half of the repeats reached it), the range of those that did, and
    the share that did."""
    median, share, counted = runtime_to_target(points)
    if counted == 0:
        return math.nan, "no data"
    reached = [p.evaluations_to_threshold for p in points if p.evaluations_to_threshold is not None]
    lines = [f"{median:.0f}" if math.isfinite(median) else "not reached"]
    if reached:
        lines.append(f"{min(reached)}-{max(reached)}")
    lines.append(f"{len(reached)}/{counted} reached ({share:.0%})")
    return (median if math.isfinite(median) else math.nan), "\n".join(lines)


def _heatmap(ax, sweep, facet, x, y, cell_value, cmap_name, title, marks, log=False):
    xs = sweep.values(x) if x else [None]
    ys = sweep.values(y) if y else [None]
    grid = np.full((len(ys), len(xs)), np.nan)
    texts = {}
    best, different = marks
    for (xv, yv), points in facet.cells.items():
        cell = (ys.index(yv), xs.index(xv))
        grid[cell], texts[cell] = cell_value(points)
        parameters = tuple(points[0].parameters.values())
        if parameters in different:
            lines = texts[cell].split("\n")
            texts[cell] = "\n".join([lines[0] + " *"] + lines[1:])
        if parameters == best:
            ax.add_patch(Rectangle((cell[1] - 0.5, cell[0] - 0.5), 1, 1, fill=False,
                                   edgecolor="red", lw=2.5, zorder=3))  # fmt: skip
    cmap = colormaps[cmap_name].copy()
    cmap.set_bad("0.85")
    finite = grid[np.isfinite(grid)]
    if log and finite.size:
        low, high = finite.min(), finite.max()
        norm = LogNorm(low, high if high > low else low * 10)
    else:
        norm = Normalize(*((finite.min(), finite.max()) if finite.size else (0.0, 1.0)))
    image = ax.imshow(grid, origin="lower", cmap=cmap, norm=norm, aspect="auto")
    if finite.size:
        bar = ax.figure.colorbar(image, ax=ax)
        if log:
            bar.ax.yaxis.set_minor_formatter(_minor_log_labels())
    for (row, col), text in texts.items():
        value = grid[row, col]
        red, green, blue, _ = cmap(norm(value)) if math.isfinite(value) else (1, 1, 1, 1)
        dark = 0.299 * red + 0.587 * green + 0.114 * blue < 0.5
        ax.text(col, row, text, ha="center", va="center", fontsize="small",
                color="white" if dark else "black")
    ax.set_xticks(range(len(xs)), [_value(v) for v in xs])
    ax.set_yticks(range(len(ys)), [_value(v) for v in ys])
    ax.set_xlabel(x or "")
    ax.set_ylabel(y or "")
    ax.set_title(title, fontsize="medium")


def sweep_curves_figure(sweep):
    """Best fitness so far against evaluations for every point, one colour per parameter set;
    for a sweep of a function task, the best f = -fitness so far on a logarithmic axis."""
    function = sweep.is_function
    figure = new_figure(CURVES_SIZE)
    ax = figure.add_subplot()
    combos = list(dict.fromkeys(tuple(p.parameters.values()) for p in sweep.points))
    colors = _island_colors(len(combos))
    labelled = set()
    for point in sweep.points:
        if point.run is None or point.run.generations == 0:
            continue
        combo = tuple(point.parameters.values())
        label = None
        if combo not in labelled and len(combos) <= 2 * MAX_ISLAND_LEGEND:
            parameters = point.parameters.items()
            label = ", ".join(f"{k.split('.')[-1]}={_value(v)}" for k, v in parameters)
            labelled.add(combo)
        evaluations = np.cumsum(point.run.generation["evaluations"].values)
        best = stats.best_so_far(point.run)
        ax.plot(evaluations, _f(best) if function else best, marker=".",
                color=colors[combos.index(combo)], lw=1.2, label=label)
    ax.set_xlabel("evaluations")
    if function:
        _log_axis(ax, [line.get_ydata() for line in ax.get_lines()])
        ax.set_ylabel(f"best f = -fitness so far (log; clipped at {F_FLOOR:g})")
    else:
        ax.set_ylabel("best fitness so far")
    ax.set_title("every point of the sweep (one line per repeat)")
    ax.grid(alpha=0.3)
    if labelled:
        ax.legend(fontsize="small", bbox_to_anchor=(1.01, 1), loc="upper left")
    return figure


def compare_figure(values, label, runtime=False, log_f=False):
    """Each group's values (name -> [value, or None where the threshold was not reached]) over a
    box from its quartiles to its median (as significance.median_iqr: the compare table's) and
    whiskers to its extremes, `label` along y; runs that did not reach the threshold sit on a
    line above the others. With `runtime`, beside it the runtime distribution of each group (see
    _draw_runtime). With `log_f` (final best fitness of function tasks, all <= 0), it draws
    f = -fitness instead, clipped at F_FLOOR, on a logarithmic axis (the quartiles of f are those
    of the fitness, negated)."""
    if log_f:
        values = {name: [None if v is None else float(_f(v)) for v in vs]
                  for name, vs in values.items()}  # fmt: skip
    width, height = COMPARE_SIZE
    figure = new_figure((width * (1 + runtime), height))
    ax = figure.add_subplot(1, 1 + runtime, 1)
    finite = [v for vs in values.values() for v in vs if v is not None]
    low, high = (min(finite), max(finite)) if finite else (0.0, 1.0)
    never = high + 0.1 * max(high - low, abs(high), 1.0)  # where the runs that did not reach sit
    jitter = np.random.default_rng(0)
    boxes = []
    for k, vs in enumerate(values.values(), start=1):
        sample = np.array([math.inf if v is None else v for v in vs], dtype=float)
        median, q25, q75 = np.minimum(significance.median_iqr(sample), never)
        drawn = np.minimum(sample, never)
        boxes.append({"med": median, "q1": q25, "q3": q75, "whislo": drawn.min(),
                      "whishi": drawn.max(), "fliers": []})  # fmt: skip
        ax.scatter(k + jitter.uniform(-0.15, 0.15, drawn.size), drawn, s=16, color="tab:blue",
                   alpha=0.7, zorder=3)  # fmt: skip
    ax.bxp(boxes, widths=0.5)
    if any(v is None for vs in values.values() for v in vs):
        ax.axhline(never, color="tab:red", lw=0.8, ls=":")
        ax.text(0.5, never, "not reached", color="tab:red", va="bottom", fontsize="small")
    names = [
        f"{name}\n{sum(v is not None for v in vs)}/{len(vs)} reached" if runtime else name
        for name, vs in values.items()
    ]
    ax.set_xticks(range(1, len(names) + 1), names, rotation=20, ha="right",
                  rotation_mode="anchor", fontsize="small")  # fmt: skip
    ax.set_ylabel(label)
    ax.set_title("each run, over its group's quartiles and extremes", fontsize="medium")
    ax.grid(alpha=0.3, axis="y")
    if log_f:
        _log_axis(ax, [[v for vs in values.values() for v in vs if v is not None]])
    if runtime:
        _draw_runtime(figure.add_subplot(1, 2, 2), values)
    return figure


def _draw_runtime(ax, values):
    """The runtime distribution of each group (significance.runtime_ecdf): the fraction of all
    its runs that had reached the threshold against evaluations (a logarithmic axis when they
    span more than a factor of 10), drawn up to the largest count."""
    curves = {name: significance.runtime_ecdf(vs) for name, vs in values.items()}
    reached = np.concatenate([x for x, _ in curves.values()])
    styles = ("-", "--", "-.", ":")
    for k, (name, (x, y)) in enumerate(curves.items()):
        if x.size:
            ax.step(np.r_[x[0], x, reached.max()], np.r_[0, y, y[-1]], where="post", lw=1.5,
                    ls=styles[k % len(styles)], label=name)  # fmt: skip
    if reached.size:
        ax.legend(fontsize="small")
        if reached.max() > 10 * max(reached.min(), 1):
            ax.set_xscale("log")
    else:
        ax.text(0.5, 0.5, "no run reached the threshold", ha="center", transform=ax.transAxes)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("evaluations")
    ax.set_ylabel("fraction of the runs that reached the threshold")
    ax.set_title("runtime distribution (the gap below 1: runs that never reached it)",
                 fontsize="medium")  # fmt: skip
    ax.grid(alpha=0.3)


def _value(v):
    return f"{v:g}" if isinstance(v, float) else str(v)
