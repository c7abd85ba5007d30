"""One self-contained HTML page about a run or a sweep: key figures, every plot, the animation."""

import base64
import html
import math

from .dependencies import missing_modules

try:
    import numpy as np
except ImportError as error:
    raise missing_modules(__name__, error) from None

from . import plot, sensors, stats
from .load import cell_text
from .sweep import cost, table

BEST_X_SHOWN = 12  # a function task's best x: its first coordinates in the key figures

STYLE = """
body { font-family: sans-serif; max-width: 1250px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
td, th { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; font-size: 0.9em; }
th { background: #eee; }
img { max-width: 100%; display: block; margin: 1em 0; }
pre { background: #f6f6f6; padding: 1em; overflow-x: auto; }
.note { background: #fff4d6; border: 1px solid #d9b44a; padding: 0.6em 0.9em; }
"""


def run_report(run, animation_gif=None, dpi=plot.DPI, animation_note=None, sensed=None):
    """The page of a run: key figures, the fitness (for a function task: f = -fitness) and
    diversity plots, the step size of each CMA-ES island if any, the coverage and QD-score of
    the MAP-Elites islands and each one's final archive if any, the gait-metric plots (the
    walker's only), and the animation of the best walker (GIF data) if given, or else
    `animation_note` (why there is none, and how to get it) if given; then what the best walker
    sensed in that replay (`sensed`, sensors.Sensors), if given."""
    stats.require_generations(run)
    sections = [
        "<h2>Key figures</h2>",
        _table(run_figures(run)),
        "<h2>Function value f = -fitness</h2>" if run.is_function else "<h2>Fitness</h2>",
        _image("fitness", "png", plot.png_bytes(plot.fitness_figure(run), dpi)),
        "<h2>Diversity</h2>",
        _image("diversity", "png", plot.png_bytes(plot.diversity_figure(run), dpi)),
    ]
    if run.cmaes_islands:
        sections += [
            "<h2>CMA-ES step size</h2>",
            _image("sigma", "png", plot.png_bytes(plot.sigma_figure(run), dpi)),
        ]
    if run.map_elites_islands:
        sections += [
            "<h2>MAP-Elites coverage and QD-score</h2>",
            _image("qd", "png", plot.png_bytes(plot.qd_figure(run), dpi)),
            "<h2>MAP-Elites archives after the last generation</h2>",
        ]
        for i in run.map_elites_islands:
            figure = plot.archive_figure(run, i)
            sections.append(_image(f"archive{i}", "png", plot.png_bytes(figure, dpi)))
    if not run.is_function:
        sections += [
            "<h2>Gait of the best individual of each generation</h2>",
            _image("metrics", "png", plot.png_bytes(plot.metrics_figure(run), dpi)),
        ]
    heading = "<h2>Animation</h2>" if run.is_function else "<h2>The best walker</h2>"
    if animation_gif is not None:
        sections += [heading, _image("animation", "gif", animation_gif)]
    elif animation_note is not None:
        sections += [heading, _note("animation-note", animation_note)]
    if sensed is not None:
        title = f"the best walker's sensors ({sensed.controller} controller)"
        figure = sensors.sensors_figure(sensed, title)
        sections += ["<h2>What the best walker sensed</h2>",
                     _image("sensors", "png", plot.png_bytes(figure, dpi))]  # fmt: skip
    sections += ["<h2>Job</h2>", f"<pre>{html.escape(run.job_text)}</pre>"]
    return _page(f"evowalk run {run.name}", sections)


def function_note(run):
    """The one-line note in place of the animation for a function task."""
    return (f"no animation: the task is the function {run.task}, which has no walker to "
            "animate")  # fmt: skip


def run_figures(run):
    """The run's key figures as (label, value) rows."""
    best = stats.best_location(run)
    where = (best.generation, best.island, best.index)
    termination = int(run.metrics["termination"].values[where])
    reached = stats.evaluations_to_threshold(run)
    wall = run.generation["wall_seconds"].values.sum()
    evaluating = run.generation["evaluation_seconds"].values.sum()
    provenance = run.provenance
    at = f"(generation {best.generation}, island {best.island}, individual {best.index})"
    if run.is_function:
        x = run.genome.values[where]
        genome = ", ".join(f"{v:.6g}" for v in x[:BEST_X_SHOWN])
        if len(x) > BEST_X_SHOWN:
            genome += f", ... (the first {BEST_X_SHOWN}; all in population/genome)"
        best_rows = [
            ("best fitness", f"{best.fitness:.6g} {at}"),
            ("best: f = -fitness", f"{-best.fitness:.6g}"),
            (f"best: x ({len(run.gene_names)} variables)", genome),
        ]
    else:
        best_rows = [
            ("best fitness", f"{best.fitness:.6f} {at}"),
            ("best: distance, speed, time", f"{run.metrics['distance'].values[where]:.2f} m, "
                                            f"{run.metrics['speed'].values[where]:.3f} m/s, "
                                            f"{run.metrics['sim_time'].values[where]:.1f} s"),
            ("best: episode ended by", _name(run.termination_names, termination)),
        ]  # fmt: skip
    return [
        ("log", str(run.path)),
        ("status", _status(run)),
        ("task", f"the function {run.task}: fitness = -f(x)" if run.is_function else "walker"),
        ("algorithm", _algorithms(run)),
        ("generations", _generations(run)),
        ("islands x individuals", f"{run.islands} x {run.population}, {len(run.gene_names)} genes"),
        ("evaluations", _evaluations(run)),
        *best_rows,
        *_sigma_rows(run),
        *_map_elites_rows(run),
        (f"fitness threshold {run.fitness_threshold:g}",
         "not reached" if reached is None else f"reached after {reached} evaluations"),
        ("migrations", str(len(run.migrations))),
        ("wall time", f"{wall:.1f} s, {_share(wall - evaluating, wall)} outside evaluation"),
        ("seed", str(run.seed)),
        ("hosts, ranks, threads", f"{', '.join(provenance.get('hosts', []))}; "
                                  f"{provenance.get('ranks', '?')} ranks; "
                                  f"{provenance.get('threads', '?')} threads"),
        ("started", str(provenance.get("start_time", ""))),
        ("command", str(provenance.get("command_line", ""))),
        ("evowalk", f"{run.evowalk_version} ({run.git_commit})"),
    ]  # fmt: skip


def _algorithms(run):
    """ "ga on every island", or each island's: "island 0 cmaes, island 1 ga"; "cmaes
    (separable)" for sep-CMA."""
    separable = run.job.get("cmaes", {}).get("separable", False)
    names = [f"{n} (separable)" if n == "cmaes" and separable else n for n in run.algorithms]
    if not run.mixed_algorithms:
        return f"{names[0]} on every island" if run.islands > 1 else names[0]
    return ", ".join(f"island {i} {name}" for i, name in enumerate(names))


def _sigma_rows(run):
    """The last step size of each CMA-ES island."""
    rows = []
    for i in run.cmaes_islands:
        sigma = run.cmaes_sigma(i).values
        where = f"island {i} " if run.islands > 1 else ""
        rows.append((f"CMA-ES {where}sigma, last generation", f"{sigma[-1]:.4g} after the last "
                     f"update (from sigma0 = {run.job['cmaes']['sigma0']:.4g}; a fraction of "
                     "each gene's range)"))  # fmt: skip
        restarts = int(run.job["cmaes"].get("restarts", 0))
        if restarts:
            state = run.cmaes_state(i)
            lam = int(run.job["ga"]["population"]) * 2 ** int(state.restart[-1])
            rows.append((f"CMA-ES {where}IPOP restarts", f"{state.restart[-1]} of at most "
                         f"{restarts} (the last search samples lambda = {lam} per update)"))  # fmt: skip
    return rows


def _map_elites_rows(run):
    """The descriptors of the MAP-Elites archives, and each island's final coverage, QD-score
    and best cell."""
    if not run.map_elites_islands:
        return []
    grid = run.map_elites_grid
    descriptors = ", ".join(f"{name} [{low:g}, {high:g}] in {bins} cells"
                            for name, bins, low, high in zip(grid.names, grid.bins, grid.lower,
                                                             grid.upper))  # fmt: skip
    rows = [("MAP-Elites descriptors", f"{descriptors}: {grid.cells} cells; QD-score offset "
                                       f"{grid.qd_offset:g}")]  # fmt: skip
    for i in run.map_elites_islands:
        archive = run.map_elites_archive_after(i, run.generations - 1)
        filled = int(archive.filled[-1].sum())
        best = archive.best(0)
        where = f"island {i} " if run.islands > 1 else ""
        value = (f"{filled} of {grid.cells} cells filled ({100 * filled / grid.cells:.1f}%), "
                 f"QD-score {archive.qd_score[-1]:.6g}")  # fmt: skip
        if best is not None:
            value += (f"; best cell {cell_text(best.cell)}: fitness "
                      f"{best.fitness:.6g} (generation {best.generation}, individual "
                      f"{best.index})")  # fmt: skip
        rows.append((f"MAP-Elites {where}archive, last generation", value))
    return rows


def _status(run):
    """The status, and for a running log whether a process is writing it."""
    if run.status != "running":
        return run.status
    if run.writer is None:
        return ("running, but no evowalk process is writing it: the run was interrupted; running "
                "the same evowalk command resumes it")  # fmt: skip
    return f"running (written by {run.writer})"


def sweep_report(sweep, dpi=plot.DPI):
    """The page of a sweep: key figures, the heatmaps, every point's curve and the points table."""
    header, rows = table(sweep)
    sections = [
        "<h2>Key figures</h2>",
        _table(sweep_figures(sweep)),
        "<h2>Heatmaps</h2>",
        _image("heatmaps", "png", plot.png_bytes(plot.sweep_figure(sweep), dpi)),
        "<h2>Best fitness against evaluations</h2>",
        _image("curves", "png", plot.png_bytes(plot.sweep_curves_figure(sweep), dpi)),
        "<h2>Points</h2>",
        _table([[_cell(v) for v in row] for row in rows], header),
        "<h2>Job</h2>",
        f"<pre>{html.escape(sweep.job_text)}</pre>",
    ]
    if sweep.overrides:
        assignments = html.escape("\n".join(sweep.overrides))
        sections += [
            "<p>with these overrides (evowalk run --set) applied to it:</p>",
            f'<pre id="overrides">{assignments}</pre>',
        ]
    return _page(f"evowalk sweep {sweep.name}", sections)


def sweep_figures(sweep):
    """The sweep's key figures as (label, value) rows."""
    statuses = {}
    for point in sweep.points:
        statuses[point.status] = statuses.get(point.status, 0) + 1
    rows = [
        ("directory", str(sweep.path)),
        ("points", f"{len(sweep.points)}: "
                   + ", ".join(f"{n} {status}" for status, n in statuses.items())),
        ("repeats", str(sweep.repeats)),
        ("--set overrides", ", ".join(sweep.overrides) or "none"),
    ]  # fmt: skip
    rows += [(key, ", ".join(_cell(v) for v in sweep.values(key))) for key in sweep.keys]
    scored = [p for p in sweep.points if p.final_best is not None]
    if scored:
        best = max(scored, key=lambda p: p.final_best)
        where = ", ".join(f"{k} = {_cell(v)}" for k, v in best.parameters.items())
        value = f"{best.final_best:.6g}" if sweep.is_function else f"{best.final_best:.6f}"
        rows.append(("best point", f"{value} ({where}, repeat {best.repeat})"))
    evaluations = [p.evaluations for p in sweep.points if p.evaluations is not None]
    wall = [p.wall_seconds for p in sweep.points if p.wall_seconds is not None]
    rows.append(("evaluations", str(int(np.sum(evaluations)))))
    cost_text = cost(sweep)
    if cost_text is not None:
        rows.append(("cost per run", cost_text))
    # Points run side by side overlap in time: their sum is not the sweep's elapsed time, which
    # nothing records.
    rows.append(("point time, summed over points", f"{np.sum(wall):.1f} s over {len(wall)} "
                 "points (not the sweep's elapsed time, which is not recorded)"))  # fmt: skip
    return rows


# run.generations' maximum, its default where a budget is set.
MAX_GENERATIONS = 10_000_000


def _generations(run):
    """The complete generations, and the most the run may have unless its budget decides."""
    if run.evaluation_budget is not None and run.max_generations >= MAX_GENERATIONS:
        return f"{run.generations}"
    return f"{run.generations} of at most {run.max_generations}"


def _evaluations(run):
    """The evaluations spent, and the budget where the run has one."""
    spent = run.evaluations_spent
    if run.evaluation_budget is None:
        return f"{spent}"
    left = run.evaluation_budget - spent
    return (f"{spent} of a budget of {run.evaluation_budget} ("
            + (f"{left} left)" if left > 0 else "spent; its last generation is evaluated whole)"))


def _share(part, whole):
    return f"{100 * part / whole:.2f}%" if whole > 0 else "0%"


def _name(names, code):
    return names[code] if 0 <= code < len(names) else str(code)


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def _note(name, text):
    return f'<p class="note" id="{name}">{html.escape(text)}</p>'


def _image(name, kind, data):
    encoded = base64.b64encode(data).decode("ascii")
    return f'<img id="{name}" alt="{name}" src="data:image/{kind};base64,{encoded}">'


def _table(rows, header=None):
    lines = ["<table>"]
    if header is not None:
        lines.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
    for row in rows:
        cells = "".join(f"<td>{html.escape(str(v))}</td>" for v in row)
        lines.append(f"<tr>{cells}</tr>")
    lines.append("</table>")
    return "\n".join(lines)


def _page(title, sections):
    body = "\n".join(sections)
    return (
        f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
        f"<h1>{html.escape(title)}</h1>\n{body}\n</body>\n</html>\n"
    )
