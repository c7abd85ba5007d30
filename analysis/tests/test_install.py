"""The package installed under another name (evowalk_analysis, as `cmake --install` copies it),
and how it finds the evowalk binary: its install record, then PATH."""

import os
import shutil
import sys

import pytest
from PIL import Image

from conftest import REPOSITORY, run_process

NAME = "evowalk_analysis"
SYSTEM_PYTHON = "/usr/bin/python3"
SEARCH_PATH = "/usr/bin:/bin"  # what PATH holds in these tests, besides a bin/ made for one


@pytest.fixture
def site(tmp_path):
    """A directory holding a copy of the package named evowalk_analysis, outside any checkout."""
    site = tmp_path / "site"
    ignore = shutil.ignore_patterns("tests", "__pycache__", "_installed.py")
    shutil.copytree(REPOSITORY / "analysis", site / NAME, ignore=ignore)
    return site


def in_site(site, *args, path=SEARCH_PATH):
    """Runs `args` in `site`, with $EVOWALK and $PYTHONPATH unset and PATH `path`."""
    env = {k: v for k, v in os.environ.items() if k not in ("EVOWALK", "PYTHONPATH")}
    return run_process(args, cwd=site, env={**env, "PATH": path})


def installed(site, *args, python=(sys.executable,), path=SEARCH_PATH):
    """`python3 -m evowalk_analysis ARGS` from `site` (see in_site)."""
    return in_site(site, *python, "-m", NAME, *args, path=path)


def record_install(site, evowalk):
    """The record `cmake --install` writes into the installed package."""
    (site / NAME / "_installed.py").write_text(f'EVOWALK = "{evowalk}"\n')


def test_the_installed_package_runs_under_its_own_name(site, small_run, tmp_path):
    assert in_site(site, sys.executable, "-c", "import analysis").returncode != 0
    # An interpreter without the packages (-S hides them) hands over under the installed name.
    help = installed(site, "--help", python=(SYSTEM_PYTHON, "-S"))
    assert help.returncode == 0, help.stderr
    assert help.stdout.startswith(f"usage: python3 -m {NAME} ")
    out = tmp_path / "run.png"
    plotted = installed(site, "plot", small_run, "-o", out, "--dpi", 10)
    assert plotted.returncode == 0, plotted.stderr
    assert Image.open(out).size == (120, 160)
    load = f"from {NAME} import load_run; print(load_run({str(small_run)!r}).status)"
    loaded = in_site(site, sys.executable, "-c", load)
    assert loaded.stdout == "complete\n", loaded.stderr


def animate(site, small_run, out, **kwargs):
    return installed(site, "animate", small_run, "-o", out, "--every", 600, "--dpi", 10, **kwargs)


def test_the_installed_package_finds_evowalk_through_its_install_record(
    site, small_run, evowalk, tmp_path
):
    assert shutil.which("evowalk", path=SEARCH_PATH) is None
    record_install(site, evowalk)
    done = animate(site, small_run, tmp_path / "walker.gif")
    assert done.returncode == 0, done.stderr
    assert Image.open(tmp_path / "walker.gif").n_frames > 1
    assert Image.open(tmp_path / "walker.gif").n_frames > 1


def test_evowalk_on_path_is_found_after_a_stale_install_record(site, small_run, evowalk, tmp_path):
    bin = tmp_path / "bin"
    bin.mkdir()
    (bin / "evowalk").symlink_to(evowalk)
    record_install(site, tmp_path / "moved" / "evowalk")  # a stale record is passed over
    done = animate(site, small_run, tmp_path / "walker.gif", path=f"{bin}:{SEARCH_PATH}")
    assert done.returncode == 0, done.stderr
    assert Image.open(tmp_path / "walker.gif").n_frames > 1


def test_without_any_evowalk_the_error_lists_what_was_tried(site, small_run, tmp_path):
    done = animate(site, small_run, tmp_path / "walker.gif")
    assert done.returncode == 2
    assert done.stderr == (
        f"{NAME}: no evowalk binary found (no --evowalk, $EVOWALK unset, no binary recorded at "
        "install, no evowalk on PATH); build it (cmake --workflow --preset release), install it "
        "(cmake --install) or put it on PATH, or name it with --evowalk PATH or $EVOWALK\n"
    )
    assert not (tmp_path / "walker.gif").exists()
