#!/usr/bin/env bash
# Replay Hua's twelve runs through the ROS 2 nodes: one bag and figure per run,
# OUT/runNN/ (metadata.yaml, runNN.mcap, figure.png), free-running unless --realtime.
#
#   bash scripts/replay_all.sh [--out DIR] [--force] [other 'herald-sim replay' options]
#
#   --out DIR   where the bags go (default out/replay)
#   --force     delete an existing OUT/runNN first (a replay refuses an existing bag)
# Other options (--realtime, --set KEY=VALUE, --rate-hz, --compression ...) are passed
# to every 'herald-sim replay'.  Exits non-zero if any run failed; prints a summary.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
. "$ROOT/scripts/env.sh"
cd "$ROOT"

out=out/replay
force=false
passed=()
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out="$2"; shift 2 ;;
        --force) force=true; shift ;;
        *) passed+=("$1"); shift ;;
    esac
done

mkdir -p "$out"
failed=()
for run in run01 run02 run03 run04 run05 run06 run07 run08 run09 run10 run11 run12; do
    if [ -e "$out/$run" ]; then
        if [ "$force" = true ]; then
            rm -rf "${out:?}/$run"
        else
            echo "replay_all.sh: $out/$run exists; use --force or another --out" >&2
            failed+=("$run")
            continue
        fi
    fi
    echo "replay_all.sh: $run" >&2
    if ! "$VENV/bin/herald-sim" replay "$run" --bag "$out/$run" ${passed[@]+"${passed[@]}"}; then
        failed+=("$run")
    fi
done
if [ ${#failed[@]} -gt 0 ]; then
    echo "replay_all.sh: failed: ${failed[*]}" >&2
    exit 1
fi
echo "replay_all.sh: all 12 runs replayed into $out" >&2
