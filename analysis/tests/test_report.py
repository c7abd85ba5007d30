"""`report` writes one self-contained page that embeds every plot and the animation."""

import base64
import html
import io
import re

import numpy as np
import pytest
from PIL import Image

from analysis import load_run

IMAGE = re.compile(r'<img id="(\w+)" alt="\w+" src="data:image/(png|gif);base64,([A-Za-z0-9+/=]+)"')


def embedded(page):
    """{id: (kind, decoded image)} of every image embedded in the page."""
    images = {}
    for name, kind, data in IMAGE.findall(page):
        image = Image.open(io.BytesIO(base64.b64decode(data)))
        assert image.format.lower() == kind
        images[name] = (kind, image)
    return images


def test_run_report_embeds_every_plot_and_the_animation(cli, small_run, tmp_path):
    out = tmp_path / "report.html"
    result = cli("report", small_run, "-o", out, "--every", 240, "--dpi", 40)
    assert result.code == 0, result.err
    page = out.read_text()
    images = embedded(page)
    assert {name: kind for name, (kind, _) in images.items()} == {
        "fitness": "png", "diversity": "png", "metrics": "png", "animation": "gif",
        "sensors": "png"}  # fmt: skip
    assert page.count("data:image/") == len(images)
    assert images["animation"][1].n_frames > 1
    assert "src=\"http" not in page and "<script" not in page  # nothing fetched from elsewhere
    run = load_run(small_run)
    assert f"{np.nanmax(run.fitness.values):.6f}" in page
    assert "<td>status</td><td>complete</td>" in page


def test_a_closed_loop_report_shows_what_the_best_walker_sensed(cli, evowalk, tmp_path):
    from conftest import QUICKSTART, run_evowalk, settings

    run_evowalk(evowalk, "run", QUICKSTART, "--out", tmp_path, "--quiet",
                "--set", "run.name=cpg", "--set", "run.generations=2",
                "--set", 'controller.kind="cpg"', *settings(sim__max_time=2))  # fmt: skip
    out = tmp_path / "report.html"
    result = cli("report", tmp_path / "cpg" / "run.h5", "-o", out, "--every", 60, "--dpi", 30)
    assert result.code == 0, result.err
    page = out.read_text()
    images = embedded(page)
    assert {"animation", "sensors"} <= set(images)
    assert "<h2>What the best walker sensed</h2>" in page
    # One panel per group of sensors, 8 of them, each PANEL_HEIGHT inches high.
    from analysis.sensors import PANEL_HEIGHT, PANELS

    assert images["sensors"][1].size[1] == pytest.approx(30 * PANEL_HEIGHT * len(PANELS), rel=0.05)


def test_run_report_without_animation(cli, small_run, tmp_path):
    out = tmp_path / "report.html"
    result = cli("report", small_run, "-o", out, "--no-animation", "--dpi", 40)
    assert result.code == 0, result.err
    assert set(embedded(out.read_text())) == {"fitness", "diversity", "metrics"}


@pytest.mark.parametrize("binary, why", [
    ("missing", "{binary}: no evowalk binary there (--evowalk: no such file); build it"),
    ("/bin/false", "{run}: evowalk evaluate failed (exit 1): "),
], ids=["no binary", "replay fails"])  # fmt: skip
def test_run_report_without_animation_says_why(cli, small_run, tmp_path, binary, why):
    binary = tmp_path / binary if binary == "missing" else binary
    out = tmp_path / "report.html"
    result = cli("report", small_run, "-o", out, "--evowalk", binary, "--dpi", 10)
    assert result.code == 0, result.err
    assert result.out == f"wrote {out}\n"
    why = why.format(binary=binary, run=small_run)
    assert result.err.startswith(f"analysis: note: the report has no animation of the best "
                                 f"walker: {why}")  # fmt: skip
    assert result.err.endswith(
        f"Once evowalk can replay the log, run `python3 -m analysis report {small_run}` again (or "
        f"`python3 -m analysis animate {small_run} --best` for the animation alone)\n"
    )
    page = out.read_text()
    assert set(embedded(page)) == {"fitness", "diversity", "metrics"}
    note = result.err.removeprefix("analysis: note: ").rstrip("\n")
    assert f'<p class="note" id="animation-note">{html.escape(note)}</p>' in page


def test_a_function_task_report_has_no_gait_and_no_animation_but_a_note(cli, cmaes_run, tmp_path):
    out = tmp_path / "report.html"
    # A binary that fails: the report must not even try to replay a function task.
    result = cli("report", cmaes_run, "-o", out, "--evowalk", "/bin/false", "--dpi", 30)
    assert result.code == 0, result.err
    assert result.err == ""  # nothing went wrong: the note is in the page only
    page = out.read_text()
    assert set(embedded(page)) == {"fitness", "diversity", "sigma"}
    note = "no animation: the task is the function sphere (6-D), which has no walker to animate"
    assert f'<p class="note" id="animation-note">{note}</p>' in page
    run = load_run(cmaes_run)
    best = np.nanmax(run.fitness.values)
    assert f"<td>best: f = -fitness</td><td>{-best:.6g}</td>" in page
    assert "<td>task</td><td>the function sphere (6-D): fitness = -f(x)</td>" in page
    assert "<td>algorithm</td><td>cmaes</td>" in page
    sigma = run.cmaes_sigma(0).values
    assert (f"{sigma[-1]:.4g} after the last update (from sigma0 = "
            f"{run.job['cmaes']['sigma0']:.4g};") in page  # fmt: skip
    assert "distance, speed" not in page and "episode ended by" not in page
    # --no-animation: not even the note.
    result = cli("report", cmaes_run, "-o", out, "--no-animation", "--dpi", 30)
    assert result.code == 0, result.err
    assert "animation-note" not in out.read_text()


def test_a_function_task_without_cmaes_has_no_sigma_plot(cli, ga_function_run, tmp_path):
    out = tmp_path / "report.html"
    result = cli("report", ga_function_run, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    page = out.read_text()
    assert set(embedded(page)) == {"fitness", "diversity"}
    assert "<td>algorithm</td><td>ga on every island</td>" in page


def test_a_walker_report_with_a_cmaes_island_adds_the_sigma_plot(cli, mixed_run, tmp_path):
    out = tmp_path / "report.html"
    result = cli("report", mixed_run, "-o", out, "--every", 120, "--dpi", 30)
    assert result.code == 0, result.err
    page = out.read_text()
    images = embedded(page)
    assert {name: kind for name, (kind, _) in images.items()} == {
        "fitness": "png", "diversity": "png", "sigma": "png", "metrics": "png",
        "animation": "gif", "sensors": "png"}  # fmt: skip
    assert images["animation"][1].n_frames > 1
    assert ("<td>algorithm</td><td>island 0 cmaes, island 1 ga, island 2 random_search</td>"
            in page)  # fmt: skip
    assert "<td>CMA-ES island 0 sigma, last generation</td>" in page


def test_a_run_with_a_budget_reports_it_and_what_it_spent(cli, budget_run, tmp_path):
    from conftest import BUDGET

    run = load_run(budget_run)
    assert run.evaluation_budget == BUDGET and run.schema_version == 4
    assert run.budget_rule.startswith("whole generations: ")
    spent = run.evaluations_spent
    assert spent >= BUDGET > spent - int(run.generation["evaluations"].values[-1])
    out = tmp_path / "report.html"
    assert cli("report", budget_run, "-o", out, "--dpi", 20).code == 0
    page = out.read_text()
    assert (f"<td>evaluations</td><td>{spent} of a budget of {BUDGET} (spent; its last "
            "generation is evaluated whole)</td>") in page  # fmt: skip
    # FUNCTION_JOB states run.generations = 40, which stays a limit beside the budget.
    assert f"<td>generations</td><td>{run.generations} of at most 40</td>" in page
