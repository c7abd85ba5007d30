"""writer_alive tells whether a process holds the writer's lock on run.lock beside a run log."""

import shutil
import socket
import struct

import pytest

from analysis import Writer, load_run, writer_alive
from analysis.lock import FLOCK, lock_path
from conftest import LOCK_SINCE, kill_group, lock_holder, run_process

FLOCK_LAYOUT = r"""
#define _GNU_SOURCE
#include <fcntl.h>
#include <stddef.h>
#include <stdio.h>
int main(void) {
  printf("%zu %zu %zu %zu %zu %zu\n", sizeof(struct flock), offsetof(struct flock, l_type),
         offsetof(struct flock, l_whence), offsetof(struct flock, l_start),
         offsetof(struct flock, l_len), offsetof(struct flock, l_pid));
  return 0;
}
"""


def test_flock_layout_matches_the_c_struct(tmp_path):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to tell the layout of struct flock")
    source, binary = tmp_path / "flock.c", tmp_path / "flock"
    source.write_text(FLOCK_LAYOUT)
    built = run_process([compiler, source, "-o", binary])
    assert built.returncode == 0, built.stderr
    size, *offsets = map(int, run_process([binary]).stdout.split())
    # Each field's offset in FLOCK: where it ends, with native alignment, less its size.
    fields = "hhqqi"
    ours = [struct.calcsize(fields[: n + 1]) - struct.calcsize(fields[n]) for n in range(5)]
    assert (FLOCK.size, ours) == (size, offsets)


def test_no_lock_file_is_no_writer(small_run, tmp_path):
    assert not lock_path(small_run).exists()
    assert writer_alive(small_run) is None
    run = load_run(small_run)
    assert run.writer is None and not run.interrupted  # complete: nothing to resume


def test_a_lock_holder_is_a_live_writer_until_it_is_killed(tmp_path):
    log = tmp_path / "run.h5"
    with lock_holder(tmp_path / "run.lock") as holder:
        for _ in range(3):  # asking again and again never disturbs the writer's lock
            assert writer_alive(log) == Writer(socket.gethostname(), holder.pid, LOCK_SINCE)
        assert str(writer_alive(log)) == f"pid {holder.pid} on {socket.gethostname()} since " \
                                         f"{LOCK_SINCE}"  # fmt: skip
        kill_group(holder)
        holder.wait()
        assert (tmp_path / "run.lock").exists()
        assert writer_alive(log) is None


def test_an_unlocked_lock_file_is_no_writer(tmp_path):
    (tmp_path / "run.lock").write_text('{"host": "node7", "pid": 1, "since": "x"}\n')
    assert writer_alive(tmp_path / "run.h5") is None


def test_a_held_lock_with_unreadable_content_is_still_a_writer(tmp_path):
    with lock_holder(tmp_path / "run.lock", "not json"):
        assert writer_alive(tmp_path / "run.h5") == Writer(None, None, None)
