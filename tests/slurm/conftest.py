"""Fixtures for the Slurm tests: the evowalk binary and a Slurm for the whole session
(tests/slurm/cluster.sh; two nodes made of network namespaces, or one with
EVOWALK_SLURM_NODES=1), stopped at the end whatever the tests did."""

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from slurm_support import CLUSTER_SH, PATH, SLURM_TOOLS, Cluster, find_evowalk, run


@pytest.fixture(scope="session")
def evowalk():
    binary = find_evowalk()
    if not os.access(binary, os.X_OK):
        pytest.fail(f"no evowalk binary at {binary}: build it or set EVOWALK to one")
    return binary


# Skips are never silent. Under EVOWALK_NO_SKIPS=1 (CI, which installs every package and runs as
# root: .ci/run) a skipped test fails, with the reason it gave. Otherwise a session that skipped
# any test, and failed none, exits with EVOWALK_SKIP_RETURN_CODE where that is set (CTest sets it
# and reports the test as skipped); pytest's -rs lists the skips either way.
_skipped = []


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    report = (yield).get_result()
    if report.skipped and not hasattr(report, "wasxfail"):
        if os.environ.get("EVOWALK_NO_SKIPS") == "1":
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
            report.outcome = "failed"
            report.longrepr = f"skipped, but EVOWALK_NO_SKIPS=1 allows no skip: {reason}"
        else:
            _skipped.append(item.nodeid)


def pytest_sessionfinish(session, exitstatus):
    code = os.environ.get("EVOWALK_SKIP_RETURN_CODE")
    if _skipped and exitstatus == 0 and code:
        session.exitstatus = int(code)


@pytest.fixture(scope="session")
def cluster(request):
    # The reasons to skip come before anything else can fail.
    if os.geteuid() != 0:
        pytest.skip("the Slurm tests need root: slurmd launches the jobs, munged runs as munge")
    missing = [tool for tool in SLURM_TOOLS if not shutil.which(tool, path=PATH)]
    if missing:
        pytest.skip(f"Slurm is not installed (no {', '.join(missing)}); see .ci/packages.txt and DEVELOPERS.md")
    evowalk = request.getfixturevalue("evowalk")
    env = dict(os.environ, PATH=PATH)
    # The cluster's directory is made here, not by cluster.sh, so that it can be stopped even
    # when its start fails or times out half way (the daemons it started are not in its process
    # group, and live on).
    directory = Path(tempfile.mkdtemp(prefix="evowalk-slurm."))

    def stop(check=True):
        stopped = run([CLUSTER_SH, "stop", directory], 120, env=env)
        if check and stopped.returncode != 0:
            pytest.fail(f"cluster.sh stop exited {stopped.returncode}:\n{stopped.stderr}")

    try:
        nodes = os.environ.get("EVOWALK_SLURM_NODES", "2")
        started = run([CLUSTER_SH, "start", "--nodes", nodes, directory], 120, env=env)
    except BaseException:  # timed out (and killed) or interrupted
        if (directory / "slurm.conf").exists():
            stop()
        raise
    if started.returncode != 0:
        # cluster.sh has stopped what it started and removed the directory; in case it could not:
        if (directory / "slurm.conf").exists():
            stop(check=False)
        shutil.rmtree(directory, ignore_errors=True)
        pytest.fail(f"cluster.sh start exited {started.returncode}:\n{started.stderr}")
    try:
        yield Cluster(directory, evowalk)
    finally:
        stop()
