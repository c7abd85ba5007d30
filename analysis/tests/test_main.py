"""`python3 -m analysis` switches to /usr/bin/python3 when its interpreter lacks the packages."""

import os

from conftest import REPOSITORY, run_process

SYSTEM_PYTHON = "/usr/bin/python3"


def test_an_interpreter_without_the_packages_hands_over(tmp_path):
    # -S hides the system's site packages (numpy, h5py, matplotlib) from this interpreter only.
    done = analysis_process_with(SYSTEM_PYTHON, "-S", "plot", tmp_path / "none.h5")
    assert done.returncode == 2
    assert done.stderr == f"analysis: {tmp_path / 'none.h5'}: no such file\n"


def test_without_any_interpreter_that_has_them_the_error_names_the_packages(tmp_path):
    done = analysis_process_with(SYSTEM_PYTHON, "-S", "plot", tmp_path / "none.h5",
                                 env={"EVOWALK_ANALYSIS_REEXEC": "1"})
    assert done.returncode == 2
    assert "cannot import numpy, h5py, matplotlib, PIL, scipy;" in done.stderr
    packages = "python3 python3-numpy python3-h5py python3-matplotlib python3-pil python3-scipy"
    assert f"apt-get install {packages}\n" in done.stderr


def analysis_process_with(python, flag, *args, env=None):
    return run_process([python, flag, "-m", "analysis", *args], cwd=REPOSITORY,
                       env={**os.environ, **(env or {})})  # fmt: skip
