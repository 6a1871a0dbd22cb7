"""The controller as a real-time process, through real DDS: its ``realtime.*`` options in effect (as the
OS reports them, from inside the node and from outside its process), refused ones a warning naming
the limit, the garbage collector's passes kept out of the steps, the loop on a thread of its own
(a parameter call answered while the loop's thread is busy) and the timing histograms on /diagnostics.

The runs are lockstep (the plant waits for each command, on simulated time): nothing here depends
on the machine's timing.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import SetBool

from support.paths import BASELINE, ROOT
from support.polling import poll_until
from support.realtime_rights import without_realtime_rights
from support.ros_probe import ProbeNode
from support.ros_processes import isolated_env, start_module, stop

#: the plant publishes /clock; the others follow it
PLANT_PARAMS = ["--ros-args", "--params-file", str(BASELINE)]
PARAMS = [*PLANT_PARAMS, "-p", "use_sim_time:=true"]
ALL_ON = [
    *("-p", "realtime.priority:=10"),
    *("-p", "realtime.cpus:='1'"),
    *("-p", "realtime.lock_memory:=true"),
    *("-p", "realtime.idle_gc:=true"),
    *("-p", "realtime.loop_thread:=true"),
]


class DiagnosticsProbe(ProbeNode):
    def __init__(self, domain: int):
        super().__init__("realtime_probe", domain)
        self.reports: list[tuple[int, str, dict[str, str]]] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 100)
        self.start()

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith("adaptive_controller"):
                self.reports.append((status.level[0], status.message, {kv.key: kv.value for kv in status.values}))

    def call(self, kind: type, name: str, request) -> object:
        client = self.node.create_client(kind, name)
        self.spin_until(client.service_is_ready, name)
        future = client.call_async(request)
        self.spin_until(future.done, f"the answer of {name}")
        return future.result()


def lockstep_run(tmp_path: Path, controller_args: list[str], preexec=None) -> tuple[DiagnosticsProbe, dict]:
    """Trajectory, controller and a lockstep plant for 2 s of simulated time; the probe, once the plant is
    done and one more report has come."""
    env = isolated_env()
    probe = DiagnosticsProbe(int(env["ROS_DOMAIN_ID"]))
    controller_log = (tmp_path / "controller.log").open("w")
    processes = {
        "controller": subprocess.Popen(
            [sys.executable, "-m", "adaptive_force_control_ros.nodes.controller_node", *PARAMS, *controller_args],
            env=env,
            stdout=controller_log,
            stderr=subprocess.STDOUT,
            cwd=ROOT,
            preexec_fn=preexec,
        ),
        "trajectory": start_module(
            "adaptive_force_control_ros.nodes.trajectory_node", PARAMS, env, tmp_path / "trajectory.log"
        ),
    }
    plant_args = [*PLANT_PARAMS, "-p", "stop_time:=2.0", "-p", "required_state_subscribers:=2"]
    processes["plant"] = start_module(
        "adaptive_force_control_ros.nodes.plant_sim_node", plant_args, env, tmp_path / "plant.log"
    )
    try:
        probe.spin_until(lambda: processes["plant"].poll() is not None, "the plant's 2 s", timeout=60)
        assert processes["plant"].returncode == 0, (tmp_path / "plant.log").read_text()
        seen = len(probe.reports)
        probe.spin_until(lambda: len(probe.reports) > seen, "a report after the run")
        outside = os_view(processes["controller"].pid)
    finally:
        codes = stop(*processes.values())
        probe.close()
    assert codes[0] == 0, (tmp_path / "controller.log").read_text()
    return probe, outside


def os_view(pid: int) -> dict:
    """What the OS says of a process from outside it: each thread's policy and affinity, VmLck."""
    tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    status = Path(f"/proc/{pid}/status").read_text().splitlines()
    locked = next(int(line.split()[1]) for line in status if line.startswith("VmLck:"))
    return {
        "policies": {os.sched_getscheduler(t) for t in tids},
        "cpus": {frozenset(os.sched_getaffinity(t)) for t in tids},
        "locked_kb": locked,
    }


def check_histograms(values: dict[str, str]) -> int:
    """The histograms: bins adding up to the count, p50 <= p99 <= max; the latency count returned."""
    for name in ("latency_s", "processing_s", "period_s"):
        key = f"histogram.{name}"
        bins = [int(part.split(":")[1]) for part in values[f"{key}.bins_ms"].split()]
        assert sum(bins) == int(values[f"{key}.count"]), values[f"{key}.bins_ms"]
        assert float(values[f"{key}.p50"]) <= float(values[f"{key}.p99"]) <= float(values[f"{key}.max"])
    latency_count = int(values["histogram.latency_s.count"])
    assert int(values["histogram.period_s.count"]) == latency_count - 1
    return latency_count


def test_granted_options_are_in_effect_and_no_collection_lands_in_a_step(tmp_path):
    probe, outside = lockstep_run(tmp_path, ALL_ON)
    _, message, values = probe.reports[-1]
    assert "refused" not in message
    for option in ("priority", "cpus", "lock_memory"):
        assert values[f"realtime.{option}"] == "on", values[f"realtime.{option}.detail"]
    assert values["realtime.loop_thread"] == "on"
    for thread in ("loop", "services"):  # as the node's threads read it themselves
        assert values[f"threads.{thread}.scheduler"] == "SCHED_FIFO" and values[f"threads.{thread}.priority"] == "10"
        assert values[f"threads.{thread}.cpus"] == "1"
    assert values["threads.loop.tid"] != values["threads.services.tid"]
    assert outside["policies"] == {os.SCHED_FIFO} and outside["cpus"] == {frozenset({1})}
    assert outside["locked_kb"] > 10_000 and int(values["realtime.locked_kb"]) > 10_000
    assert values["gc.enabled"] == "False" and int(values["gc.frozen_objects"]) > 10_000
    # every pass of the collector was one of the loop's own, between steps
    assert int(values["gc.idle_collections"]) > 0 and values["gc.collections_in_step"] == "0"
    assert values["gc.collections_between_steps"] == values["gc.idle_collections"]
    assert check_histograms(values) > 300  # 400 states in 2 s at 200 Hz


def test_by_default_no_option_is_on_and_the_collector_runs_where_it_will(tmp_path):
    probe, outside = lockstep_run(tmp_path, [])
    _, message, values = probe.reports[-1]
    assert "refused" not in message
    assert [values[f"realtime.{o}"] for o in ("priority", "cpus", "lock_memory", "loop_thread")] == ["off"] * 4
    assert values["threads.loop.tid"] == values["threads.services.tid"]
    assert outside["policies"] == {os.SCHED_OTHER} and outside["locked_kb"] == 0
    assert values["gc.enabled"] == "True" and values["gc.idle_collections"] == "0"
    assert int(values["gc.collections_in_step"]) + int(values["gc.collections_between_steps"]) > 0  # CPython's
    assert check_histograms(values) > 300


def test_refused_options_are_warnings_naming_the_limit_and_the_loop_runs_on(tmp_path):
    args = [*ALL_ON[:2], "-p", "realtime.cpus:='7'", *ALL_ON[4:]]  # CPU 7: not on this machine's 2 cores
    probe, outside = lockstep_run(tmp_path, args, preexec=without_realtime_rights)
    level, message, values = probe.reports[-1]
    assert level >= 1 and "refused by the OS: realtime.priority, realtime.cpus, realtime.lock_memory" in message
    assert values["realtime.priority"] == "refused"
    assert "RLIMIT_RTPRIO is 0" in values["realtime.priority.detail"]
    assert "ulimit -r 10" in values["realtime.priority.detail"] and "rtprio" in values["realtime.priority.detail"]
    assert values["realtime.cpus"] == "refused" and "isolcpus" in values["realtime.cpus.detail"]
    assert values["realtime.lock_memory"] == "refused"
    assert "RLIMIT_MEMLOCK is 64 kB" in values["realtime.lock_memory.detail"]
    assert "memlock" in values["realtime.lock_memory.detail"]
    assert outside["policies"] == {os.SCHED_OTHER} and outside["locked_kb"] == 0
    assert values["gc.enabled"] == "False" and values["realtime.loop_thread"] == "on"  # the others stay on
    assert check_histograms(values) > 300
    log = (tmp_path / "controller.log").read_text()
    for option in ("priority", "cpus", "lock_memory"):
        warnings = [line for line in log.splitlines() if f"realtime.{option}: " in line]
        assert len(warnings) == 1 and warnings[0].startswith("[WARN]"), warnings


#: the controller with its loop's thread kept busy: every call of compute (the 0.02 s timer's first)
#: holds that thread until the node stops; it prints the thread's id first
BUSY_LOOP_CONTROLLER = """
import threading, time
from adaptive_force_control_ros.nodes import controller_node

def busy(node):
    print(f"loop thread busy: {threading.get_native_id()}", flush=True)
    while not node.process.thread.stopping:
        time.sleep(0.01)

controller_node.ControllerNode.compute = busy
raise SystemExit(controller_node.main())
"""


def test_a_parameter_call_is_answered_while_the_loop_thread_is_busy(tmp_path):
    env = isolated_env()
    log = tmp_path / "controller.log"
    args = [*PARAMS, "-p", "realtime.loop_thread:=true"]
    with log.open("w") as handle:
        controller = subprocess.Popen(
            [sys.executable, "-c", BUSY_LOOP_CONTROLLER, *args], env=env, stdout=handle, stderr=subprocess.STDOUT
        )
    probe = DiagnosticsProbe(int(env["ROS_DOMAIN_ID"]))
    try:
        poll_until(lambda: "loop thread busy" in log.read_text(), "the loop thread's first call", 60)
        busy_tid = log.read_text().split("loop thread busy: ")[1].split()[0]
        started = time.monotonic()
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[0.03])
        request = SetParameters.Request(parameters=[Parameter(name="force_gain", value=value)])
        answer = probe.call(SetParameters, "/adaptive_controller/set_parameters", request)
        assert answer.results[0].successful, answer.results[0].reason
        frozen = probe.call(SetBool, "/adaptive_controller/freeze_adaptation", SetBool.Request(data=True))
        assert frozen.success
        seen = len(probe.reports)
        probe.spin_until(lambda: len(probe.reports) > seen, "a report while the loop is busy")
    finally:
        stop(controller)
        probe.close()
    _, _, values = probe.reports[-1]
    assert values["threads.loop.tid"] == busy_tid != values["threads.services.tid"]
    print(f"answered {time.monotonic() - started:.3f} s into the busy loop")
    assert "parameters applied from the next sample" in log.read_text()
