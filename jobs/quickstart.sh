#!/usr/bin/env bash
# The README's first command: install the packages it needs that are missing (Debian 12), build
# evowalk (not the tests), run the quickstart experiment on 2 MPI ranks (one island each), replay
# its best walker bit for bit, and plot the run. Writes out/quickstart/run.h5 and run.png.
set -euo pipefail
cd "$(dirname "$0")/.."
.ci/install-deps quickstart
# Configured only when new or the presets changed (FindMPI's checks take seconds every time);
# the build configures again by itself when a CMake file changed.
[ build/release/CMakeCache.txt -nt CMakePresets.json ] || cmake --preset release
cmake --build --preset release
if [ "$(id -u)" = 0 ]; then
  # Open MPI refuses root unless told twice.
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# Two ranks on any machine (--oversubscribe); OpenMP threads free to use every core.
mpirun -n 2 --oversubscribe --bind-to none build/release/evowalk run jobs/quickstart.toml "$@"
build/release/evowalk evaluate --from out/quickstart/run.h5 --best
/usr/bin/python3 -m analysis plot out/quickstart/run.h5 -o out/quickstart/run.png
echo "quickstart: out/quickstart/run.h5 and out/quickstart/run.png;" \
     "python3 -m analysis report out/quickstart/run.h5 makes a shareable page"
