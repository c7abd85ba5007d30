"""python3 -m analysis: runs under the system interpreter, which has Debian's numpy, h5py and
matplotlib; another python3 (pyenv, a venv) switches to it before importing anything else."""

import importlib.util
import os
import sys

SYSTEM_PYTHON = "/usr/bin/python3"
REQUIRED = {"numpy": "python3-numpy", "h5py": "python3-h5py", "matplotlib": "python3-matplotlib",
            "PIL": "python3-pil"}  # fmt: skip
# Set in the environment of the re-executed interpreter, so that it never loops.
REEXEC_MARK = "EVOWALK_ANALYSIS_REEXEC"


def _missing():
    return [module for module in REQUIRED if importlib.util.find_spec(module) is None]


def _ensure_modules():
    missing = _missing()
    if not missing:
        return
    if not os.environ.get(REEXEC_MARK) and os.access(SYSTEM_PYTHON, os.X_OK):
        os.environ[REEXEC_MARK] = "1"
        os.execv(SYSTEM_PYTHON, [SYSTEM_PYTHON, "-m", "analysis", *sys.argv[1:]])
    if os.environ.get(REEXEC_MARK):
        problem = f"{sys.executable} cannot import {', '.join(missing)}"
    else:
        problem = (f"{sys.executable} cannot import {', '.join(missing)}, and there is no "
                   f"{SYSTEM_PYTHON} to run under instead")
    packages = " ".join(["python3"] + [REQUIRED[m] for m in missing])
    print(f"analysis: {problem}; install the Debian packages: apt-get install {packages}",
          file=sys.stderr)
    sys.exit(2)


if __name__ == "__main__":
    _ensure_modules()
    from .cli import main

    sys.exit(main())
