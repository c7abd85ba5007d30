"""The `compare` command on real runs: two groups of small runs with different seeds (and
mutation rates), single logs pooled by label, and the tiny sweep's cells."""

import itertools
import re
import shutil
from types import SimpleNamespace

import h5py
import numpy as np
import pytest
from scipy import stats as scipy_stats

from analysis import compare, load_sweep, plot
from analysis.errors import AnalysisError
from analysis.significance import holm
from conftest import QUICKSTART, png_size, run_evowalk, settings

RUNS = 3  # per group
# The two groups: directory -> (seeds, mutation rate).
GROUPS = {"a": ((1, 2, 3), 0.05), "b": ((11, 12, 13), 0.3)}
DPI = 50


@pytest.fixture(scope="module")
def groups(evowalk, tmp_path_factory):
    """A directory holding a/ and b/, each RUNS finished runs of 2 generations (r<seed>/run.h5)."""
    out = tmp_path_factory.mktemp("groups")
    for group, (seeds, rate) in GROUPS.items():
        for seed in seeds:
            run_evowalk(
                evowalk, "run", QUICKSTART, "--out", out / group, "--quiet",
                "--set", f"run.name=r{seed}", "--set", f"run.seed={seed}",
                "--set", "run.generations=2",
                *settings(sim__max_time=2.5, ga__mutation_rate=rate),
            )  # fmt: skip
    return out


def logs(directory):
    return sorted(directory.rglob("run.h5"))


def final_best(log):
    """The best fitness of the whole run, read with h5py."""
    with h5py.File(log, "r") as f:
        return float(f["generation/best_fitness"][()].max())


def evaluations_to(log, threshold):
    """Evaluations until the best fitness first reached `threshold` (read with h5py), or inf."""
    with h5py.File(log, "r") as f:
        reached = np.flatnonzero(f["generation/best_fitness"][()] >= threshold)
        evaluations = np.cumsum(f["generation/evaluations"][()])
    return float(evaluations[reached[0]]) if reached.size else np.inf


def tables(out):
    """The printed groups table (name -> its other cells) and pairs table ((a, b) -> the others),
    their cells split at runs of two spaces or more."""
    lines = out.splitlines()
    rows = [re.split(r"\s{2,}", line.strip()) for line in lines]
    groups_at = lines.index(next(line for line in lines if line.startswith("group ")))
    pairs_at = lines.index(next(line for line in lines if line.startswith("a  ")))
    group_rows = {row[0]: row[1:] for row in rows[groups_at + 1 : lines.index("", groups_at)]}
    pair_rows = {(row[0], row[1]): row[2:] for row in rows[pairs_at + 1 :] if len(row) == 6}
    return group_rows, pair_rows


def formatted(value):
    return f"{value:.6g}"


def expected_group(values):
    """The cells of a group's row: n, median, IQR and bootstrap CI, from numpy and scipy."""
    q25, q75 = np.percentile(values, [25, 75])
    low, high = scipy_stats.bootstrap(
        (values,), np.median, n_resamples=10000, method="percentile",
        random_state=np.random.default_rng(0),
    ).confidence_interval  # fmt: skip
    return [str(len(values)), formatted(np.median(values)),
            f"[{formatted(q25)}, {formatted(q75)}]", f"[{formatted(low)}, {formatted(high)}]"]


def a12_by_pairs(a, b):
    pairs = list(itertools.product(a, b))
    return (sum(x > y for x, y in pairs) + 0.5 * sum(x == y for x, y in pairs)) / len(pairs)


def test_compare_two_groups_of_runs(cli, groups, tmp_path):
    out = tmp_path / "compare.png"
    result = cli("compare", groups / "a", groups / "b", "--label", "A", "--label", "B",
                 "--out", out, "--dpi", DPI)  # fmt: skip
    assert result.code == 0, result.err
    logged = {name: [final_best(log) for log in logs(groups / name.lower())] for name in "AB"}
    assert all(len(values) == RUNS for values in logged.values())
    group_rows, pair_rows = tables(result.out)
    assert group_rows == {name: expected_group(values) for name, values in logged.items()}
    test = scipy_stats.mannwhitneyu(logged["A"], logged["B"], alternative="two-sided")
    p = f"{test.pvalue:.4g}"  # one pair: Holm changes nothing
    a12 = a12_by_pairs(logged["A"], logged["B"])
    assert pair_rows == {("A", "B"): [f"{test.statistic:g}", p, p, f"{a12:.3f}"]}
    assert result.out.startswith(compare.METRICS["final_best"] + "\n")
    assert "Holm-corrected over the 1 pair;" in result.out
    assert result.out.endswith(f"wrote {out}\n")
    assert png_size(out) == tuple(round(side * DPI) for side in plot.COMPARE_SIZE)
    again = cli("compare", groups / "a", groups / "b", "--label", "A", "--label", "B",
                "--out", out, "--dpi", DPI)  # fmt: skip
    assert again.out == result.out


def test_compare_writes_compare_png_here_by_default_and_names_groups_by_path(
    cli, groups, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    result = cli("compare", groups / "a", groups / "b", "--dpi", 20)
    assert result.code == 0, result.err
    assert result.out.endswith("wrote compare.png\n")
    assert (tmp_path / "compare.png").is_file()
    assert set(tables(result.out)[0]) == {str(groups / "a"), str(groups / "b")}


def test_compare_evaluations_to_a_threshold(cli, groups, tmp_path):
    every = logs(groups)
    # The 3rd lowest final best: the 4 runs at or above it reach it, the 2 below do not.
    threshold = sorted(final_best(log) for log in every)[2]
    out = tmp_path / "runtime.png"
    result = cli("compare", groups / "a", groups / "b", "--label", "A", "--label", "B",
                 "--metric", "evaluations_to_threshold", "--threshold", threshold, "-o", out,
                 "--dpi", DPI)  # fmt: skip
    assert result.code == 0, result.err
    group_rows, pair_rows = tables(result.out)
    reached = 0
    for name in "AB":
        values = [evaluations_to(log, threshold) for log in logs(groups / name.lower())]
        finite = sum(np.isfinite(values))
        reached += finite
        n, count, median = group_rows[name][:3]
        assert (n, count) == (str(RUNS), f"{finite}/{RUNS}")
        assert median == formatted(np.median(values))
    assert reached == 4
    assert list(pair_rows) == [("A", "B")]
    assert f"reached {threshold:g} (fewer is better" in result.out
    width, height = plot.COMPARE_SIZE
    assert png_size(out) == (round(2 * width * DPI), round(height * DPI))


def test_single_logs_with_the_same_label_make_one_group(cli, groups, tmp_path):
    a, b = logs(groups / "a"), logs(groups / "b")
    result = cli("compare", a[0], a[1], b[0], b[1], "--label", "A", "--label", "A",
                 "--label", "B", "--label", "B", "-o", tmp_path / "c.png", "--dpi", 20)  # fmt: skip
    assert result.code == 0, result.err
    group_rows, _ = tables(result.out)
    assert group_rows["A"][:2] == ["2", formatted(np.median([final_best(a[0]), final_best(a[1])]))]
    assert group_rows["B"][:2] == ["2", formatted(np.median([final_best(b[0]), final_best(b[1])]))]


def test_compare_the_cells_of_a_sweep(cli, sweep_dir, tmp_path):
    result = cli("compare", sweep_dir, "-o", tmp_path / "sweep.png", "--dpi", 20)
    assert result.code == 0, result.err
    sweep = load_sweep(sweep_dir)
    cells = {}
    for point in sweep.points:
        name = " ".join([sweep.name, *(f"{k}={v}" for k, v in point.parameters.items())])
        cells.setdefault(name, []).append(final_best(point.path / "run.h5"))
    group_rows, pair_rows = tables(result.out)
    assert list(group_rows) == list(cells) and len(cells) == 4
    for name, values in cells.items():
        assert group_rows[name] == expected_group(values)
    assert list(pair_rows) == list(itertools.combinations(cells, 2))
    raw = [scipy_stats.mannwhitneyu(cells[a], cells[b]).pvalue for a, b in pair_rows]
    assert [row[1] for row in pair_rows.values()] == [f"{p:.4g}" for p in raw]
    assert [row[2] for row in pair_rows.values()] == [f"{p:.4g}" for p in holm(raw)]


def test_sweep_points_without_a_log_are_left_out_with_a_note(cli, sweep_dir, tmp_path):
    copy = tmp_path / "sweep"
    shutil.copytree(sweep_dir, copy)
    point = load_sweep(copy).points[0]
    (point.path / "run.h5").unlink()
    result = cli("compare", copy, "-o", tmp_path / "c.png")
    assert result.code == 2
    name = " ".join(["tiny_sweep", *(f"{k}={v}" for k, v in point.parameters.items())])
    assert result.err == (
        f"analysis: note: {copy}: 1 of its 8 points have no complete generation yet, left out\n"
        f"analysis: group {name} has 1 value: at least 2 needed\n"
    )


@pytest.mark.parametrize("case", ["one group", "one run", "labels", "threshold", "empty"])
def test_what_compare_refuses(cli, groups, tmp_path, case):
    empty = tmp_path / "empty"
    empty.mkdir()
    a = groups / "a"
    args, message = {
        "one group": ([a], "1 group: a comparison needs at least 2"),
        "one run": ([a, logs(groups / "b")[0]], f"group {logs(groups / 'b')[0]} has 1 value"),
        "labels": ([a, "--label", "x", "--label", "y"], "2 --label for 1 targets"),
        "threshold": ([a, a, "--threshold", "0.5"], "--threshold applies to --metric "
                      "evaluations_to_threshold only"),
        "empty": ([a, empty], f"{empty}: no run.h5 in it or below it, and not a sweep"),
    }[case]
    result = cli("compare", *args, "-o", tmp_path / "c.png")
    assert result.code == 2 and result.out == ""
    assert result.err.startswith(f"analysis: {message}")
    assert not (tmp_path / "c.png").exists()


def test_evaluations_need_one_threshold():
    runs = {"a": [SimpleNamespace(fitness_threshold=0.5)] * 2,
            "b": [SimpleNamespace(fitness_threshold=0.8)]}  # fmt: skip
    with pytest.raises(AnalysisError, match=r"different run.fitness_threshold \(0.5, 0.8\)"):
        compare.threshold(runs)
    assert compare.threshold(runs, 0.6) == 0.6
    assert compare.threshold({"a": runs["a"]}) == 0.5

