"""The suite's own guard: a child process that hangs is killed with its whole process group."""

import subprocess
import time
from pathlib import Path

import pytest

from conftest import spawned


def gone(pid):
    """True once `pid` has ended (reaped, or a zombie waiting for its parent)."""
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_a_hung_child_is_killed_with_its_process_group_and_fails_the_test():
    started = time.monotonic()
    with pytest.raises(pytest.fail.Exception, match="still running after 0.5 s, killed"):
        with spawned(["sh", "-c", "sleep 60 & echo $!; wait"], timeout=0.5,
                     stdout=subprocess.PIPE, text=True) as shell:  # fmt: skip
            grandchild = int(shell.stdout.readline())
            shell.stdout.read()  # blocks until the group is killed
    assert time.monotonic() - started < 30
    deadline = time.monotonic() + 10
    while not gone(grandchild) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert gone(grandchild)
