"""The suite's own guards: a child process that hangs is killed with its whole process group, and
a skip is never silent (a failure under EVOWALK_NO_SKIPS=1, else a distinct exit code)."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import REPOSITORY, run_process, spawned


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


def test_skips_when_asked_to():
    """Skips if EVOWALK_TEST_SKIP=1 (for the test below, in a pytest of its own); else passes."""
    if os.environ.get("EVOWALK_TEST_SKIP") == "1":
        pytest.skip("asked to by EVOWALK_TEST_SKIP=1")


@pytest.mark.parametrize("no_skips, code, summary", [("1", 1, "1 failed"), ("", 77, "1 skipped")])
def test_a_skip_fails_under_evowalk_no_skips_and_is_a_distinct_exit_code_otherwise(
        no_skips, code, summary):  # fmt: skip
    env = {**os.environ, "EVOWALK_TEST_SKIP": "1", "EVOWALK_NO_SKIPS": no_skips,
           "EVOWALK_SKIP_RETURN_CODE": "77"}  # fmt: skip
    done = run_process([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                        f"{Path(__file__)}::test_skips_when_asked_to"], env=env,
                       cwd=REPOSITORY)  # fmt: skip
    assert done.returncode == code, done.stdout + done.stderr
    assert summary in done.stdout, done.stdout
    assert "asked to by EVOWALK_TEST_SKIP=1" in done.stdout, done.stdout
