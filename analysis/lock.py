"""Whether a process is writing a run log: the writer's lock on run.lock beside run.h5.

`evowalk run` holds a Linux open-file-description write lock (F_OFD_SETLK, F_WRLCK, the whole
file) on run.lock for its whole life, and removes the file when it ends cleanly; after a kill -9
the file may remain, unlocked. So a writer is alive if and only if run.lock exists and someone
holds that lock. Asking the kernel (F_OFD_GETLK) never disturbs the writer.
"""

import fcntl
import json
import os
import struct
from dataclasses import dataclass
from pathlib import Path

LOCK_NAME = "run.lock"
# struct flock {short l_type, l_whence; off_t l_start, l_len; pid_t l_pid;} of 64-bit Linux, with
# its padding: 32 bytes (the tests compare the layout with the C compiler's).
FLOCK = struct.Struct("hhqqi4x")
_MAX_CONTENT = 64 * 1024


@dataclass(frozen=True)
class Writer:
    """The process holding a run's lock, as the lock file names it (None where it does not)."""

    host: str | None
    pid: int | None
    since: str | None  # UTC, ISO 8601

    def __str__(self):
        who = f"pid {self.pid}" if self.pid is not None else "a process"
        where = f" on {self.host}" if self.host else ""
        since = f" since {self.since}" if self.since else ""
        return f"{who}{where}{since}"


def lock_path(run_path):
    """The lock file of the run log at `run_path`: run.lock in the same directory."""
    return Path(run_path).parent / LOCK_NAME


def writer_alive(run_path):
    """The Writer holding the lock of the run log at `run_path`, or None if no process holds it.

    A lock that exists but cannot be queried (no permission to open it, a filesystem without
    locks) counts as held: the writer may be alive.
    """
    path = lock_path(run_path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        return None
    except OSError:
        return Writer(None, None, None)
    try:
        try:
            query = FLOCK.pack(fcntl.F_WRLCK, os.SEEK_SET, 0, 0, 0)
            held = FLOCK.unpack(fcntl.fcntl(fd, fcntl.F_OFD_GETLK, query))[0] != fcntl.F_UNLCK
        except OSError:
            held = True
        return _holder(fd) if held else None
    finally:
        os.close(fd)


def _holder(fd):
    """The host, pid and start time the lock file holds, as far as it is readable JSON."""
    try:
        content = json.loads(os.read(fd, _MAX_CONTENT).decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        content = None
    if not isinstance(content, dict):
        return Writer(None, None, None)
    host, pid, since = content.get("host"), content.get("pid"), content.get("since")
    return Writer(
        host if isinstance(host, str) else None,
        pid if isinstance(pid, int) and not isinstance(pid, bool) else None,
        since if isinstance(since, str) else None,
    )
