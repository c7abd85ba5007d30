"""The command line: python3 -m analysis {plot, archive, sweep, animate, sensors, watch, report,
compare} ..."""

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from . import adaptation, animate, archive, compare, plot, report, sensors, stats, watch
from .errors import AnalysisError
from .load import load_run
from .sweep import load_sweep, write_cell_csv, write_csv

# The package's own name: analysis in a checkout, evowalk_analysis once installed.
PROG = __package__
COMMAND = f"python3 -m {PROG}"


def main(argv=None):
    """Runs one command; returns the exit code (0 success, 1 failure, 2 bad input)."""
    args = _parser().parse_args(argv)
    try:
        args.command(args)
    except AnalysisError as error:
        print(f"{PROG}: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        return 130
    return 0


def _output(path):
    """The output path, refused before any work if its directory does not exist."""
    path = Path(path)
    if not path.parent.is_dir():
        raise AnalysisError(f"{path}: cannot write there, no directory {path.parent}")
    return path


def _plot(args):
    run = load_run(args.run)
    stats.require_generations(run)
    out = _output(args.output or run.path.with_suffix(".png"))
    plot.save(plot.run_figure(run), out, args.dpi)
    print(f"wrote {out}")


def _archive(args):
    run = load_run(args.run)
    island = archive.island_of(run, args.island)
    generation = stats.checked_generation(run, args.generation)
    if args.text:
        print("\n".join(archive.table(run, island, generation, COMMAND)))
        return
    name = f"{run.path.stem}_archive_island{island}.png"
    out = _output(args.output or run.path.with_name(name))
    plot.save(plot.archive_figure(run, island, generation), out, args.dpi)
    print(f"wrote {out}")


def _sweep(args):
    sweep = load_sweep(args.sweep, args.target)
    out = _output(args.output or sweep.path / "sweep.png")
    tables = [
        (_output(args.csv or sweep.path / "sweep.csv"), write_csv),
        (_output(args.cells or sweep.path / "sweep_cells.csv"), write_cell_csv),
    ]
    plot.save(plot.sweep_figure(sweep, args.x, args.y), out, args.dpi)
    for path, write in tables:
        try:
            write(sweep, path)
        except OSError as error:
            raise AnalysisError(f"{path}: cannot write the table ({error.strerror})") from None
    print("\n".join(f"wrote {path}" for path in [out, *(path for path, _ in tables)]))


def _animate(args):
    if adaptation.is_adaptation_log(args.run):
        a = adaptation.load_adaptation(args.run)
        out = _output(args.output or a.path.with_name(f"{a.path.stem}_before_after.gif"))
        evowalk = animate.find_evowalk(args.evowalk)
        frames = animate.animate_adaptation(a, out, evowalk, args.fps, args.every, args.dpi)
        print(f"wrote {out} ({frames} frames: before and after, side by side)")
        return
    run = load_run(args.run)
    if run.is_function:
        raise AnalysisError(f"{run.path}: the task is the function {run.task}: there is no walker "
                            "to animate")  # fmt: skip
    where = _individual(run, args)
    name = f"walker_g{where.generation}_i{where.island}_p{where.index}.gif"
    out = _output(args.output or run.path.parent / name)
    animate.check_output(out)
    evowalk = animate.find_evowalk(args.evowalk)
    frames = animate.animate(run, where, out, evowalk, args.fps, args.every, args.dpi)
    print(f"wrote {out} ({frames} frames)")


def _adaptation(args):
    a = adaptation.load_adaptation(args.adaptation)
    out = _output(args.output or a.path.with_suffix(".png"))
    figure = plot.new_figure((13, 5))
    plot.save(adaptation.adaptation_figure(a, figure), out, args.dpi)
    print(f"wrote {out}")


def _sensors(args):
    recorded = sensors.load_sensors(args.trajectory)
    out = _output(args.output or recorded.path.with_name(f"{recorded.path.stem}_sensors.png"))
    plot.save(sensors.sensors_figure(recorded), out, args.dpi)
    print(f"wrote {out}")


def _individual(run, args):
    """The individual named by --index (with --generation, --island), or the elite of --cell in
    the archive of --island (default: the first MAP-Elites island) after --generation (default:
    the last), else the best."""
    if args.cell is not None:
        island = archive.island_of(run, args.island)
        return archive.cell_location(run, island, args.cell, args.generation)
    if args.index is not None:
        generation = run.generations - 1 if args.generation is None else args.generation
        return stats.location(run, generation, args.island or 0, args.index)
    return stats.best_location(run, args.generation, args.island)


def _watch(args):
    # Beside the log by default, whose directory exists if the log does.
    out = _output(args.output) if args.output else Path(args.run).with_suffix(".png")
    watch.watch(
        args.run, out, args.text, args.interval, args.timeout, args.dpi,
        echo=lambda line: print(line, flush=True),
    )  # fmt: skip


def _report(args):
    target = Path(args.target)
    if target.is_dir():
        sweep = load_sweep(target)
        out = _output(args.output or target / "report.html")
        page = report.sweep_report(sweep, dpi=args.dpi)
    else:
        run = load_run(target)
        stats.require_generations(run)
        out = _output(args.output or run.path.with_name("report.html"))
        if args.no_animation:
            gif, sensed, note = None, None, None
        elif run.is_function:
            # Nothing to replay: a note in the page (not on stderr: nothing went wrong).
            gif, sensed, note = None, None, report.function_note(run)
        else:
            gif, sensed, note = _best_gif(run, args)
            if note:
                print(f"{PROG}: note: {note}", file=sys.stderr)
        page = report.run_report(run, gif, args.dpi, animation_note=note, sensed=sensed)
    try:
        Path(out).write_text(page)
    except OSError as error:
        raise AnalysisError(f"{out}: cannot write the report ({error.strerror})") from None
    print(f"wrote {out}")


def _sensors_of(trajectory):
    """The sensors of a trajectory, or None if it has none (recorded by an evowalk before them)."""
    try:
        return sensors.load_sensors(trajectory)
    except AnalysisError:
        return None


def _best_gif(run, args):
    """The animation of the run's best individual as GIF data, the sensors of that replay, and
    None; or, if it cannot be made (no evowalk binary, a failed replay), None, None and a note
    saying why and how to get it."""
    try:
        evowalk = animate.find_evowalk(args.evowalk)
        with tempfile.TemporaryDirectory(prefix="evowalk-report-") as scratch:
            gif = Path(scratch) / "best.gif"
            trajectory = Path(scratch) / "best.h5"
            animate.animate(run, stats.best_location(run), gif, evowalk, args.fps, args.every,
                            keep=trajectory)  # fmt: skip
            return gif.read_bytes(), _sensors_of(trajectory), None
    except AnalysisError as error:
        note = (
            f"the report has no animation of the best walker: {error}. Once evowalk can replay "
            f"the log, run `{COMMAND} report {args.target}` again (or `{COMMAND} animate "
            f"{args.target} --best` for the animation alone)"
        )
        return None, None, note


def _compare(args):
    runtime = args.metric == "evaluations_to_threshold"
    if args.threshold is not None and not runtime:
        raise AnalysisError("--threshold applies to --metric evaluations_to_threshold only")
    out = _output(args.output or "compare.png")
    groups, notes = compare.gather(args.targets, args.label)
    for note in notes:
        print(f"{PROG}: note: {note}", file=sys.stderr)
    threshold = compare.threshold(groups, args.threshold) if runtime else None
    on_grid = args.metric in compare.GRID_METRICS
    if args.grid is not None and not on_grid:
        raise AnalysisError("--grid applies to --metric coverage and qd_score only")
    if args.qd_offset is not None and args.metric != "qd_score":
        raise AnalysisError("--qd-offset applies to --metric qd_score only")
    grid = compare.grid_of(groups, args.grid) if on_grid else None
    if args.qd_offset is not None:
        grid = dataclasses.replace(grid, qd_offset=args.qd_offset)
    values = {name: compare.metric_values(runs, args.metric, threshold, grid)
              for name, runs in groups.items()}  # fmt: skip
    lines = compare.table(values, args.metric, threshold, grid)
    labels = {"coverage": "coverage (fraction of the cells)", "qd_score": "QD-score"}
    label = labels.get(args.metric, "final best fitness")
    if runtime:
        label = f"evaluations to fitness {threshold:g}"
    # Function tasks' final best fitness is -f <= 0, over orders of magnitude: f on a log axis.
    log_f = args.metric == "final_best" and all(
        run.is_function for runs in groups.values() for run in runs
    )
    if log_f:
        label = f"final best f = -fitness (log; clipped at {plot.F_FLOOR:g})"
    plot.save(plot.compare_figure(values, label, runtime, log_f), out, args.dpi)
    print("\n".join(lines))
    print(f"wrote {out}")


def _positive(kind):
    """An argparse type: a positive int or float."""

    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not value > 0:
            what = "integer" if kind is int else "number"
            raise argparse.ArgumentTypeError(f"expected a positive {what}, got {text!r}")
        return value

    return parse


def _index(text):
    if not text.isdigit():
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return int(text)


def _cell(text):
    """An argparse type: a cell of a MAP-Elites archive, its indices separated by commas."""
    parts = text.split(",")
    if not all(part.strip().isdigit() for part in parts):
        raise argparse.ArgumentTypeError(f"expected cell indices separated by commas (3,4), got "
                                         f"{text!r}")  # fmt: skip
    return tuple(int(part) for part in parts)


def _parser():
    parser = argparse.ArgumentParser(
        prog=COMMAND,
        description="Plots, animations, live views and reports of evowalk runs and sweeps.",
        epilog="Exit codes: 0 success, 1 failure (a failed run, a timeout), 2 bad input.",
    )
    verbs = parser.add_subparsers(required=True, metavar="COMMAND")

    def verb(name, function, summary, target, target_help, nargs=None):
        sub = verbs.add_parser(name, help=summary, description=summary)
        sub.set_defaults(command=function)
        sub.add_argument(target, metavar=target_help, nargs=nargs)
        return sub

    def dpi_option(sub, default=plot.DPI):
        sub.add_argument(
            "--dpi", type=_positive(int), default=default, help=f"resolution (default {default})"
        )

    def animation_options(sub):
        sub.add_argument(
            "--fps", type=_positive(int), default=animate.FPS,
            help=f"frames per second (default {animate.FPS})",
        )  # fmt: skip
        sub.add_argument(
            "--every", type=_positive(int), metavar="N",
            help="simulation steps per frame (default: real time at --fps, faster for an "
            f"episode of more than {animate.MAX_FRAMES} frames)",
        )  # fmt: skip
        sub.add_argument(
            "--evowalk", metavar="PATH",
            help="the evowalk binary (default: $EVOWALK, else the one recorded at install, else "
            "build/release/evowalk of a checkout, else evowalk on PATH)",
        )  # fmt: skip

    summary = "Fitness, diversity and the best individual's gait over the generations."
    sub = verb("plot", _plot, summary, "run", "RUN.h5")
    sub.add_argument("-o", "--output", metavar="FILE", help="image (default: RUN.png)")
    dpi_option(sub)

    summary = (
        "A MAP-Elites island's archive: a heatmap of each cell's fitness, or with --text its "
        "coverage, QD-score and every filled cell."
    )
    sub = verb("archive", _archive, summary, "run", "RUN.h5")
    sub.add_argument(
        "--island", type=_index, metavar="I",
        help="a MAP-Elites island (default: the first)",
    )  # fmt: skip
    sub.add_argument(
        "--generation", type=_index, metavar="G",
        help="the archive after generation G (default: the last)",
    )  # fmt: skip
    sub.add_argument(
        "-o", "--output", metavar="FILE",
        help="image (default: RUN_archive_islandI.png beside the log)",
    )  # fmt: skip
    sub.add_argument(
        "--text", action="store_true",
        help="print the coverage, QD-score, best cell and a row per filled cell, no image",
    )  # fmt: skip
    dpi_option(sub)

    summary = (
        "Heatmaps of a sweep's final best fitness (median over the repeats) and evaluations to "
        "a target fitness (the runtime ECDF's median and the share that reached it), titled with "
        "what the runs cost; its tables of points and of cells as CSV."
    )
    sub = verb("sweep", _sweep, summary, "sweep", "SWEEP_DIR")
    sub.add_argument("-o", "--output", metavar="FILE", help="image (default: SWEEP_DIR/sweep.png)")
    sub.add_argument(
        "--csv", metavar="FILE", help="one row per point (default: SWEEP_DIR/sweep.csv)"
    )
    sub.add_argument(
        "--cells", metavar="FILE",
        help="one row per set of parameters: medians, bootstrap 95%% confidence intervals, "
        "p-values against the best (default: SWEEP_DIR/sweep_cells.csv)",
    )  # fmt: skip
    sub.add_argument(
        "--target", metavar="FITNESS", type=float,
        help="count the evaluations to this fitness (default: each run's run.fitness_threshold)",
    )  # fmt: skip
    sub.add_argument("--x", metavar="KEY", help="swept key along x (default: ga.mutation_rate)")
    sub.add_argument("--y", metavar="KEY", help="swept key along y (default: ga.population)")
    dpi_option(sub)

    summary = (
        "An adaptation (evowalk adapt --out): each trial's fitness on the damaged walker against "
        "the model's prediction, and the map with the trials on it (a 4-descriptor map as a "
        "nested grid)."
    )
    sub = verb("adaptation", _adaptation, summary, "adaptation", "ADAPT.h5")
    sub.add_argument("-o", "--output", metavar="FILE", help="image (default: ADAPT.png)")
    dpi_option(sub)

    summary = (
        "Replay an individual with evowalk and animate the walker in 3D; given an adaptation's "
        "log, the damaged walker before and after adaptation side by side."
    )
    sub = verb("animate", _animate, summary, "run", "RUN.h5|ADAPT.h5")
    which = sub.add_mutually_exclusive_group()
    which.add_argument(
        "--best", action="store_true",
        help="the best individual (the default), within --generation and --island if given",
    )  # fmt: skip
    which.add_argument(
        "--index", type=_index, metavar="K",
        help="individual K of --island (default 0) in --generation (default: the last)",
    )  # fmt: skip
    which.add_argument(
        "--cell", type=_cell, metavar="i,j",
        help="the elite of this cell (an index per descriptor) of the MAP-Elites archive of "
        "--island (default: the first MAP-Elites island) after --generation (default: the last)",
    )  # fmt: skip
    sub.add_argument(
        "--generation", type=_index, metavar="G",
        help="a generation of the log (with --cell: the archive after it)",
    )  # fmt: skip
    sub.add_argument("--island", type=_index, metavar="I", help="an island of the log")
    sub.add_argument(
        "-o", "--output", metavar="FILE.gif|FILE.mp4",
        help="animation (default: walker_gG_iI_pK.gif beside the log); MP4 needs ffmpeg",
    )  # fmt: skip
    animation_options(sub)
    dpi_option(sub, animate.DPI)

    summary = (
        "The sensor traces of a trajectory (evowalk evaluate --trajectory) against time: joint "
        "angles and velocities, foot contacts and forces, gravity and angular velocity in the "
        "body frame, height and phase; as the controller saw them and, where noise or delay "
        "made them differ, as measured."
    )
    sub = verb("sensors", _sensors, summary, "trajectory", "TRAJECTORY.h5")
    sub.add_argument(
        "-o", "--output", metavar="FILE", help="image (default: TRAJECTORY_sensors.png beside it)"
    )
    dpi_option(sub)

    summary = "Follow a run while it is written, until it completes."
    sub = verb("watch", _watch, summary, "run", "RUN.h5")
    sub.add_argument("--text", action="store_true", help="a table row per generation, no plot")
    sub.add_argument(
        "-o", "--output", metavar="FILE", help="image redrawn each generation (default: RUN.png)"
    )
    sub.add_argument(
        "--interval", type=_positive(float), default=1.0, metavar="S",
        help="seconds between looks at the log (default 1)",
    )  # fmt: skip
    sub.add_argument(
        "--timeout", type=_positive(float), metavar="S",
        help="give up (exit code 1) if the run is still running after S seconds",
    )  # fmt: skip
    dpi_option(sub)

    summary = "One self-contained HTML page with every plot and the key figures."
    sub = verb("report", _report, summary, "target", "RUN.h5|SWEEP_DIR")
    sub.add_argument(
        "-o", "--output", metavar="FILE",
        help="the page (default: report.html beside the log, or in SWEEP_DIR)",
    )  # fmt: skip
    sub.add_argument(
        "--no-animation", action="store_true", help="leave out the animation of the best walker"
    )
    animation_options(sub)
    dpi_option(sub)

    summary = (
        "Compare groups of runs: medians, quartiles and bootstrap confidence intervals, and "
        "Mann-Whitney U tests, Holm-corrected, with the A12 effect size of every pair."
    )
    sub = verb("compare", _compare, summary, "targets", "TARGET", nargs="+")
    sub.epilog = (
        "A TARGET is a run log (a group of one run), a directory of run logs (run.h5 at any "
        "depth: one group) or a sweep directory (one group per set of parameters). Groups with "
        "the same name are pooled."
    )
    sub.add_argument(
        "--metric", choices=tuple(compare.METRICS), default="final_best",
        help="what to compare: each run's final best fitness (the default), its evaluations "
        "to the fitness threshold, or the coverage or QD-score its walkers reach on a MAP-Elites "
        "grid (of any algorithm: a GA run's walkers fill the grid too)",
    )  # fmt: skip
    sub.add_argument(
        "--grid", metavar="RUN",
        help="with --metric coverage or qd_score: the run log whose [map_elites] grid to measure "
        "on (default: the first run given with a MAP-Elites island)",
    )  # fmt: skip
    sub.add_argument(
        "--qd-offset", type=float, metavar="F",
        help="with --metric qd_score: the QD-score's offset, at or below the worst fitness, so "
        "that every cell reached adds (default: the grid's map_elites.qd_offset)",
    )  # fmt: skip
    sub.add_argument(
        "--threshold", type=float, metavar="F",
        help="with --metric evaluations_to_threshold: count evaluations to fitness F (default: "
        "the runs' run.fitness_threshold, which must be the same for all)",
    )  # fmt: skip
    sub.add_argument(
        "--label", action="append", default=[], metavar="NAME",
        help="the name of the group of the first TARGET, then of the second... (a sweep's: the "
        "prefix of its cells' names); default: the TARGET as given, or the sweep's name",
    )  # fmt: skip
    sub.add_argument(
        "-o", "--output", metavar="FILE", help="the plot (default: compare.png here)"
    )
    dpi_option(sub)
    return parser
