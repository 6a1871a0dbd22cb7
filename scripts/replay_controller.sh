#!/usr/bin/env bash
# Live replay into a controller: a bag's inputs (joint states, wrench, /reference, /clock from the
# recorded times) played into a freshly started adaptive_controller node, lockstep (each joint
# state waits for its command), with the recorder writing a new bag; then the new commands are
# compared with the recorded ones, sample by sample. Called by run.sh --replay-controller.
set -euo pipefail

usage() {
  cat <<'USAGE'
usage: ./run.sh --replay-controller BAG [--out DIR] [--set NAME=VALUE ...] [--scenario FILE]
                [--answer-timeout S] [--startup-timeout S] [--no-figures]

Plays BAG's /joint_states, /ft_sensor/wrench and /reference (and /clock from the recorded times)
into a freshly started adaptive_controller node, in lockstep (the player sends the next joint
state once the controller has answered the last one, as the lockstep simulator does), and
records everything into DIR/run.mcap. The controller gets the parameters recorded in BAG (or
the controller section of --scenario FILE), with each --set NAME=VALUE (YAML value) on top.
Then DIR/replay.json and DIR/replay.csv compare its commands and estimates with BAG's, sample
by sample, and the new bag is analysed as ./run.sh analyses its own (DIR/metrics.json, figures).
Nothing answers the commands: the states are the recorded ones (open loop).

  --out DIR            output folder (default out/replay_<bag name>)
  --set NAME=VALUE     change a controller parameter, e.g. force_gain=[0.04]; repeatable
  --scenario FILE      the controller's parameters from this scenario file, not from the bag
  --answer-timeout S   seconds the player waits for each command (default 5)
  --startup-timeout S  wall seconds the graph may take to come up (default 60)
  --no-figures         skip the PNG figures of the new bag
USAGE
}

bag=""
out=""
scenario=""
sets=()
answer_timeout=5.0
startup_timeout=60
figures=true
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="${2:?--out needs a folder}"; shift 2 ;;
    --set) sets+=("${2:?--set needs NAME=VALUE}"); shift 2 ;;
    --scenario) scenario="${2:?--scenario needs a file}"; shift 2 ;;
    --answer-timeout) answer_timeout="${2:?--answer-timeout needs seconds}"; shift 2 ;;
    --startup-timeout) startup_timeout="${2:?--startup-timeout needs seconds}"; shift 2 ;;
    --no-figures) figures=false; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "error: unknown option $1 (see ./run.sh --replay-controller --help)" >&2; exit 2 ;;
    *) [ -z "$bag" ] || { echo "error: one bag only (got $bag and $1)" >&2; exit 2; }; bag="$1"; shift ;;
  esac
done
[ -n "$bag" ] || { echo "error: which bag? (./run.sh --replay-controller BAG, see --help)" >&2; exit 2; }
cd "${AFC_CALLER_DIR:-$PWD}"
[ -f "$bag" ] || { echo "error: $bag: no such file" >&2; exit 2; }
bag="$(cd "$(dirname "$bag")" && pwd)/$(basename "$bag")"
if [ -n "$scenario" ]; then
  [ -f "$scenario" ] || { echo "error: scenario file $scenario not found" >&2; exit 2; }
  scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
fi
[[ "$startup_timeout" =~ ^[0-9]+$ ]] || { echo "error: --startup-timeout needs whole seconds" >&2; exit 2; }
out="${out:-out/replay_$(basename "$bag" .mcap)}"
mkdir -p "$out/logs"
out="$(cd "$out" && pwd)"
cd "$AFC_ROOT"
source scripts/ros_common.sh
PY="${VENV:-$PWD/.venv}/bin/python"

# The controller's parameter file: recorded (or the scenario's), the changes on top, validated.
"$PY" - "$bag" "$out/controller.yaml" "$scenario" "${sets[@]}" <<'PYCODE' || exit 2
import sys
from pathlib import Path
from adaptive_force_control.configuration.controller_builders import build_control_loop
from adaptive_force_control.configuration.controller_schema import CONTROLLER_NODE_SCHEMA
from adaptive_force_control.configuration.nodes import CONTROLLER_NODE, validate_node
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control_ros.bags.bag_parameters import parameter_file_text
from adaptive_force_control_ros.analysis.bag_rerun import controller_parameters, parse_settings
bag, target, scenario, *sets = sys.argv[1:]
try:
    parameters, source = controller_parameters(Path(bag), "/adaptive_controller", Path(scenario) if scenario else None)
    changes = parse_settings(sets)
    parameters.update(changes)
    build_control_loop(validate_node(CONTROLLER_NODE, parameters, CONTROLLER_NODE_SCHEMA))
except ConfigError as error:
    sys.exit(f"error: {error}")
Path(target).write_text(parameter_file_text("/adaptive_controller", parameters))
print(f"controller parameters from {source}" + (f", changed: {changes}" if changes else ""))
PYCODE
rm -f "$out/run.mcap"
build_workspace "$out/logs/colcon.log"

declare -A pids=()
start_node() {
  local node="$1"
  shift
  (ros2_run adaptive_force_control_ros "$@") > "$out/logs/$node.log" 2>&1 &
  pids[$node]=$!
}
stop_all() {
  local node
  for node in "${!pids[@]}"; do kill -INT "${pids[$node]}" 2>/dev/null || true; done
  for node in "${!pids[@]}"; do wait "${pids[$node]}" 2>/dev/null || true; done
}
trap 'echo "interrupted: stopping the nodes ..." >&2; stop_all; exit 130' INT TERM

start_node recorder recorder --ros-args -p "output:=$out/run.mcap" -p use_sim_time:=true
start_node adaptive_controller adaptive_controller --ros-args --params-file "$out/controller.yaml" \
  -p use_sim_time:=true -p required_command_subscribers:=2 -p required_monitor_subscribers:=1
echo "playing $bag into a fresh controller (lockstep; logs in $out/logs) ..."
set +e
eval "$("$PY" -m adaptive_force_control_ros.interface.topic_names)"
(ros2_run adaptive_force_control_ros player "$bag" --topics "$JOINT_STATES_TOPIC" "$WRENCH_TOPIC" "$REFERENCE_TOPIC" \
  --answer-topic "$COMMAND_TOPIC" --answer-timeout "$answer_timeout" \
  --wait-for-subscribers 2 --wait-timeout "$startup_timeout") 2>&1 | tee "$out/logs/player.log"
player_code=${PIPESTATUS[0]}
set -e
stop_all
trap - INT TERM
[ "$player_code" -eq 0 ] || { echo "error: the player exited with status $player_code (see $out/logs)" >&2; exit 1; }
"$PY" -m adaptive_force_control_ros.analysis.command_comparison "$bag" "$out/run.mcap" --out "$out"
analysis=("$PY" -m adaptive_force_control_ros.analysis.analyze_bag "$out/run.mcap" --out "$out")
$figures || analysis+=(--no-figures)
"${analysis[@]}"
echo "results in $out"
