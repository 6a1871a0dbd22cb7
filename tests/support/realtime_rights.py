"""A child process without real-time rights, for tests of the refusals (run in the child before exec)."""

from __future__ import annotations

import ctypes
import resource

#: Linux's capability numbers and prctl's PR_CAPBSET_DROP
CAP_IPC_LOCK, CAP_SYS_NICE, PR_CAPBSET_DROP = 14, 23, 24


def without_realtime_rights() -> None:
    """In the child before exec: no CAP_SYS_NICE nor CAP_IPC_LOCK (dropped from the bounding set, so
    that root loses them at exec), no real-time priority, 64 kB of locked memory."""
    libc = ctypes.CDLL(None, use_errno=True)
    for capability in (CAP_SYS_NICE, CAP_IPC_LOCK):
        if libc.prctl(PR_CAPBSET_DROP, capability, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    resource.setrlimit(resource.RLIMIT_MEMLOCK, (65536, 65536))
