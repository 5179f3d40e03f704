#!/usr/bin/env bash
# Main job: set up .venv, then replay the 6 March 1987 accident through the
# ROS 2 nodes, writing the bag and figures under out/.
# Extra arguments go to 'herald-sim replay'.  The bag of a previous run of this
# script (out/accident1987, generated output) is replaced: the recorder itself never
# overwrites a bag.  Then: herald-sim report out/accident1987 writes its report.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
. "$ROOT/scripts/env.sh"
cd "$ROOT"
mkdir -p out
rm -rf out/accident1987
exec "$VENV/bin/herald-sim" replay accident1987 --bag out/accident1987 "$@"
