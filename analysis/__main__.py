"""python3 -m analysis: runs under the system interpreter, which has Debian's numpy, h5py,
matplotlib, Pillow and SciPy; another python3 (pyenv, a venv) switches to it before importing
anything else.

The package may be installed under another name (evowalk_analysis): it re-executes itself under
the name it was started with."""

import os
import sys

from .dependencies import PACKAGES, SYSTEM_PYTHON, missing

# Set in the environment of the re-executed interpreter, so that it never loops.
REEXEC_MARK = "EVOWALK_ANALYSIS_REEXEC"


def _ensure_modules():
    absent = missing()
    if not absent:
        return
    if not os.environ.get(REEXEC_MARK) and os.access(SYSTEM_PYTHON, os.X_OK):
        os.environ[REEXEC_MARK] = "1"
        os.execv(SYSTEM_PYTHON, [SYSTEM_PYTHON, "-m", __package__, *sys.argv[1:]])
    if os.environ.get(REEXEC_MARK):
        problem = f"{sys.executable} cannot import {', '.join(absent)}"
    else:
        problem = (f"{sys.executable} cannot import {', '.join(absent)}, and there is no "
                   f"{SYSTEM_PYTHON} to run under instead")
    packages = " ".join(["python3"] + [PACKAGES[m] for m in absent])
    print(f"{__package__}: {problem}; install the Debian packages: apt-get install {packages}",
          file=sys.stderr)
    sys.exit(2)


if __name__ == "__main__":
    _ensure_modules()
    from .cli import main

    sys.exit(main())
