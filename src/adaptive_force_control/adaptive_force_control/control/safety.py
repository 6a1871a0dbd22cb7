"""The safety supervisor: limits on what the law commands, contact checks, and the safe state.

One rule for every runner (in-process and the controller node), ROS-free:
  - the law's torque is rate-limited (where configured) and saturated at the per-joint
    torque limits (counted), or with ``torque_action = stop`` a torque beyond them is a fault;
  - contact faults: once the contact is established (lambda <= -contact_threshold), a
    lambda >= 0 is a loss of contact; |lambda| beyond the contact-force limit and |r_f|
    beyond the constraint tolerance are faults at any time;
  - any fault (these, or one the caller reports: a stale input, a failed law) puts the
    supervisor in the safe state: it outputs the safe torque the caller gives (zero, or
    the gravity torque) until ``resume_samples`` consecutive samples are free of faults
    (inputs fresh, the tool on the surface within the tolerance, the force within its
    limit); control resumes at the sample after the last of them. The safe torque
    releases the contact force on purpose, so entering the safe state re-arms the contact
    check as at the start: the law presses again from where it is, and a lambda >= 0
    counts as a loss only once it has.
The caller (supervised_control) freezes the controller's integrators while it is not
controlling, and brings the reference back smoothly when control resumes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from adaptive_force_control.compiled import kernel


class TorqueLimitAction(StrEnum):
    SATURATE = "saturate"  # clip to the limit and count
    STOP = "stop"  # a torque beyond the limit is a fault: safe state


class SafeTorque(StrEnum):
    ZERO = "zero"
    GRAVITY = "gravity"  # hold against gravity with the estimated parameters


class ContactState(StrEnum):
    NOT_YET = "not yet established"
    IN_CONTACT = "in contact"
    LOST = "lost"


@dataclass(frozen=True)
class SafetyLimits:
    torque: np.ndarray  # per joint (N m)
    torque_action: TorqueLimitAction
    torque_rate: np.ndarray  # per joint (N m/s); 0: no rate limit
    contact_force: float  # largest |lambda| (N)
    contact_threshold: float  # lambda <= -this establishes contact (N)
    constraint_tolerance: float  # largest |r_f| (m)
    resume_samples: int  # fault-free samples before control resumes

    def __post_init__(self) -> None:
        """The limits as float64 arrays and floats (what the compiled checks take)."""
        for name in ("torque", "torque_rate"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        for name in ("contact_force", "contact_threshold", "constraint_tolerance"):
            object.__setattr__(self, name, float(getattr(self, name)))


@dataclass(slots=True)
class SupervisedTorque:
    torque: np.ndarray  # what to command
    controlling: bool  # False: the safe torque
    limited: bool  # the law's torque was saturated or rate-limited
    entered: str | None = None  # the fault that started the safe state at this sample
    resumed: bool = False  # the safe state ends with this sample: control resumes at the next


@dataclass
class SafetyCounts:
    saturated: int = 0
    rate_limited: int = 0
    safe_samples: int = 0
    entries: dict[str, int] = field(default_factory=dict)  # safe-state entries by fault kind


#: what limited_torque says of the law's torque
TORQUE_OK, TORQUE_NOT_FINITE, TORQUE_BEYOND_LIMIT = 0, 1, 2


@kernel
def _clip(value: float, low: float, high: float) -> float:
    """min(max(value, low), high), as numpy.clip takes them."""
    value = value if value > low else low
    return value if value < high else high


@kernel
def limited_torque(
    law_torque: np.ndarray,
    previous: np.ndarray,
    has_previous: bool,
    torque_rate: np.ndarray,
    interval: float,
    torque_limit: np.ndarray,
    stop_beyond_limit: bool,
) -> tuple[np.ndarray, int, bool, bool]:
    """The law's torque rate-limited (from ``previous``, if it ``has_previous``; a rate of 0 is no limit)
    and then saturated at the limits; its status (TORQUE_NOT_FINITE, or TORQUE_BEYOND_LIMIT with
    ``stop_beyond_limit``), and whether the rate limit and the saturation changed it. Meaningful only
    for a finite torque."""
    n = law_torque.shape[0]
    status = TORQUE_OK
    for i in range(n):
        if not math.isfinite(law_torque[i]):
            status = TORQUE_NOT_FINITE
    if status == TORQUE_OK and stop_beyond_limit:
        for i in range(n):
            if abs(law_torque[i]) > torque_limit[i]:
                status = TORQUE_BEYOND_LIMIT
    torque = law_torque.copy()
    rate_limited = False
    rated = False
    for i in range(n):
        rated = rated or torque_rate[i] > 0.0
    if has_previous and rated:
        for i in range(n):
            step = torque_rate[i] * interval if torque_rate[i] > 0.0 else np.inf
            clipped = _clip(torque[i], previous[i] - step, previous[i] + step)
            rate_limited = rate_limited or clipped != torque[i]
            torque[i] = clipped
    saturated = False
    for i in range(n):
        clipped = _clip(torque[i], -torque_limit[i], torque_limit[i])
        saturated = saturated or clipped != torque[i]
        torque[i] = clipped
    return torque, status, rate_limited, saturated


@kernel
def contact_checks(
    normal_force: np.ndarray, constraint: np.ndarray, threshold: float, force_limit: float, tolerance: float
) -> tuple[bool, bool, bool, bool]:
    """Whether every lambda <= -threshold (pressing), some lambda >= 0 (released), some |lambda| >
    force_limit, and some |r_f| > tolerance."""
    pressing, released, too_hard, off_surface = True, False, False, False
    for i in range(normal_force.shape[0]):
        pressing = pressing and normal_force[i] <= -threshold
        released = released or normal_force[i] >= 0.0
        too_hard = too_hard or abs(normal_force[i]) > force_limit
    for i in range(constraint.shape[0]):
        off_surface = off_surface or abs(constraint[i]) > tolerance
    return pressing, released, too_hard, off_surface


def warm_up() -> None:
    """Load (or compile) the supervisor's kernels now, before a loop needs them: each once on zeros."""
    zeros = np.zeros(2)
    limited_torque(zeros, zeros, True, zeros, 0.0, zeros, False)
    contact_checks(zeros, zeros, 0.0, 0.0, 0.0)


class SafetySupervisor:
    """Limits and safe state over a sequence of samples (see the module's rule)."""

    def __init__(self, limits: SafetyLimits):
        self.limits = limits
        self.counts = SafetyCounts()
        self.contact = ContactState.NOT_YET
        self.fault: str | None = None  # why it is in the safe state (None: controlling)
        self.latest_fault: str | None = None  # the fault of the latest sample in the safe state
        self.clean_samples = 0
        self.previous: np.ndarray | None = None

    @property
    def controlling(self) -> bool:
        return self.fault is None

    def contact_fault(self, normal_force: np.ndarray, constraint: np.ndarray) -> tuple[str, str] | None:
        """(kind, sentence) of a contact fault at this sample, or None; tracks the contact state."""
        limits = self.limits
        pressing, released, too_hard, off_surface = contact_checks(
            normal_force, constraint, limits.contact_threshold, limits.contact_force, limits.constraint_tolerance
        )
        # while safe the safe torque releases the contact: the check is armed again once control resumes
        if self.fault is None:
            if self.contact is not ContactState.IN_CONTACT and pressing:
                self.contact = ContactState.IN_CONTACT
            elif self.contact is ContactState.IN_CONTACT and released:
                self.contact = ContactState.LOST
        if too_hard:
            return "contact_force", (
                f"contact force lambda = {np.round(normal_force, 3).tolist()} N beyond the limit "
                f"{limits.contact_force:g} N"
            )
        if off_surface:
            return "off_surface", (
                f"off the surface: r_f = {np.round(constraint, 6).tolist()} m beyond {limits.constraint_tolerance:g} m"
            )
        if self.contact is ContactState.LOST:
            return "contact_lost", f"contact lost: lambda = {np.round(normal_force, 3).tolist()} N (not pressing)"
        return None

    def supervise(
        self,
        law_torque: np.ndarray | None,
        faults: list[tuple[str, str]],
        safe_torque: Callable[[], np.ndarray],
        interval: float,
    ) -> SupervisedTorque:
        """This sample's command from the law's torque (None: the law could not run) and the faults
        found at this sample, each (kind, sentence); ``safe_torque`` is called only in the safe state."""
        limits = self.limits
        faults = list(faults)
        if law_torque is None:
            if not faults:
                faults.append(("law", "the law gave no torque"))
        else:
            law_torque = np.asarray(law_torque, dtype=np.float64)
            previous = self.previous is not None
            torque, status, rate_limited, saturated = limited_torque(
                law_torque,
                self.previous if previous else law_torque,
                previous,
                limits.torque_rate,
                float(interval),
                limits.torque,
                limits.torque_action is TorqueLimitAction.STOP,
            )
            if not faults and status == TORQUE_NOT_FINITE:
                faults.append(("law", f"the law gave a torque that is not finite ({law_torque.tolist()})"))
            if not faults and status == TORQUE_BEYOND_LIMIT:
                faults.append(
                    (
                        "torque_limit",
                        f"torque {np.round(law_torque, 3).tolist()} N m beyond the limits {limits.torque.tolist()} N m",
                    )
                )
        entered, resumed = None, False
        if self.fault is None and faults:
            self.enter_safe(*faults[0])
            entered = self.fault
        elif self.fault is not None:
            self.clean_samples = 0 if faults else self.clean_samples + 1
            self.latest_fault = faults[0][1] if faults else None
            if self.clean_samples >= limits.resume_samples:
                # the last safe sample: control resumes at the next one (from the safe torque)
                self.fault, resumed = None, True
        if self.fault is not None or resumed:
            self.counts.safe_samples += 1
            self.previous = np.array(safe_torque(), dtype=float)
            return SupervisedTorque(self.previous, False, False, entered, resumed)
        if rate_limited:
            self.counts.rate_limited += 1
        if saturated:
            self.counts.saturated += 1
        self.previous = torque
        return SupervisedTorque(torque, True, rate_limited or saturated)

    def enter_safe(self, kind: str, reason: str) -> bool:
        """Fault found outside a sample (a watchdog); True if this starts the safe state."""
        self.clean_samples = 0
        if self.fault is not None:
            return False
        self.fault = reason
        self.contact = ContactState.NOT_YET
        self.counts.entries[kind] = self.counts.entries.get(kind, 0) + 1
        return True
