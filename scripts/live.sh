#!/usr/bin/env bash
# Live run: the simulator at wall-clock pace, a scenario played through it, and the
# nodes left running for your own ROS 2 tools (ros2 topic echo, rqt, Foxglove ...).
#
#   bash scripts/live.sh [SCENARIO] [--record DIR] [--rtf X] [--rate-hz HZ]
#
#   SCENARIO      scenario name or file (default accident1987)
#   --record DIR  also run the recorder into the new bag DIR (closed when the run ends)
#   --rtf X       real-time factor of sim_node (default 1.0 = wall clock; 20 or 20.0)
#   --rate-hz HZ  ticks per sim second (default 50.0)
#
# sim_node starts paused with the scenario; scenario_player plays that run (the recorder,
# if any, records it from t = 0) and the run stops at its end (capsize or end time).
# sim_node stays up, its sim time stopped and its diagnostics repeated, until Ctrl-C,
# which stops every node started here (the recorder closes its bag first).
#
# Unlike 'herald-sim replay' this uses your ROS_DOMAIN_ID (default 0), so tools in the
# same domain see the nodes.  ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST
# (scripts/env.sh); export SUBNET before running to reach other machines.  Then, e.g.
# from a ROS 2 Jazzy shell:
#   ros2 topic echo /heel                       # rad, REP-103 roll, > 0 starboard down
#   ros2 topic echo /diagnostics                # state, sim time, counts per topic
#   ros2 service call /reset std_srvs/srv/Trigger                   # a new run from t = 0
#   ros2 service call /pause std_srvs/srv/SetBool "{data: false}"   # resume
#   ros2 topic pub --once /rudder_cmd std_msgs/msg/Float64 "{data: 0.61}"  # 35 deg port
#   ros2 param set /sim_node scenario run04     # load another scenario (resets to t = 0)
# Foxglove: odom/imu are in the odom (ENU) and base_link (FLU) frames; /clock is sim time
# (accident1987: from 18:24:00 GMT on 6 March 1987).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
# shellcheck source=scripts/env.sh
. "$ROOT/scripts/env.sh"
cd "$ROOT"

scenario=accident1987
record=''
rtf=1.0
rate_hz=50.0
while [ $# -gt 0 ]; do
    case "$1" in
        --record) record="$2"; shift 2 ;;
        --rtf) rtf="$2"; shift 2 ;;
        --rate-hz) rate_hz="$2"; shift 2 ;;
        -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
        -*) echo "live.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
        *) scenario="$1"; shift ;;
    esac
done

PY="$VENV/bin/python"
pids=()
stop_nodes() {
    trap - INT TERM EXIT
    # Stop in reverse order of start: the recorder closes its bag before the simulator goes.
    for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
        kill -INT "${pids[i]}" 2>/dev/null || true
        wait "${pids[i]}" 2>/dev/null || true
    done
}
trap stop_nodes INT TERM EXIT

"$PY" -m herald_sim.ros.sim_node --ros-args -p start_paused:=true -p "scenario:=$scenario" \
    -p "real_time_factor:=$rtf" -p "rate_hz:=$rate_hz" &
pids+=($!)
wait_for_recorder=false
if [ -n "$record" ]; then
    "$PY" -m herald_sim.ros.recorder --ros-args -p "output:=$record" -p "scenario:=$scenario" &
    pids+=($!)
    wait_for_recorder=true
fi
if "$PY" -m herald_sim.ros.scenario_player --ros-args -p "scenario:=$scenario" \
        -p "wait_for_recorder:=$wait_for_recorder"; then
    echo "live.sh: $scenario is over; sim_node is still up (sim time stopped). Ctrl-C to stop." >&2
else
    echo "live.sh: scenario_player failed; Ctrl-C to stop the nodes." >&2
fi
wait "${pids[0]}"
