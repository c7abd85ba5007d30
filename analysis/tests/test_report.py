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
        "fitness": "png", "diversity": "png", "metrics": "png", "animation": "gif"}
    assert page.count("data:image/") == len(images)
    assert images["animation"][1].n_frames > 1
    assert "src=\"http" not in page and "<script" not in page  # nothing fetched from elsewhere
    run = load_run(small_run)
    assert f"{np.nanmax(run.fitness.values):.6f}" in page
    assert "<td>status</td><td>complete</td>" in page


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
