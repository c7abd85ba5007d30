"""load_run reads every dataset of a run log, bit for bit: for each dataset the file holds, what
load_run returns for it equals h5py's own read of it, and every attribute is accounted for.

The logs: tests/reference/*.h5 (written by an older evowalk, schema 2; ga.h5 with two scenarios)
and fresh ones written by this build (a plain run, one with three scenarios, CMA-ES, mixed
algorithms and MAP-Elites, which have an algorithm/ group). A dataset or attribute that no rule
below maps to what load_run returns fails the test, until analysis/load.py reads it (and a rule is
added here) or it is listed in NOT_LOADED or NOT_LOADED_ATTRIBUTES with the reason.

The datasets themselves are those of the writer's table (docs/log.md, which tests/test_runlog.cpp
holds to src/io/runlog_format.cpp): each log holds exactly the table's datasets for its kind, and
load_run opens those and no other."""

import json

import h5py
import numpy as np
import pytest

from analysis import load, load_run
from conftest import REPOSITORY

REFERENCE_LOGS = sorted((REPOSITORY / "tests" / "reference").glob("*.h5"))
FRESH_LOGS = ["small_run", "scenario_run", "cmaes_run", "mixed_run", "map_elites_run",
              "budget_run", "keys_run", "elites_run", "drawn_damage_run", "latest_state_run"]

# Datasets load_run does not read, each with the reason. None today: every dataset is read.
NOT_LOADED = {}
# Attributes (dataset, attribute) load_run does not keep, each with the reason.
FITNESS_UNIT = "fitness is dimensionless by definition; load_run keeps the units of the metrics"
NOT_LOADED_ATTRIBUTES = {
    ("population/fitness", "unit"): FITNESS_UNIT,
    ("scenario/fitness", "unit"): FITNESS_UNIT,
}


LOG_TABLE = REPOSITORY / "docs" / "log.md"
# The table's "in" column: whether a log (an open h5py.File) holds the dataset.
PRESENCE = {
    "every log": lambda f: True,
    "more than one scenario": lambda f: int(f.attrs.get("scenarios", 1)) > 1,
    "an algorithm with state": lambda f: "algorithm" in f,
    "an algorithm with state besides an archive": lambda f: "algorithm/state" in f,
    "an algorithm with an archive": lambda f: "algorithm/archive_cells" in f,
    "every genome kept": lambda f: "genome_policy" not in f.attrs,
    "some genomes kept": lambda f: "genome_policy" in f.attrs,
    "only elites' genomes kept": lambda f: text(f.attrs.get("genome_policy", "")) == "elites",
    "a damaged leg drawn per scenario": lambda f: "damaged_leg" in f.get("scenario", {}),
    "an algorithm with state besides an archive, only the latest kept":
        lambda f: text(f.attrs.get("state_policy", "")) == "latest",
}


def table():
    """The rows of docs/log.md's table of the run log, its first: (dataset, in, since)."""
    rows = []
    for line in LOG_TABLE.read_text().splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if line.startswith("| `"):
            rows.append((cells[0].strip("`"), cells[3], int(cells[4])))
        elif rows and not line.startswith("|"):
            break  # the end of the table (the adaptation log's comes later)
    return rows


def table_datasets(f):
    """The datasets the table says the log `f` holds, by its kind and schema version."""
    version = int(f.attrs["schema_version"])
    return {name for name, where, since in table() if PRESENCE[where](f) and since <= version}


def opened_by_load_run(path, monkeypatch):
    """The datasets load_run opens to read the log at `path`."""
    opened = set()
    dataset = load.RunLog._dataset

    def recording(self, name):
        opened.add(name)
        return dataset(self, name)

    with monkeypatch.context() as patch:
        patch.setattr(load.RunLog, "_dataset", recording)
        load_run(path)
    with h5py.File(path, "r") as f:
        return {name for name in opened if isinstance(f.get(name), h5py.Dataset)}


def check_the_table(path, monkeypatch):
    with h5py.File(path, "r") as f:
        names = set()
        f.visititems(lambda name, item: names.add(name)
                     if isinstance(item, h5py.Dataset) else None)  # fmt: skip
        expected = table_datasets(f)
    assert names == expected, (f"{path}: not in docs/log.md: {sorted(names - expected)}; "
                               f"in it, not in the log: {sorted(expected - names)}")  # fmt: skip
    opened = opened_by_load_run(path, monkeypatch)
    assert opened == expected, (f"{path}: load_run opens {sorted(opened - expected)} beyond the "
                                f"table, and leaves {sorted(expected - opened)} of it "
                                "unread")  # fmt: skip


def text(value):
    """A string HDF5 stored (bytes or str, fixed-length ones NUL-padded)."""
    if isinstance(value, bytes):
        value = value.decode("utf-8")
    return str(value).rstrip("\0")


def loaded(run, name):
    """What load_run returned for dataset `name` of its log: an array, or for a dataset of text or
    a count the value it holds; None if load_run returned nothing for it."""
    group, _, leaf = name.partition("/")
    scalars = {"status": run.status, "generations_completed": run.generations,
               "job": run.job_text, "provenance": run.provenance}  # fmt: skip
    if name in scalars:
        return scalars[name]
    if group == "genome":
        return {"name": run.gene_names, "unit": run.gene_units, "lower": run.lower,
                "upper": run.upper}.get(leaf)  # fmt: skip
    if group == "generation":
        return run.generation[leaf].values if leaf in run.generation else None
    if group == "migration":
        return run.migrations[leaf] if leaf in run.migrations.dtype.names else None
    if group == "kept" and run.kept is not None:
        return run.kept.get(leaf)
    if group == "latest" and run.latest is not None:
        return run.latest.get(leaf)
    if name == "population/genome" and run.genome_policy != "all":
        return None
    if group == "population":
        named = {"genome": run.genome, "fitness": run.fitness, "origin": run.origin,
                 "parents": run.parents, "genome_kept": run.genome_kept, **run.metrics}  # fmt: skip
        return named[leaf].values if leaf in named else None
    if group == "scenario" and run.scenarios > 1:
        named = {**run.scenario_metrics, **run.scenario_settings}
        return named[leaf].values if leaf in named else None
    if group == "algorithm":
        state = run.algorithm_state.values if run.algorithm_state is not None else None
        return {"name": run.algorithms, "state_size": run.algorithm_state_size,
                "state": state, "archive_cells": run.archive_cells,
                "archive_cell_size": run.archive_cell_size}.get(leaf)  # fmt: skip
    if name == "archive/centre":
        return run.archive_centres
    if group == "archive" and run.archive_changes is not None:
        return run.archive_changes.get(leaf)
    return None


def logged(dataset):
    """h5py's read of a dataset: an array; a string for a scalar string (provenance parsed, as
    load_run returns it: JSON); a list of strings for an array of them; an int for a count."""
    value = dataset[()]
    if dataset.dtype.kind in "SOU":
        value = text(value) if dataset.shape == () else [text(v) for v in value]
        return json.loads(value) if dataset.name == "/provenance" else value
    if dataset.shape == () and dataset.dtype.kind in "iu":
        return int(value)
    return value


def same(ours, theirs):
    """Arrays: the same dtype, shape and bytes (NaNs and signed zeros included); else equal."""
    if isinstance(theirs, np.ndarray):
        ours = np.asarray(ours)
        return (ours.dtype, ours.shape, ours.tobytes()) == (theirs.dtype, theirs.shape,
                                                             theirs.tobytes())  # fmt: skip
    return ours == theirs


def root_attribute(run, name):
    """What load_run returned for the root's attribute `name`, or None."""
    return {"schema": "evowalk-run",  # load_run refuses any other
            "schema_version": run.schema_version, "evowalk_version": run.evowalk_version,
            "git_commit": run.git_commit, "seed": run.seed, "islands": run.islands,
            "population": run.population, "genes": len(run.gene_names),
            "scenarios": run.scenarios, "evaluation_budget": run.evaluation_budget,
            "budget_rule": run.budget_rule,
            "genome_policy": run.genome_policy,
            "state_policy": run.state_policy}.get(name)  # fmt: skip


def dataset_attribute(run, f, dataset, name):
    """What load_run returned for attribute `name` of `dataset`, or None. A scenario/ metric's
    unit and codes are its population/ twin's, which load_run keeps once."""
    group, _, leaf = dataset.partition("/")
    named_fields = {"algorithm/state": run.algorithm_state_fields,
                    "latest/state": run.algorithm_state_fields,
                    "archive/value": run.archive_cell_fields}  # fmt: skip
    if dataset in named_fields and name in load.STATE_FIELD_ATTRIBUTES:
        fields = [(island, field) for island, fields in sorted(named_fields[dataset].items())
                  for field in fields]  # fmt: skip
        column = name.removeprefix("field_")
        return [island if column == "island" else getattr(field, column)
                for island, field in fields]  # fmt: skip
    if dataset == "scenario/damaged_leg" and name == "names":
        return run.damaged_leg_names
    if group == "scenario" and leaf in f["population"]:
        twin = f[f"population/{leaf}"].attrs
        if name in twin and np.array_equal(f[dataset].attrs[name], twin[name]):
            return dataset_attribute(run, f, f"population/{leaf}", name)
        return None
    if group != "population":
        return None
    if name == "unit":
        return run.units.get(leaf)
    if name == "names":
        return {"origin": run.origin_names, "termination": run.termination_names,
                "genome_kept": run.genome_kept_names}.get(leaf)  # fmt: skip
    return None


def attribute_value(value):
    if isinstance(value, (bytes, str)):
        return text(value)
    if isinstance(value, np.ndarray):
        return [text(v) for v in value] if value.dtype.kind in "SOU" else value.tolist()
    return value.item() if isinstance(value, np.generic) else value


def check_every_dataset(path):
    run = load_run(path)
    assert run.status == "complete", path
    with h5py.File(path, "r") as f:
        names = []
        f.visititems(lambda name, item: names.append(name)
                     if isinstance(item, h5py.Dataset) else None)  # fmt: skip
        assert len(names) > 40, names
        unread = [name for name in names if name not in NOT_LOADED and loaded(run, name) is None]
        assert not unread, (f"{path}: load_run reads nothing of {unread}: read them in "
                            "analysis/load.py (and map them here), or list them in NOT_LOADED "
                            "with the reason")  # fmt: skip
        for name in names:
            if name not in NOT_LOADED:
                assert same(loaded(run, name), logged(f[name])), f"{path}: {name}"
        unkept = []
        for name, value in f.attrs.items():
            ours = root_attribute(run, name)
            if ours is None:
                unkept.append(("/", name))
            else:
                assert ours == attribute_value(value), f"{path}: attribute {name}"
        for dataset in names:
            for name, value in f[dataset].attrs.items():
                if (dataset, name) in NOT_LOADED_ATTRIBUTES:
                    continue
                ours = dataset_attribute(run, f, dataset, name)
                if ours is None:
                    unkept.append((dataset, name))
                else:
                    assert ours == attribute_value(value), f"{path}: {dataset} attribute {name}"
        assert not unkept, (f"{path}: load_run keeps nothing of the attributes {unkept}: keep them "
                            "(and map them here), or list them in NOT_LOADED_ATTRIBUTES with the "
                            "reason")  # fmt: skip
    return names


@pytest.mark.parametrize("path", REFERENCE_LOGS, ids=[p.stem for p in REFERENCE_LOGS])
def test_every_dataset_of_a_reference_log_is_read_bit_for_bit(path):
    names = check_every_dataset(path)
    assert any(name.startswith("population/") for name in names)


@pytest.mark.parametrize("path", REFERENCE_LOGS, ids=[p.stem for p in REFERENCE_LOGS])
def test_a_reference_log_holds_the_writers_table_and_load_run_reads_it(path, monkeypatch):
    check_the_table(path, monkeypatch)


@pytest.mark.parametrize("fixture", FRESH_LOGS)
def test_a_fresh_log_holds_the_writers_table_and_load_run_reads_it(fixture, request,
                                                                   monkeypatch):  # fmt: skip
    check_the_table(request.getfixturevalue(fixture), monkeypatch)


def test_the_table_has_every_kind_of_dataset():
    rows = table()
    assert len(rows) > 60
    assert {where for _, where, _ in rows} == set(PRESENCE)
    assert {"population/fitness", "scenario/seed", "algorithm/state", "migration/fitness",
            "generation/best_fitness"} <= {name for name, _, _ in rows}  # fmt: skip


def test_a_dataset_load_run_does_not_open_fails_the_table_check(small_run, monkeypatch):
    monkeypatch.delitem(load.GENERATION_DATASETS, "wall_seconds")
    with pytest.raises(AssertionError, match=r"leaves \['generation/wall_seconds'\]"):
        check_the_table(small_run, monkeypatch)



def test_the_reference_logs_are_all_there():
    assert [p.stem for p in REFERENCE_LOGS] == ["ga", "random_search", "seed"]
    with h5py.File(REPOSITORY / "tests" / "reference" / "ga.h5", "r") as f:
        assert "scenario" in f  # so that the reference logs have a scenario/ group read too


@pytest.mark.parametrize("fixture", FRESH_LOGS)
def test_every_dataset_of_a_fresh_log_is_read_bit_for_bit(fixture, request):
    names = check_every_dataset(request.getfixturevalue(fixture))
    if fixture == "scenario_run":
        assert any(name.startswith("scenario/") for name in names)
    if fixture in ("cmaes_run", "mixed_run", "map_elites_run"):
        assert {"algorithm/name", "algorithm/state_size"} <= set(names)
    if fixture in ("cmaes_run", "mixed_run"):
        assert "algorithm/state" in names
    if fixture == "map_elites_run":
        assert {"archive/changes", "archive/value", "algorithm/archive_cells"} <= set(names)


def test_an_unread_dataset_fails_the_check(small_run, tmp_path):
    """A dataset the writer would add, and load_run does not read, makes the check fail."""
    copy = tmp_path / "run.h5"
    copy.write_bytes(small_run.read_bytes())
    with h5py.File(copy, "r+") as f:
        f["generation/new_figure"] = np.zeros(f["generation/best_fitness"].shape)
    unread = r"load_run reads nothing of \['generation/new_figure'\]"
    with pytest.raises(AssertionError, match=unread):
        check_every_dataset(copy)
