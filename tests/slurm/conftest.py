"""Fixtures for the Slurm tests: the evowalk binary and a single-node Slurm for the whole session
(tests/slurm/cluster.sh), stopped at the end whatever the tests did."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest
from slurm_support import CLUSTER_SH, PATH, SLURM_TOOLS, Cluster, find_evowalk


@pytest.fixture(scope="session")
def evowalk():
    binary = find_evowalk()
    if not os.access(binary, os.X_OK):
        pytest.fail(f"no evowalk binary at {binary}: build it or set EVOWALK to one")
    return binary


@pytest.fixture(scope="session")
def cluster(request):
    # The reasons to skip come before anything else can fail.
    if os.geteuid() != 0:
        pytest.skip("the Slurm tests need root: slurmd launches the jobs, munged runs as munge")
    missing = [tool for tool in SLURM_TOOLS if not shutil.which(tool, path=PATH)]
    if missing:
        pytest.skip(f"Slurm is not installed (no {', '.join(missing)}); see .ci/packages.txt and DEVELOPERS.md")
    evowalk = request.getfixturevalue("evowalk")
    started = subprocess.run([str(CLUSTER_SH), "start"], capture_output=True, text=True,
                             timeout=120, env=dict(os.environ, PATH=PATH))
    if started.returncode != 0:
        pytest.fail(f"cluster.sh start exited {started.returncode}:\n{started.stderr}")
    directory = Path(started.stdout.strip().splitlines()[-1])
    try:
        yield Cluster(directory, evowalk)
    finally:
        stopped = subprocess.run([str(CLUSTER_SH), "stop", str(directory)], capture_output=True,
                                 text=True, timeout=120, env=dict(os.environ, PATH=PATH))
        if stopped.returncode != 0:
            pytest.fail(f"cluster.sh stop exited {stopped.returncode}:\n{stopped.stderr}")
