# Sourced by run_stack.sh and replay.sh (from the repository root): build the colcon workspace and
# run this package's executables the way `ros2 run` does.

# Build ros2_ws with colcon (output to the log file $1) and source its install/setup.bash.
build_workspace() {
  local log="$1"
  echo "building the workspace (colcon build in ros2_ws) ..."
  (cd ros2_ws && colcon build --event-handlers console_cohesion- > "$log" 2>&1) || {
    echo "error: colcon build failed; last lines of $log:" >&2
    tail -n 30 "$log" >&2
    exit 1
  }
  # A module deleted from the sources stays in colcon's build and install copies: remove it there, so
  # that the nodes import exactly the sources (and find the compiled kernels' cache of those sources).
  local package copy stale
  for package in adaptive_force_control adaptive_force_control_ros; do
    for copy in ros2_ws/build/$package/build/lib/$package ros2_ws/install/$package/lib/python3*/site-packages/$package; do
      [ -d "$copy" ] || continue
      while IFS= read -r stale; do
        [ -f "src/$package/$package/$stale" ] || rm -f "$copy/$stale"
      done < <(cd "$copy" && find . -name '*.py' | sed 's|^\./||')
    done
  done
  set +u
  # shellcheck disable=SC1091
  source ros2_ws/install/setup.bash
  set -u
}

# `ros2 run PKG EXE ARGS`, or what it does: find PKG's prefix in the ament index and run
# the one executable <prefix>/lib/PKG/EXE.
# Background jobs of a non-interactive shell ignore SIGINT; `env --default-signal` gives the
# node (or ros2 run, which forwards it) back its Ctrl-C, so that SIGINT stops it cleanly.
ros2_run() {
  local package="$1" executable="$2"
  shift 2
  if command -v ros2 >/dev/null 2>&1; then
    exec nice -n "${NODE_NICE:-0}" env --default-signal=INT ros2 run "$package" "$executable" "$@"
  fi
  local prefix
  IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
  for prefix in "${prefixes[@]}"; do
    if [ -f "$prefix/share/ament_index/resource_index/packages/$package" ]; then
      if [ -x "$prefix/lib/$package/$executable" ]; then
        exec nice -n "${NODE_NICE:-0}" env --default-signal=INT "$prefix/lib/$package/$executable" "$@"
      fi
      echo "error: package '$package' has no executable '$executable' in $prefix/lib/$package" >&2
      exit 1
    fi
  done
  echo "error: package '$package' not found in the ament index (AMENT_PREFIX_PATH=${AMENT_PREFIX_PATH:-})" >&2
  exit 1
}
