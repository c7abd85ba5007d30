"""The third-party modules the package needs, and a clear error when an interpreter lacks them.

Imports nothing beyond the standard library, so that it can say what is missing."""

import importlib
import sys

SYSTEM_PYTHON = "/usr/bin/python3"
# Module -> the Debian package that gives it to SYSTEM_PYTHON.
PACKAGES = {"numpy": "python3-numpy", "h5py": "python3-h5py", "matplotlib": "python3-matplotlib",
            "PIL": "python3-pil", "scipy": "python3-scipy"}  # fmt: skip


class MissingModulesError(ImportError):
    """This interpreter cannot import a module the package needs; the message says what to do.

    An ImportError, so that `except ImportError` still catches it."""


def missing(modules=PACKAGES):
    """The modules of `modules` this interpreter cannot import."""
    absent = []
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError:
            absent.append(module)
    return absent


def missing_modules(user, error):
    """The MissingModulesError of module `user`, whose import of a third-party module failed with
    `error`: names the interpreter, what it lacks, and the way out."""
    absent = missing() or [error.name or "?"]
    message = (
        f"{user} cannot import {error.name or 'a module'} ({error}): {sys.executable} "
        f"(Python {sys.version.split()[0]}) lacks {', '.join(absent)}; run it under "
        f"{SYSTEM_PYTHON}, with Debian's packages: apt-get install {' '.join(PACKAGES.values())}"
    )
    return MissingModulesError(message, name=error.name)
