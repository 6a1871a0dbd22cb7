#!/usr/bin/env bash
# Main command. Without options: the paper's baseline scenario through the ROS 2 graph
# (plant simulator, trajectory and adaptive controller nodes started with `ros2 run`,
# every topic recorded to out/ros_baseline/run.mcap, then analysed from the bag alone).
#
#   ./run.sh [--scenario FILE] [--duration S] [--realtime] [--out DIR] [--no-figures]
#   ./run.sh --in-process [--scenario FILE] [--out DIR] ...   the same scenario in one process
#   ./run.sh --paper --out DIR                                 all Section 4 scenarios + report.md
#   ./run.sh --sensitivity                                     the paper's open modelling choices
#   ./run.sh --sweep FILE [--out DIR] [--workers N] [--duration S] [--metric NAME] [--cluster ADDR] [--no-figures]
#                                                              a grid or list of scenario overrides on all cores
#   ./run.sh --replay BAG [player options]                     play a bag into the graph (--replay --help)
#   ./run.sh --replay-controller BAG [--set NAME=VALUE ...]    a bag's inputs into a fresh controller
#   ./run.sh --help
set -euo pipefail
caller_dir="$PWD"
cd "$(dirname "$0")"
in_process=false
for arg in "$@"; do
  case "$arg" in
    --in-process|--paper|--sensitivity|--sweep) in_process=true ;;
  esac
done
source scripts/venv.sh
ensure_venv
case "${1:-}" in
  --replay) shift; AFC_CALLER_DIR="$caller_dir" exec scripts/replay.sh "$@" ;;
  --replay-controller) shift; AFC_CALLER_DIR="$caller_dir" AFC_ROOT="$PWD" exec scripts/replay_controller.sh "$@" ;;
esac
if $in_process; then
  exec "$VENV/bin/python" -m adaptive_force_control.runners.cli "$@"
fi
exec scripts/run_stack.sh "$@"
