#!/usr/bin/env bash
# The README's second command: install the Debian 12 packages the tests need that are missing
# (only those: no apt-get at all when nothing is), then build evowalk with its tests (warnings are
# errors) and run the whole suite: `cmake --workflow --preset test`. Its exit code is the suite's.
set -euo pipefail
cd "$(dirname "$0")/.."
.ci/install-deps all
exec cmake --workflow --preset test
