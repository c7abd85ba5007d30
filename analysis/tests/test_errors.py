"""Bad input gets one clear message naming the file, and exit code 2, from every command."""

import json
import shutil

import h5py
import pytest

from analysis.cli import main
from conftest import analysis_process

RUN_COMMANDS = [("plot",), ("animate",), ("report",), ("watch", "--text"), ("compare",)]


def copy_of(small_run, tmp_path, change):
    """A copy of the small run's log, changed in place by change(h5py.File)."""
    path = tmp_path / "run.h5"
    shutil.copyfile(small_run, path)
    with h5py.File(path, "r+") as f:
        change(f)
    return path


def plain_hdf5(tmp_path, schema=None):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = [1, 2, 3]
        if schema is not None:
            f.attrs["schema"] = schema
    return path


BAD_LOGS = {
    "missing": (lambda run, tmp: tmp / "none.h5", "no such file"),
    "text": (
        lambda run, tmp: _write(tmp / "text.h5", "not hdf5"),
        "not an HDF5 file, expected an evowalk run log",
    ),
    "no schema": (lambda run, tmp: plain_hdf5(tmp), "not an evowalk run log (no schema attribute)"),
    "other schema": (
        lambda run, tmp: plain_hdf5(tmp, "evowalk-trajectory"),
        'not an evowalk run log (schema is "evowalk-trajectory", expected "evowalk-run")',
    ),
    "schema version": (
        lambda run, tmp: copy_of(run, tmp, lambda f: f.attrs.modify("schema_version", 99)),
        "unsupported schema_version 99 (this analysis reads 1 to 7)",
    ),
}


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("command", RUN_COMMANDS, ids=lambda c: c[0])
@pytest.mark.parametrize("case", BAD_LOGS)
def test_bad_run_logs(cli, small_run, tmp_path, command, case):
    make, message = BAD_LOGS[case]
    path = make(small_run, tmp_path)
    result = cli(command[0], path, *command[1:])
    assert result.code == 2
    assert result.err == f"analysis: {path}: {message}\n"


def no_generations(f):
    f["generations_completed"][()] = 0
    f["status"][()] = b"running"


@pytest.mark.parametrize("command", ["plot", "animate", "report", "compare"])
def test_a_run_with_no_generations_yet(cli, small_run, tmp_path, command):
    path = copy_of(small_run, tmp_path, no_generations)
    result = cli(command, path)
    assert result.code == 2
    assert result.err == f"analysis: {path}: the run has no complete generation yet\n"


def test_user_errors_print_no_traceback(tmp_path):
    path = plain_hdf5(tmp_path)
    done = analysis_process("report", path)
    assert done.returncode == 2
    assert done.stderr == f"analysis: {path}: not an evowalk run log (no schema attribute)\n"


def manifest(tmp_path, **fields):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "manifest.json").write_text(json.dumps(fields))
    return sweep


BAD_SWEEPS = {
    "missing": (lambda tmp: tmp / "none", "no such directory, expected a sweep directory"),
    "no manifest": (lambda tmp: tmp, "not an evowalk sweep (no manifest.json)"),
    "other schema": (
        lambda tmp: manifest(tmp, schema="evowalk-run", schema_version=1) / "manifest.json",
        'not an evowalk sweep manifest (schema is "evowalk-run", expected "evowalk-sweep")',
    ),
    "schema version": (
        lambda tmp: manifest(tmp, schema="evowalk-sweep", schema_version=7) / "manifest.json",
        "unsupported schema_version 7 (this analysis reads version 1)",
    ),
    "malformed": (
        lambda tmp: manifest(tmp, schema="evowalk-sweep", schema_version=1) / "manifest.json",
        "malformed manifest (KeyError('keys'))",
    ),
}


@pytest.mark.parametrize("command", ["sweep", "report"])
@pytest.mark.parametrize("case", BAD_SWEEPS)
def test_bad_sweep_directories(cli, tmp_path, command, case):
    make, message = BAD_SWEEPS[case]
    named = make(tmp_path)  # the path the message names
    directory = named.parent if named.name == "manifest.json" else named
    if command == "report" and case == "missing":
        message = "no such file"  # a path that does not exist could be a run log or a sweep
    result = cli(command, directory)
    assert result.code == 2
    assert result.err == f"analysis: {named}: {message}\n"


def test_bad_arguments_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit:
        main(["animate", str(tmp_path / "run.h5"), "--best", "--index", "1"])
    assert exit.value.code == 2
    assert "argument --index: not allowed with argument --best" in capsys.readouterr().err
