"""The controller process's real-time options at the OS level (no ROS): SCHED_FIFO, CPU affinity, locked
memory and the garbage collector moved out of the loop's steps (docs/realtime.md).

An option the OS refuses is never a failure: its outcome is "refused" with a warning that names the
limit to raise, and the process runs on without it.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import gc
import os
import resource
import threading
import time
from dataclasses import dataclass
from typing import Any

from adaptive_force_control.configuration.realtime_schema import parse_cpu_list

MCL_CURRENT, MCL_FUTURE = 1, 2


@dataclass(frozen=True)
class RealtimeOptions:
    priority: int  # SCHED_FIFO priority, 0: off
    cpus: tuple[int, ...]  # (): no affinity
    lock_memory: bool
    idle_gc: bool
    loop_thread: bool

    @classmethod
    def from_parameters(cls, params: dict[str, Any]) -> RealtimeOptions:
        return cls(
            priority=params["realtime.priority"],
            cpus=parse_cpu_list(params["realtime.cpus"]),
            lock_memory=params["realtime.lock_memory"],
            idle_gc=params["realtime.idle_gc"],
            loop_thread=params["realtime.loop_thread"],
        )


@dataclass(frozen=True)
class Outcome:
    """One option's state: "off", "on" or "refused"; ``detail`` says what is in effect, or the warning."""

    option: str
    state: str
    detail: str


def process_threads() -> list[int]:
    """The thread ids of this process (Linux: /proc/self/task)."""
    return [int(tid) for tid in os.listdir("/proc/self/task")]


def set_fifo(priority: int, who: str = "the loop") -> Outcome:
    """Every thread of the process (the DDS middleware's too) at SCHED_FIFO ``priority``; threads started
    later inherit it. ``who`` runs on at normal priority if it is refused (named in the warning)."""
    if priority == 0:
        return Outcome("priority", "off", "SCHED_OTHER (realtime.priority = 0)")
    try:
        for tid in process_threads():
            with contextlib.suppress(ProcessLookupError):  # a thread that ended meanwhile
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as error:
        soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
        return Outcome(
            "priority",
            "refused",
            f"SCHED_FIFO priority {priority} refused ({error.strerror}): the real-time priority limit "
            f"RLIMIT_RTPRIO is {soft}; raise rtprio to at least {priority} (`ulimit -r {priority}`, or "
            f"'@realtime - rtprio {priority}' in /etc/security/limits.conf) or grant CAP_SYS_NICE; "
            f"{who} runs at normal priority",
        )
    return Outcome("priority", "on", f"SCHED_FIFO priority {priority}, every thread")


def set_affinity(cpus: tuple[int, ...]) -> Outcome:
    """Every thread of the process on ``cpus``; threads started later inherit it."""
    if not cpus:
        return Outcome("cpus", "off", f"any CPU of {sorted(os.sched_getaffinity(0))}")
    allowed = sorted(os.sched_getaffinity(0))
    try:
        for tid in process_threads():
            with contextlib.suppress(ProcessLookupError):
                os.sched_setaffinity(tid, cpus)
    except OSError as error:
        return Outcome(
            "cpus",
            "refused",
            f"CPU affinity {list(cpus)} refused ({error.strerror}): this process may run on CPUs {allowed} "
            "(its cgroup's cpuset and the CPUs online); name CPUs among those, e.g. one isolated with "
            "isolcpus= on the kernel command line",
        )
    return Outcome("cpus", "on", f"CPUs {list(cpus)}")


def lock_memory(wanted: bool) -> Outcome:
    """mlockall(MCL_CURRENT | MCL_FUTURE): every page resident now and later, so no step waits on a fault."""
    if not wanted:
        return Outcome("lock_memory", "off", "pages may be paged out")
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        code = ctypes.get_errno()
        soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
        limit = "unlimited" if soft == resource.RLIM_INFINITY else f"{soft // 1024} kB"
        return Outcome(
            "lock_memory",
            "refused",
            f"mlockall refused ({errno.errorcode.get(code, code)}: {os.strerror(code)}): the locked-memory limit "
            f"RLIMIT_MEMLOCK is {limit}, the process has {resident_kb()} kB resident; raise memlock "
            "(`ulimit -l unlimited`, or '@realtime - memlock unlimited' in /etc/security/limits.conf) or "
            "grant CAP_IPC_LOCK; memory stays unlocked",
        )
    return Outcome("lock_memory", "on", f"mlockall(MCL_CURRENT | MCL_FUTURE), {locked_kb()} kB locked")


def status_kb(field: str) -> int:
    """A /proc/self/status figure in kB (VmLck, VmRSS)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise LookupError(f"/proc/self/status has no {field}")


def locked_kb() -> int:
    return status_kb("VmLck")


def resident_kb() -> int:
    return status_kb("VmRSS")


def apply_process_options(options: RealtimeOptions) -> list[Outcome]:
    """The OS-level options, each on its own (one refused does not stop the others)."""
    return [set_fifo(options.priority), set_affinity(options.cpus), lock_memory(options.lock_memory)]


def thread_state(native_id: int | None = None) -> dict[str, object]:
    """A thread's scheduling as the OS reports it (``native_id``: its Linux thread id; None: the calling one)."""
    tid = threading.get_native_id() if native_id is None else native_id
    policy = os.sched_getscheduler(tid)
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}
    return {
        "tid": tid,
        "scheduler": names.get(policy, str(policy)),
        "priority": os.sched_getparam(tid).sched_priority,
        "cpus": ",".join(str(cpu) for cpu in sorted(os.sched_getaffinity(tid))),
    }


class GarbageCollection:
    """Where the collector's passes land: counted inside a step or outside; with ``idle``, the collector
    is frozen (everything allocated at start-up never scanned again) and disabled, and the loop runs
    the collection CPython would have run when it is idle (``collect_if_due`` between samples).

    The loop brackets each step with ``stepping = True`` / ``False``; a pass that starts while it is
    True counts in ``in_step``.
    """

    def __init__(self, idle: bool):
        self.idle = idle
        self.stepping = False
        self.in_step = 0
        self.outside = 0
        self.idle_collections = 0
        self.longest_idle_s = 0.0
        gc.callbacks.append(self.on_collection)
        if idle:
            gc.freeze()
            gc.disable()
        # counted once: gc.get_freeze_count() walks the whole permanent generation with the GIL held
        # (1 ms for the controller's 45 000 objects, which the loop's thread then waits for)
        self.frozen_objects = gc.get_freeze_count()

    def on_collection(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            if self.stepping:
                self.in_step += 1
            else:
                self.outside += 1

    def collect_if_due(self) -> None:
        """Between samples: the oldest generation whose count has reached its threshold, collected now
        (one C call and a comparison when none has)."""
        if not self.idle:
            return
        counts = gc.get_count()
        thresholds = gc.get_threshold()
        if counts[0] < thresholds[0]:
            return
        generation = 2 if counts[2] >= thresholds[2] else 1 if counts[1] >= thresholds[1] else 0
        started = time.perf_counter()
        gc.collect(generation)
        self.longest_idle_s = max(self.longest_idle_s, time.perf_counter() - started)
        self.idle_collections += 1

    def close(self) -> None:
        gc.callbacks.remove(self.on_collection)
        if self.idle:
            gc.enable()
            gc.unfreeze()

    def values(self) -> dict[str, object]:
        return {
            "gc.enabled": gc.isenabled(),
            "gc.frozen_objects": self.frozen_objects,
            "gc.collections_in_step": self.in_step,
            "gc.collections_between_steps": self.outside,
            "gc.idle_collections": self.idle_collections,
            "gc.longest_idle_collection_s": self.longest_idle_s,
        }
