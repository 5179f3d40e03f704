#!/usr/bin/env bash
# Set up .venv (scripts/setup.sh) and run the whole test suite, slow tests
# (colcon build, full simulations) and the ament linters included.
# Extra arguments go to pytest, e.g.: bash scripts/test.sh -m "not slow" -x
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
. "$ROOT/scripts/env.sh"
cd "$ROOT"  # the ament linters check the current directory
exec "$VENV/bin/python" -m pytest -q "$@"
