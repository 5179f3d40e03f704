# The environment the project's commands run in, after scripts/setup.sh:
#   source scripts/env.sh      # then herald-sim, sim_node, ... are on PATH
# (scripts/test.sh and scripts/replay.sh source it too).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
# The venv is an ament prefix (share/ament_index/...), but nothing else puts
# it on AMENT_PREFIX_PATH; ament_index_python look-ups fail without it.
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
case ":$PATH:" in
    *":$VENV/bin:"*) ;;
    *) export PATH="$VENV/bin:$PATH" ;;
esac
# Keep DDS traffic on this machine unless told otherwise; no display here.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
