#!/usr/bin/env bash
# Play a bag into the ROS 2 graph with this package's player node (what `ros2 bag play` does; a
# PyPI install of ROS 2 has none). Called by run.sh --replay (which prepares the venv) from the
# repository root; the player runs in the caller's folder (AFC_CALLER_DIR), so BAG and other
# paths are relative to it. ./run.sh --replay --help lists the player's options.
set -euo pipefail
source scripts/ros_common.sh
mkdir -p ros2_ws/log
build_workspace "$PWD/ros2_ws/log/replay_colcon.log" >&2
cd "${AFC_CALLER_DIR:-$PWD}"
ros2_run adaptive_force_control_ros player "$@"
