#!/usr/bin/env bash
# Run the test suite: refresh .venv, lint (ruff, ruff.toml), then pytest with DDS on loopback.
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
rc=0
"$repo/.venv/bin/python" -m pytest -p no:cacheprovider "$@" || rc=$?
if [ "$rc" -eq 0 ] && [ "$lint" -ne 0 ]; then
  echo "test.sh: the tests passed but the lint failed" >&2
  rc=1
fi
exit "$rc"
