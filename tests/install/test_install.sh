#!/usr/bin/env bash
# The install test: `cmake --install BUILD --prefix P` into a new directory, every shipped file
# checked there, then the installed binary, jobs and analysis package used as a user would, from
# an unrelated directory with no EVOWALK variable and the installed bin/ first on PATH.
# Usage: test_install.sh CMAKE BUILD_DIR BUILT_BINARY SOURCE_DIR PYTHON BINDIR JOBSDIR DOCDIR
#        PYTHONDIR LIBEXECDIR (the last five relative to the prefix; cmake/install_test.cmake
#        passes them)
set -euo pipefail
if [ $# -ne 10 ]; then
  sed -n 's/^# \{0,1\}//; 5,7p' "$0" >&2
  exit 2
fi
cmake=$1 build=$2 built=$3 source=$4 python=$5
tmp=$(mktemp -d "${TMPDIR:-/tmp}/evowalk-install.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
work=$tmp/work
bin=$prefix/$6
jobs=$prefix/$7
doc=$prefix/$8
package=$prefix/$9/evowalk_analysis
program=$prefix/${10}/evowalk/evowalk-main
mkdir "$work"

fail() {
  echo "install test: FAILED: $*" >&2
  exit 1
}

# Runs one step under a deadline. timeout puts the step in its own process group and kills the
# whole group when the deadline passes, so nothing the step started outlives it.
step() {
  local limit=$1 status=0
  shift
  echo "+ $*" >&2
  timeout -k 5 "$limit" "$@" || status=$?
  if [ $status -eq 124 ] || [ $status -eq 137 ]; then
    fail "timed out after $limit s: $*"
  elif [ $status -ne 0 ]; then
    fail "exit code $status: $*"
  fi
}

step 60 "$cmake" --install "$build" --prefix "$prefix"

echo "== the layout" >&2
# Every installed file, from the source tree's file or the install's own name for it.
declare -A expected=(["$bin/evowalk"]=built ["$program"]=built ["$package/_installed.py"]=generated)
# The user documentation, laid out as in the source tree: every page of docs/ and its images, and
# the pages the others link to.
for file in "$source"/README.md "$source"/DEVELOPERS.md "$source"/docs/*.md "$source"/docs/images/*.png \
            "$source"/jobs/README.md "$source"/jobs/slurm/README.md "$source"/analysis/README.md; do
  expected["$doc/${file#"$source"/}"]=$file
done
# Every file of jobs/, at any depth, but jobs/quickstart.sh (it builds a checkout: not shipped).
while IFS= read -r -d '' file; do
  expected["$jobs/${file#"$source"/jobs/}"]=$file
done < <(find "$source/jobs" -type f ! -path "$source/jobs/quickstart.sh" \
              ! -path '*/__pycache__/*' -print0)
for file in "$source"/analysis/*.py; do
  expected["$package/${file##*/}"]=$file
done
for installed in "${!expected[@]}"; do
  origin=${expected[$installed]}
  [ -f "$installed" ] ||
    fail "not installed: $installed (from $origin; is it listed in cmake/install.cmake?)"
  case $origin in
    built | generated) ;;
    *)
      cmp -s "$origin" "$installed" || fail "$installed differs from $origin"
      if [ -x "$origin" ] && [ ! -x "$installed" ]; then
        fail "$installed is not executable, as $origin is"
      elif [ ! -x "$origin" ] && [ -x "$installed" ]; then
        fail "$installed is executable, as $origin is not"
      fi
      ;;
  esac
done
extra=$(comm -13 <(printf '%s\n' "${!expected[@]}" | sort) \
                 <(find "$prefix" -type f -o -type l | sort))
[ -z "$extra" ] || fail "installed but not shipped (or not yet in this test): $extra"
# Every relative link of the installed pages resolves in the install, anchors included (the
# checker of analysis/tests/test_docs.py, run over the prefix).
step 30 "$python" - "$source/analysis/tests" "$doc" <<'EOF'
import sys
import types
from pathlib import Path

tests, doc = sys.argv[1:]
sys.modules["conftest"] = types.SimpleNamespace(REPOSITORY=Path(doc))  # test_docs imports it
sys.path.insert(0, tests)
from test_docs import broken_links  # noqa: E402

pages = sorted(Path(doc).rglob("*.md"))
broken = [problem for page in pages for problem in broken_links(page)]
if len(pages) < 6 or broken:
    sys.exit("install test: FAILED: links of the installed documentation that do not resolve "
             f"there ({len(pages)} pages): " + "; ".join(broken))
EOF
[ -x "$bin/evowalk" ] || fail "$bin/evowalk is not executable"
line=$(cat "$package/_installed.py")
[ "$line" = "EVOWALK = \"$bin/evowalk\"" ] ||
  fail "$package/_installed.py: expected EVOWALK = \"$bin/evowalk\", got: $line"

echo "== the installed binary, from $work" >&2
cd "$work"
unset EVOWALK PYTHONPATH
export PATH="$bin:$PATH"
[ "$(command -v evowalk)" = "$bin/evowalk" ] || fail "evowalk on PATH is $(command -v evowalk)"
version=$(step 10 evowalk --version)
built_version=$(step 10 "$built" --version)
if [ -z "$version" ] || [ "$version" != "$built_version" ]; then
  fail "evowalk --version says '$version', the build's binary '$built_version'"
fi
step 10 evowalk check "$jobs/quickstart.toml" > check.txt
grep -qx 'name = "quickstart"' check.txt || fail "evowalk check printed no run.name: $(<check.txt)"
# The quickstart cut down to seconds: 2 islands of 4 for 2 generations of 1 s episodes.
step 60 evowalk run "$jobs/quickstart.toml" --out "$work/out" --quiet \
  --set run.generations=2 --set ga.population=4 --set sim.max_time=1 --set parallel.threads=1
run_log=$work/out/quickstart/run.h5
[ -f "$run_log" ] || fail "evowalk run wrote no $run_log"
replay=$(step 30 evowalk evaluate --from "$run_log" --best --json)

echo "== the installed analysis, under $python" >&2
step 60 env PYTHONPATH="$prefix/$9" "$python" -m evowalk_analysis plot "$run_log" -o run.png
# Without the installed bin/ on PATH: animate finds the binary through the install record.
step 120 env PATH=/usr/bin:/bin PYTHONPATH="$prefix/$9" "$python" -m evowalk_analysis animate \
  "$run_log" --best --every 600 --dpi 10 -o walker.gif
[ -s walker.gif ] || fail "animate wrote no walker.gif"
step 30 env PYTHONPATH="$prefix/$9" "$python" - "$package" "$bin/evowalk" "$run_log" run.png \
  "$replay" <<'EOF'
import json
import sys
from pathlib import Path

import evowalk_analysis
from evowalk_analysis import _installed, load_run
from PIL import Image

package, binary, run_log, png, replay = sys.argv[1:]


def check(condition, message):
    if not condition:
        sys.exit(f"install test: FAILED: {message}")


check(Path(evowalk_analysis.__file__).parent == Path(package),
      f"evowalk_analysis imported from {evowalk_analysis.__file__}, not from {package}")
check(_installed.EVOWALK == binary, f"_installed.EVOWALK is {_installed.EVOWALK!r}, not {binary!r}")
run = load_run(run_log)
shape = (run.status, run.generations, run.islands, run.population)
check(shape == ("complete", 2, 2, 4),
      f"load_run: status, generations, islands, population {shape}; expected complete, 2, 2, 4")
check(run.fitness.shape == (2, 2, 4), f"load_run: fitness of shape {run.fitness.shape}")
replay = json.loads(replay)
check(replay["reproduced"] is True, f"evaluate --best did not reproduce its fitness: {replay}")
best = float(run.fitness.values.max())
check(replay["fitness"] == best,
      f"evaluate --best replayed fitness {replay['fitness']!r}, load_run's best is {best!r}")
with Image.open(png) as image:
    check(image.format == "PNG" and min(image.size) > 0, f"{png}: {image.format} {image.size}")
    image.load()
EOF
echo "install test: passed" >&2
