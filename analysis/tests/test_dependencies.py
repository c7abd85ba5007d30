"""The library under an interpreter without numpy and h5py: a clear ImportError, not a bare one."""

import json
import os
import shutil

import pytest

from conftest import REPOSITORY, run_process

SYSTEM_PYTHON = "/usr/bin/python3"
ENTRY_POINTS = (
    "from analysis import load_run",
    "from analysis import load_sweep",
    "from analysis.load import RunLog",
    "from analysis.stats import best_location",
    "import analysis.cli",
)
# Says whether this interpreter has h5py, and what each entry point raised.
TRY_ENTRY_POINTS = """
import importlib.util, json, sys
sys.path.insert(0, sys.argv[1])
raised = {}
for entry in json.loads(sys.argv[2]):
    try:
        exec(entry)
        raised[entry] = None
    except ImportError as error:
        raised[entry] = [type(error).__name__, str(error)]
print(json.dumps({"executable": sys.executable, "raised": raised,
                  "h5py": importlib.util.find_spec("h5py") is not None}))
"""


def test_the_library_without_h5py_and_numpy_says_what_to_do():
    # python3 on PATH (pyenv's here) if it lacks h5py, else the system one with its site
    # packages hidden (-I -S), provided that really hides h5py.
    env = {**os.environ, "PYTHONPATH": str(REPOSITORY)}
    candidates = [[SYSTEM_PYTHON, "-I", "-S"]]
    if shutil.which("python3"):
        candidates.insert(0, [shutil.which("python3")])
    for python in candidates:
        done = run_process([*python, "-c", TRY_ENTRY_POINTS, REPOSITORY,
                            json.dumps(ENTRY_POINTS)], env=env)  # fmt: skip
        assert done.returncode == 0, done.stderr
        report = json.loads(done.stdout)
        if not report["h5py"]:
            break
    else:
        pytest.fail(f"every interpreter tried has h5py: {candidates}")
    for entry in ENTRY_POINTS:
        assert report["raised"][entry] is not None, f"{entry} did not fail"
        kind, message = report["raised"][entry]
        assert kind == "MissingModulesError", f"{entry}: {kind}: {message}"
        assert f"{report['executable']} (Python " in message
        assert f"run it under {SYSTEM_PYTHON}" in message
        packages = "python3-numpy python3-h5py python3-matplotlib python3-pil python3-scipy"
        assert f"apt-get install {packages}" in message
    assert "analysis.load cannot import" in report["raised"]["from analysis import load_run"][1]
