"""Adaptation logs (`evowalk adapt --out`) made here by the real binary from a real CVT map:
loading, the nested grid, the adaptation figure and the before-and-after animation."""

import json

import h5py
import numpy as np
import pytest

from analysis import adaptation, plot
from analysis.errors import AnalysisError
from conftest import QUICKSTART, png_size, run_evowalk, settings

LEG_DUTIES = ["front_left_duty", "front_right_duty", "hind_left_duty", "hind_right_duty"]


@pytest.fixture(scope="session")
def gait_map(evowalk, tmp_path_factory):
    """CVT-MAP-Elites of 40 cells over the four legs' duty factors, 3 generations of 12 walkers
    of the sine controller, 2 s episodes."""
    out = tmp_path_factory.mktemp("gait_map")
    descriptors = "[" + ",".join(f'"{d}"' for d in LEG_DUTIES) + "]"
    run_evowalk(
        evowalk, "run", QUICKSTART, "--out", out, "--quiet", "--set", "run.name=map",
        "--set", "run.generations=3", "--set", 'algorithm.kind="map_elites"',
        "--set", 'controller.kind="sine"', "--set", f"map_elites.descriptors={descriptors}",
        "--set", "map_elites.cells=40", "--set", "map_elites.cvt_samples=2000",
        *settings(islands__count=1, ga__population=12, sim__max_time=2),
    )  # fmt: skip
    return out / "map" / "run.h5"


def adapt(evowalk, gait_map, out, *args):
    """`evowalk adapt` of the map with --json; the adaptation's log and what it printed."""
    done = run_evowalk(evowalk, "adapt", gait_map, "--out", out, "--json", *args)
    return out, json.loads(done.stdout)


@pytest.fixture(scope="session")
def ite_log(evowalk, gait_map, tmp_path_factory):
    out = tmp_path_factory.mktemp("ite") / "ite.h5"
    return adapt(evowalk, gait_map, out, "--damage", "missing_lower,leg=hind_right", "--trials", "6")


def test_an_adaptation_log_loads_as_the_binary_printed_it(ite_log):
    path, printed = ite_log
    a = adaptation.load_adaptation(path)
    assert a.method == "ite" and a.count == len(printed["trials"]) <= 6
    assert a.stop == printed["stop"]
    assert a.damage_text() == "missing_lower of the hind_right leg" == printed["damage"]
    fitness = [t["result"]["fitness"] for t in printed["trials"]]
    assert np.array_equal(a.trials["fitness"], fitness)
    assert np.array_equal(a.trials["cell"], [t["cell"] for t in printed["trials"]])
    assert a.best_trial == printed["best_trial"]
    assert np.array_equal(a.best_so_far(), np.maximum.accumulate(fitness))
    rows = len(a.map_fitness)
    assert a.map_descriptors.shape == (rows, 4) and a.descriptors == LEG_DUTIES
    assert a.model_mean.shape == a.model_sd.shape == (a.count, rows)
    # The model's mean before each trial is the mean after the trial before, at that elite.
    for t in range(1, a.count):
        row = a.trials["map_row"][t]
        assert a.trials["predicted_mean"][t] == a.model_mean[t - 1, row]
    # Trial 0 is the map's best elite, predicted at its own fitness.
    assert a.trials["map_row"][0] == int(np.argmax(a.map_fitness))
    assert a.trials["predicted_mean"][0] == np.max(a.map_fitness)
    assert a.settings["length"] == 0.2 and a.settings["max_trials"] == 6


def test_the_nested_grid_puts_each_point_in_its_square_and_keeps_the_best():
    lower, upper = np.zeros(4), np.ones(4)
    points = [[0.05, 0.05, 0.05, 0.05], [0.95, 0.05, 0.55, 0.95], [0.96, 0.01, 0.51, 0.99]]
    image, rows, cols = plot.nested_grid(points, [1.0, 2.0, 3.0], lower, upper, bins=2)
    assert image.shape == (4, 4)
    # Outer square (1, 0) by descriptors 0 and 1, inner (1, 1) by 2 and 3.
    assert (rows[1], cols[1]) == (0 * 2 + 1, 1 * 2 + 1)
    assert (rows[0], cols[0]) == (0, 0)
    assert image[0, 0] == 1.0 and image[1, 3] == 3.0  # the two in one pixel: the higher
    assert np.isnan(image).sum() == 14


def test_the_adaptation_command_draws_the_trials_and_the_map(cli, ite_log, evowalk, gait_map,
                                                            tmp_path):  # fmt: skip
    path, _ = ite_log
    out = tmp_path / "ite.png"
    result = cli("adaptation", path, "-o", out, "--dpi", 30)
    assert result.code == 0, result.err
    assert png_size(out)[0] > 100
    # A baseline has no model: the map is coloured by its own fitness.
    random_log, _ = adapt(evowalk, gait_map, tmp_path / "random.h5", "--damage", "weak",
                          "--method", "random", "--trials", "5")  # fmt: skip
    a = adaptation.load_adaptation(random_log)
    assert a.model_mean is None and np.all(np.isnan(a.trials["predicted_mean"]))
    result = cli("adaptation", random_log, "-o", tmp_path / "random.png", "--dpi", 30)
    assert result.code == 0, result.err


def test_animate_shows_the_walker_before_and_after_side_by_side(cli, ite_log, evowalk, tmp_path):
    path, _ = ite_log
    out = tmp_path / "before_after.gif"
    result = cli("animate", path, "-o", out, "--every", 60, "--dpi", 20, "--evowalk", evowalk)
    assert result.code == 0, result.err
    assert "before and after, side by side" in result.out
    from PIL import Image

    with Image.open(out) as gif:
        assert gif.n_frames >= 2
        assert gif.width > 1.8 * gif.height  # two scenes of 4:3 side by side


def test_a_file_that_is_no_adaptation_log_is_refused(cli, gait_map, tmp_path):
    with pytest.raises(AnalysisError, match="not an evowalk adaptation log"):
        adaptation.load_adaptation(gait_map)
    assert not adaptation.is_adaptation_log(gait_map)
    assert cli("adaptation", tmp_path / "missing.h5").code == 2
    broken = tmp_path / "broken.h5"
    with h5py.File(broken, "w") as f:
        f.attrs["schema"] = "evowalk-adapt"
        f.attrs["schema_version"] = 99
    result = cli("adaptation", broken)
    assert result.code == 2 and "schema_version 99" in result.err


def _replace_job(f):
    del f["job"]
    f["job"] = "not = [toml"


@pytest.mark.parametrize("damage, message", [
    (lambda f: f.attrs.__setitem__("length", np.nan), "out of range"),
    (lambda f: f.attrs.__delitem__("kappa"), "not a readable adaptation log"),
    (lambda f: f.__delitem__("model/sd"), "model/sd: shape missing"),
    (lambda f: f["trial/map_row"].__setitem__(0, 10**6), "trial/map_row holds a row outside"),
    (_replace_job, "not a readable adaptation log"),
])  # fmt: skip
def test_a_damaged_adaptation_log_is_refused_naming_what_is_wrong(ite_log, tmp_path, damage,
                                                                  message):  # fmt: skip
    import shutil

    copy = tmp_path / "damaged.h5"
    shutil.copy(ite_log[0], copy)
    with h5py.File(copy, "r+") as f:
        damage(f)
    with pytest.raises(AnalysisError, match=message):
        adaptation.load_adaptation(copy)
