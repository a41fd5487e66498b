#!/usr/bin/env bash
# Run the test suite: refresh .venv, lint (ruff, ruff.toml), then pytest with DDS on loopback,
# one worker per core.
# Extra arguments go to pytest, e.g.  ./scripts/test.sh -k kinematics -x
# With no path arguments pytest runs test/ (testpaths in pytest.ini).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$repo/scripts/setup.sh"
# shellcheck source=scripts/env.sh
. "$repo/scripts/env.sh"
cd "$repo"
# Lint the whole repository first (FLEXARM_NO_LINT=1 skips it while iterating); a lint
# error fails the command after the tests have run, so both reports are complete.
lint=0
if [ -z "${FLEXARM_NO_LINT:-}" ]; then
  "$repo/.venv/bin/ruff" check --no-cache --quiet src test bench || lint=$?
  [ "$lint" -eq 0 ] || echo "test.sh: ruff found lint errors (above; ruff.toml configures it)" >&2
fi
# The tests run in parallel on every core (pytest-xdist; FLEXARM_TEST_WORKERS=1 runs them in
# this one process). Every test takes its own ROS domain, temporary directory and lock, so
# they do not see each other; arguments that choose the workers themselves (-n, -p no:xdist)
# win.
# (the cores this process may run on; nproc would answer OMP_NUM_THREADS=1 from env.sh)
cores="$("$repo/.venv/bin/python" -c 'import os; print(len(os.sched_getaffinity(0)))')"
workers=(-n "${FLEXARM_TEST_WORKERS:-$cores}")
for a in "$@"; do
  case "$a" in
    -n|-n*|--numprocesses|--numprocesses=*|no:xdist) workers=() ;;
  esac
done
if [ "${#workers[@]}" -eq 2 ] && [ "${workers[1]}" = "1" ]; then workers=(); fi
rc=0
"$repo/.venv/bin/python" -m pytest -p no:cacheprovider ${workers[@]+"${workers[@]}"} "$@" || rc=$?
if [ "$rc" -eq 0 ] && [ "$lint" -ne 0 ]; then
  echo "test.sh: the tests passed but the lint failed" >&2
  rc=1
fi
exit "$rc"
