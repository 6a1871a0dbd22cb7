#!/usr/bin/env bash
# Run one scenario through the ROS 2 graph and analyse the bag it writes. Called by run.sh
# (which prepares the venv); see ./run.sh --help.
set -euo pipefail
source scripts/ros_common.sh

usage() {
  cat <<'USAGE'
usage: ./run.sh [--scenario FILE] [--duration S] [--realtime | --free-running [--jitter S] [--sim-clock]
                [--state-rate HZ] [--wrench-rate HZ]]
                [--no-realtime-process]
                [--composed [--recorder-in-process] | --separate]
                [--out DIR] [--no-figures] [--startup-timeout S]
       ./run.sh --in-process ...   (./run.sh --in-process --help for the in-process runner)
       ./run.sh --sweep FILE [--out DIR] [--workers N] [--duration S] [--metric NAME] [--cluster ADDR] [--no-figures]
                                   a grid or list of scenario overrides, in-process on all cores (docs/sweeps.md)
       ./run.sh --replay BAG [player options]   play a bag into the graph (./run.sh --replay --help)
       ./run.sh --replay-controller BAG ...     a bag's inputs into a fresh controller, new bag, commands compared

Runs the scenario through the ROS 2 graph: recorder, adaptive_controller, trajectory and
plant_sim nodes of adaptive_force_control_ros, started with `ros2 run` (or, without a ros2
command, the same executables found through the ament index). Writes DIR/run.mcap (every
topic), DIR/metrics.json, DIR/timeseries.csv and the figures computed from the bag alone,
and one log per process, DIR/logs/<process>.log.

Process layout (the nodes, topics, parameters and bag are the same in each):
  composed     plant_sim, trajectory and adaptive_controller in one process (composed_stack),
               the recorder in its own: the default in lockstep
  all-in-one   --composed --recorder-in-process: the recorder in that process too
  separate     one process per node, as on a real robot: the default with --realtime and
               --free-running

  --scenario FILE      scenario parameter file (default config/scenarios/baseline.yaml)
  --duration S         simulated time in s (default: the scenario's experiment.duration)
  --engine E           the simulator's physics: rigid (the rigid plant) or mujoco (a URDF arm
                       on a plane); default: the scenario's plant_sim.engine
  --realtime           the simulator follows the wall clock and holds the last command;
                       default is lockstep (one sample per command, faster than real time)
  --free-running       the simulator behaves like a real robot's driver (rehearsal for a
                       real robot): no /clock, system-clock stamps, joint states at 200 Hz
                       and the wrench at 500 Hz on their own schedules; every node on wall
                       time; the motion starts after 1 s of pressing at rest (start_delay)
  --jitter S           with --free-running: each joint state's sampling instant varies by up
                       to +-S s (S < T/2; the wrench's: driver.wrench_jitter in the scenario)
  --sim-clock          with --free-running: the simulator publishes /clock and stamps in sim
                       time (state and wrench still on their own schedules); nodes follow it
  --state-rate HZ      with --free-running: joint states at HZ (a UR e-Series streams at 500, a
                       Franka at 1000); the controller's and the trajectory's sample time become
                       1/HZ and the simulated robot's loop runs at least as fast
  --wrench-rate HZ     with --free-running: the wrench at HZ, on its own schedule (default: the
                       scenario's plant_sim driver.wrench_rate, 500)
  --no-realtime-process  with --realtime or --free-running: the controller without its real-time
                       process options (by default on there: SCHED_FIFO 80, locked memory, the
                       collector between samples, the loop on its own thread; docs/realtime.md),
                       and the simulator without its SCHED_FIFO 70 (driver.priority)
  --composed           the composed layout (also with --free-running)
  --recorder-in-process  with the composed layout: the recorder in the composed process too
  --separate           one process per node (also in lockstep and real-time mode)
  --out DIR            output folder (default out/ros_<scenario>)
  --no-figures         skip the PNG figures
  --startup-timeout S  wall seconds the graph may take to come up (default 60)
USAGE
}

scenario=config/scenarios/baseline.yaml
duration=""
engine=""
mode=lockstep
out=""
figures=true
startup_timeout=60
jitter=""
sim_clock=false
state_rate=""
wrench_rate=""
layout=""
recorder_in_process=false
realtime_process=true
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="${2:?--scenario needs a file}"; shift 2 ;;
    --duration) duration="${2:?--duration needs seconds}"; shift 2 ;;
    --engine) engine="${2:?--engine needs rigid or mujoco}"; shift 2 ;;
    --realtime) mode=realtime; shift ;;
    --free-running) mode=free_running; shift ;;
    --jitter) jitter="${2:?--jitter needs seconds}"; shift 2 ;;
    --sim-clock) sim_clock=true; shift ;;
    --state-rate) state_rate="${2:?--state-rate needs Hz}"; shift 2 ;;
    --wrench-rate) wrench_rate="${2:?--wrench-rate needs Hz}"; shift 2 ;;
    --no-realtime-process) realtime_process=false; shift ;;
    --composed) layout=composed; shift ;;
    --separate) layout=separate; shift ;;
    --recorder-in-process) recorder_in_process=true; shift ;;
    --out) out="${2:?--out needs a folder}"; shift 2 ;;
    --no-figures) figures=false; shift ;;
    --startup-timeout) startup_timeout="${2:?--startup-timeout needs seconds}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "error: unknown option $1 (see ./run.sh --help)" >&2; exit 2 ;;
  esac
done
[ -f "$scenario" ] || { echo "error: scenario file $scenario not found" >&2; exit 2; }
[[ "$startup_timeout" =~ ^[0-9]+([.][0-9]*)?$ ]] || { echo "error: --startup-timeout needs seconds" >&2; exit 2; }
[[ "$startup_timeout" == *.* ]] || startup_timeout="$startup_timeout.0"  # a ROS 2 double
if $sim_clock && [ "$mode" != free_running ]; then
  echo "error: --sim-clock needs --free-running (the other modes always publish /clock)" >&2
  exit 2
fi
if [ -n "$jitter" ]; then
  [ "$mode" = free_running ] || { echo "error: --jitter needs --free-running" >&2; exit 2; }
  [[ "$jitter" =~ ^[0-9]+([.][0-9]*)?$ ]] || { echo "error: --jitter needs seconds, got $jitter" >&2; exit 2; }
  [[ "$jitter" == *.* ]] || jitter="$jitter.0"
fi
for rate in "$state_rate" "$wrench_rate"; do
  [ -z "$rate" ] && continue
  [ "$mode" = free_running ] || { echo "error: --state-rate and --wrench-rate need --free-running" >&2; exit 2; }
  [[ "$rate" =~ ^[0-9]+([.][0-9]*)?$ ]] || { echo "error: --state-rate/--wrench-rate need Hz, got $rate" >&2; exit 2; }
done
if [ -z "$layout" ]; then
  # Lockstep runs fastest composed; on the wall clock the separate processes kept the shorter
  # latency tail (docs/performance.md, process layouts).
  layout=separate
  [ "$mode" = lockstep ] && layout=composed
fi
if $recorder_in_process && [ "$layout" != composed ]; then
  echo "error: --recorder-in-process needs the composed layout (--composed)" >&2
  exit 2
fi
scenario="$(cd "$(dirname "$scenario")" && pwd)/$(basename "$scenario")"
name="$(basename "$scenario" .yaml)"
out="${out:-out/ros_$name}"
mkdir -p "$out/logs"
out="$(cd "$out" && pwd)"
root="$PWD"
PY="${VENV:-$root/.venv}/bin/python"

# Validate the scenario (every key, with the rates asked for, before anything starts) and read its
# duration and the free-running driver's rates: "DURATION [SAMPLE_TIME PHYSICS_RATE STATE_RATE WRENCH_RATE]".
read -r planned rate_sample_time rate_physics rate_state rate_wrench < <(
"$PY" - "$scenario" "$duration" "$engine" "$state_rate" "$wrench_rate" <<'PYCODE' || echo "!"
import sys
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
try:
    scenario = load_scenario(sys.argv[1])
    if sys.argv[2]:
        scenario = override_scenario(scenario, {"experiment": {"duration": float(sys.argv[2])}})
    if sys.argv[3]:
        scenario = override_scenario(scenario, {"plant": {"engine": sys.argv[3]}})
    asked = dict(zip(("--state-rate", "--wrench-rate"), (float(text) if text else None for text in sys.argv[4:6])))
    for option, rate in asked.items():
        if rate is not None and not 0.0 < rate <= 100_000.0:
            raise ConfigError(f"{option} {rate:g}: a rate must be above 0 Hz and at most 100 kHz")
    rates = ""
    if any(rate is not None for rate in asked.values()):
        plant = scenario.plant
        state_rate = asked["--state-rate"] or plant["driver.joint_state_rate"]
        wrench_rate = asked["--wrench-rate"] or plant["driver.wrench_rate"]
        physics_rate = max(plant["driver.physics_rate"], state_rate, wrench_rate)
        sample_time = 1.0 / state_rate if asked["--state-rate"] else scenario.sample_time
        changes = {"sample_time": sample_time}
        scenario = override_scenario(
            scenario,
            {
                "plant": {
                    **changes,
                    "driver.physics_rate": physics_rate,
                    "driver.joint_state_rate": state_rate,
                    "driver.wrench_rate": wrench_rate,
                },
                "controller": changes,
                "trajectory": changes,
            },
        )
        rates = f" {sample_time!r} {physics_rate!r} {float(state_rate)!r} {float(wrench_rate)!r}"
except (ConfigError, ValueError) as error:
    print(f"configuration error: {error}", file=sys.stderr)
    sys.exit(1)
print(f"{scenario.duration}{rates}")
PYCODE
)
[ -n "$planned" ] && [ "$planned" != "!" ] || exit 2
rm -f "$out/run.mcap"

build_workspace "$out/logs/colcon.log"

# One entry per process: pids[process], the start order in order[]; each writes logs/<process>.log.
declare -A pids=()
order=()
start_process() {
  local process="$1"
  shift
  (ros2_run adaptive_force_control_ros "$@") > "$out/logs/$process.log" 2>&1 &
  pids[$process]=$!
  order+=("$process")
}

# The processes still running, last started first (the plant before the nodes it feeds).
running_processes() {
  local i
  for ((i = ${#order[@]} - 1; i >= 0; i--)); do
    [ -n "${pids[${order[$i]}]:-}" ] && printf '%s\n' "${order[$i]}"
  done
  return 0
}

stop_processes() {
  local process pid waited
  for process in "$@"; do
    pid="${pids[$process]:-}"
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && kill -INT "$pid" 2>/dev/null || true
  done
  for process in "$@"; do
    pid="${pids[$process]:-}"
    [ -n "$pid" ] || continue
    waited=0
    while kill -0 "$pid" 2>/dev/null && [ $waited -lt 100 ]; do sleep 0.1; waited=$((waited + 1)); done
    if kill -0 "$pid" 2>/dev/null; then
      echo "warning: $process did not stop within 10 s of SIGINT; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
    unset "pids[$process]"
  done
}

stop_all() {
  local remaining
  mapfile -t remaining < <(running_processes)
  [ ${#remaining[@]} -eq 0 ] || stop_processes "${remaining[@]}"
}

fail_process() {
  local process="$1" code="$2" what="node $1"
  [ "$process" = composed_stack ] && what="process composed_stack (${composed_nodes[*]})"
  echo "error: $what exited with status $code; last lines of $out/logs/$process.log:" >&2
  tail -n 20 "$out/logs/$process.log" | sed 's/^/    /' >&2
  stop_all
  exit 1
}

# Sets exited and exit_code to the first started process that is no longer running, if any.
first_exited() {
  local process
  for process in "${order[@]}"; do
    if [ -n "${pids[$process]:-}" ] && ! kill -0 "${pids[$process]}" 2>/dev/null; then
      exited="$process"
      wait "${pids[$process]}" && exit_code=0 || exit_code=$?
      unset "pids[$process]"
      return 0
    fi
  done
  return 1
}

on_interrupt() {
  echo
  echo "interrupted: stopping the nodes ..." >&2
  stop_all
  exit 130
}
trap on_interrupt INT TERM

# Each node's own parameters (NAME:=VALUE): given to its process, or, in the composed process,
# qualified with the node's name (-p node:NAME:=VALUE) so that they reach that node only.
# Simulated time where the simulator publishes /clock; a free-running "driver" publishes none.
sim_time=true
[ "$mode" = free_running ] && ! $sim_clock && sim_time=false
recorder_params=("output:=$out/run.mcap" "use_sim_time:=$sim_time")
# On the wall clock (realtime, free running) this shared machine stalls the graph for tens of
# milliseconds now and then: the watchdogs here are 0.2 s (the defaults, 0.05 s, are for a robot
# whose controller has its CPU), and the simulator stops applying a command after 0.1 s.
controller_params=("use_sim_time:=$sim_time" required_command_subscribers:=2 required_monitor_subscribers:=1)
[ "$mode" != lockstep ] && controller_params+=(watchdog.state_age:=0.2 watchdog.wrench_age:=0.2)
# In lockstep the simulator waits for every command, and the controller waits for the reference
# that covers each state, however late the trajectory node is: the run is the same on a loaded machine.
[ "$mode" = lockstep ] && controller_params+=(watchdog.wait_for_reference:=true)
# On the wall clock the controller is a real-time process (docs/realtime.md); what the OS refuses
# is a warning in its log and on /diagnostics. No CPU affinity: this machine has no isolated CPU.
if [ "$mode" != lockstep ] && $realtime_process; then
  controller_params+=(realtime.priority:=80 realtime.lock_memory:=true realtime.idle_gc:=true realtime.loop_thread:=true)
fi
# A free-running "robot" presses and settles at the motion's initial point for a second before
# the motion starts (the reference holds it meanwhile), as one starts a real robot's motion.
settle=0.0
[ "$mode" = free_running ] && settle=1.0
trajectory_params=(required_subscribers:=2 "start_delay:=$settle")
# joint states: controller, trajectory (the motion starts at the first one), recorder; wrench:
# controller, recorder; /clock: the recorder (a free-running driver publishes none)
stop_time="$("$PY" -c "print($planned + $settle)")"
plant_params=("mode:=$mode" "stop_time:=$stop_time")
[ "$mode" != lockstep ] && plant_params+=(driver.command_timeout:=0.1)
# ... and the simulated robot runs as a robot's own controller does, at SCHED_FIFO (below the
# controller's 80), so that the other work on this machine does not delay its states either.
[ "$mode" != lockstep ] && $realtime_process && plant_params+=(driver.priority:=70)
[ -n "$jitter" ] && plant_params+=("driver.joint_state_jitter:=$jitter")
$sim_clock && plant_params+=(driver.publish_clock:=true)
if [ -n "$rate_sample_time" ]; then
  controller_params+=("sample_time:=$rate_sample_time")
  trajectory_params+=("sample_time:=$rate_sample_time")
  plant_params+=("sample_time:=$rate_sample_time" "driver.physics_rate:=$rate_physics"
    "driver.joint_state_rate:=$rate_state" "driver.wrench_rate:=$rate_wrench")
fi
[ -n "$engine" ] && plant_params+=("engine:=$engine")
plant_params+=(required_state_subscribers:=3 required_wrench_subscribers:=2 required_clock_subscribers:=1
  "startup_timeout:=$startup_timeout" "stats_output:=$out/plant_stats.json")

# ros_params NODE PARAM...: "-p PARAM" each, qualified with NODE when it is set.
ros_params() {
  local node="$1" param
  shift
  for param in "$@"; do
    ros_args+=(-p "${node:+$node:}$param")
  done
}

# Free running, the loop comes first: the simulated robot raises its own priority (driver.nice),
# and the recorder and the trajectory (which publishes a second ahead) yield to the controller.
# With the real-time options the controller and the robot run at SCHED_FIFO, ahead of any niceness;
# the trajectory is then left at normal priority: it feeds the controller, and beside one busy loop
# per core at niceness 5 it was once 0.78 s late with a horizon (the reference watchdog is 0.75 s).
background_nice=0
[ "$mode" = free_running ] && background_nice=5
trajectory_nice=$background_nice
[ "$mode" != lockstep ] && $realtime_process && trajectory_nice=0
if [ "$layout" = separate ]; then
  echo "starting the nodes ($mode mode, ${planned} s simulated; layout: separate, one process per node; logs in $out/logs)"
  plant_process=plant_sim
  recorder_log="$out/logs/recorder.log"
  ros_args=(--ros-args); ros_params "" "${recorder_params[@]}"
  NODE_NICE=$background_nice start_process recorder recorder "${ros_args[@]}"
  ros_args=(--ros-args --params-file "$scenario"); ros_params "" "${controller_params[@]}"
  start_process adaptive_controller adaptive_controller "${ros_args[@]}"
  ros_args=(--ros-args --params-file "$scenario"); ros_params "" "${trajectory_params[@]}"
  NODE_NICE=$trajectory_nice start_process trajectory trajectory "${ros_args[@]}"
  # The graph is ready for the plant once the recorder records every topic published so far.
  eval "$("$PY" -m adaptive_force_control_ros.interface.topic_names)"
  wanted=("$COMMAND_TOPIC" "$CONTROLLER_ESTIMATES_TOPIC" "$CONTROLLER_SIGNALS_TOPIC" "$REFERENCE_TOPIC")
  deadline=$((SECONDS + ${startup_timeout%.*}))
  while true; do
    if first_exited; then fail_process "$exited" "$exit_code"; fi
    missing=()
    for topic in "${wanted[@]}"; do
      grep -q "recording $topic " "$recorder_log" 2>/dev/null || missing+=("$topic")
    done
    [ ${#missing[@]} -eq 0 ] && break
    if [ $SECONDS -ge $deadline ]; then
      echo "error: the graph did not come up within ${startup_timeout} s: the recorder has not seen ${missing[*]}" >&2
      stop_all
      exit 1
    fi
    sleep 0.1
  done
  ros_args=(--ros-args --params-file "$scenario"); ros_params "" "${plant_params[@]}"
  start_process plant_sim plant_sim "${ros_args[@]}"
else
  # One process for the loop; the plant in it waits for its peers (the recorder too) before t = 0,
  # and the controller and the trajectory publish nothing before the recorder has subscribed.
  plant_process=composed_stack
  composed_nodes=(plant_sim trajectory adaptive_controller)
  if $recorder_in_process; then
    composed_nodes+=(recorder)
    echo "starting the nodes ($mode mode, ${planned} s simulated; layout: all-in-one, ${composed_nodes[*]} in one process; logs in $out/logs)"
  else
    echo "starting the nodes ($mode mode, ${planned} s simulated; layout: composed, ${composed_nodes[*]} in one process, the recorder in its own; logs in $out/logs)"
    ros_args=(--ros-args); ros_params "" "${recorder_params[@]}"
    NODE_NICE=$background_nice start_process recorder recorder "${ros_args[@]}"
  fi
  ros_args=(--ros-args --params-file "$scenario")
  $recorder_in_process && ros_params recorder "${recorder_params[@]}"
  ros_params adaptive_controller "${controller_params[@]}"
  ros_params trajectory "${trajectory_params[@]}"
  ros_params plant_sim "${plant_params[@]}"
  start_process composed_stack composed_stack --nodes "${composed_nodes[@]}" "${ros_args[@]}"
fi
plant_log="$out/logs/$plant_process.log"

# Progress in simulated time until the plant finishes; any node dying first is an error.
shown=""
plant_code=""
while [ -z "$plant_code" ]; do
  sleep 0.25
  line="$(grep -o 'sim time [0-9.]* / [0-9.]* s' "$plant_log" 2>/dev/null | tail -n 1 || true)"
  if [ -n "$line" ] && [ "$line" != "$shown" ]; then
    echo "  $line"
    shown="$line"
  fi
  while first_exited; do
    [ "$exited" = "$plant_process" ] || fail_process "$exited" "$exit_code"
    plant_code=$exit_code
  done
done
case "$plant_code" in
  0) echo "run complete: stopping the nodes" ;;
  3) echo "warning: the simulated plant ended the run early:" >&2
     grep -h "stopped the run" "$plant_log" | tail -n 1 | sed 's/^/    /' >&2 ;;
  *) fail_process "$plant_process" "$plant_code" ;;
esac
stop_all

echo "analysing $out/run.mcap (from the bag alone) ..."
analysis=("$PY" -m adaptive_force_control_ros.analysis.analyze_bag "$out/run.mcap" --out "$out" --duration "$planned"
  --scenario "$scenario")
$figures || analysis+=(--no-figures)
"${analysis[@]}"
echo "results in $out"
