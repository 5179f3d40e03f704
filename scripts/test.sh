#!/usr/bin/env bash
# Set up .venv (scripts/setup.sh), type-check the package with mypy (herald_sim/model/
# under --strict) and run the whole test suite with coverage, slow tests (colcon
# build, full simulations, real ROS node processes) and the ament linters included.
# Tests run on every core (pytest-xdist); each ROS test has its own ROS_DOMAIN_ID.
# Extra arguments go to pytest, e.g.: bash scripts/test.sh -m "not slow" -x
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
bash "$ROOT/scripts/foxglove_setup.sh"  # the browser check's app and Chromium (cached)
# shellcheck source=scripts/env.sh
. "$ROOT/scripts/env.sh"
cd "$ROOT"  # the ament linters check the current directory
"$VENV/bin/python" -m mypy herald_sim
"$VENV/bin/python" -m mypy --strict herald_sim/model
exec "$VENV/bin/python" -m pytest -q -n auto --cov=herald_sim --cov-report=term "$@"
