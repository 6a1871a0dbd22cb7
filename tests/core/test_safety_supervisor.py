"""The safety supervisor (ROS-free) and its use in the in-process loop.

Unit tests drive the supervisor sample by sample through supervised_control.SupervisedController
with a stand-in controller (it returns a set torque and records discarded rates), so the sample
where the safe state starts and where control resumes can be counted. In-process tests run
whole scenarios.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from adaptive_force_control.configuration.controller_builders import (
    apply_runtime_settings,
    build_controller,
    build_input_limits,
    build_safety_limits,
)
from adaptive_force_control.configuration.controller_schema import CONTROLLER_SCHEMA, RUNTIME_PARAMETERS
from adaptive_force_control.configuration.parameters import ConfigError
from adaptive_force_control.configuration.robot_builders import build_model, build_surface
from adaptive_force_control.configuration.scenario import load_scenario, override_scenario
from adaptive_force_control.control.safety import (
    ContactState,
    SafeTorque,
    SafetyLimits,
    SafetySupervisor,
    TorqueLimitAction,
)
from adaptive_force_control.control.supervised_control import SupervisedController
from adaptive_force_control.runners import experiment
from support.paths import SCENARIOS

INTERVAL = 1.0 / 64  # with rate 64 N m/s one sample may change the torque by exactly 1 N m
SAFE = np.array([0.5, -0.25])
PRESSING, TOUCHING, OFF = np.array([-5.0]), np.array([-0.5]), np.array([0.0])
ON_SURFACE = np.array([0.0])
LAW = np.array([1.0, 2.0])


def limits(**changes):
    """Torque limits (10, 5) N m saturating, no rate limit, contact at lambda <= -1 N, 3 samples to resume."""
    values = {
        "torque": np.array([10.0, 5.0]),
        "torque_action": TorqueLimitAction.SATURATE,
        "torque_rate": np.zeros(2),
        "contact_force": 100.0,
        "contact_threshold": 1.0,
        "constraint_tolerance": 0.01,
        "resume_samples": 3,
    }
    return SafetyLimits(**{**values, **changes})


class StandInController:
    """Gives the output it is set to and records which samples had their pending rates discarded."""

    sample_time = INTERVAL

    def __init__(self):
        self.discards = 0
        self.output = None
        self.parameter_estimate = np.zeros(3)

    def step(self, measurement, reference, interval):
        return self.output

    def discard_pending_rates(self):
        self.discards += 1


#: the safe torque comes from the stand-in model's gravity, so that it differs from zero and from LAW
STAND_IN_MODEL = SimpleNamespace(dof=2, gravity=lambda q, beta: SAFE)


def sample(supervisor, controller, normal_force=PRESSING, constraint=ON_SURFACE, torque=LAW, faults=None):
    """One sample through the SupervisedController (no blend on resuming: the stand-ins have no reference)."""
    controller.output = SimpleNamespace(
        torque=torque, signals=SimpleNamespace(normal_force=normal_force, constraint=constraint)
    )
    supervised = SupervisedController(controller, supervisor, STAND_IN_MODEL, SafeTorque.GRAVITY, 0.0)
    measurement, reference = SimpleNamespace(position=np.zeros(2)), SimpleNamespace(time=0.0)
    return supervised.step(measurement, reference, INTERVAL, faults).command


def run_forces(supervisor, controller, forces, constraints=None):
    """The supervised commands for a sequence of lambda (and r_f) values."""
    constraints = constraints or [ON_SURFACE] * len(forces)
    return [sample(supervisor, controller, force, r_f) for force, r_f in zip(forces, constraints, strict=True)]


# ------------------------------------------------------------------ torque limits
def test_saturation_clips_exactly_to_the_limit_and_counts():
    """A torque beyond +-limit is clipped to exactly +-limit and counted; one at or within the limit
    passes unchanged and uncounted."""
    supervisor = SafetySupervisor(limits())
    clipped = supervisor.supervise(np.array([12.0, -7.0]), [], lambda: SAFE, INTERVAL)
    assert clipped.torque.tolist() == [10.0, -5.0]
    assert clipped.limited
    assert clipped.controlling
    for torque in ([10.0, -5.0], [-3.0, 4.5]):
        command = supervisor.supervise(np.array(torque), [], lambda: SAFE, INTERVAL)
        assert command.torque.tolist() == torque
        assert not command.limited
    supervisor.supervise(np.array([0.0, 1e300]), [], lambda: SAFE, INTERVAL)
    assert supervisor.counts.saturated == 2
    assert supervisor.controlling


def test_stop_action_enters_the_safe_state_with_the_safe_torque():
    """With torque_action = stop a torque within the limits passes, one beyond them starts the safe
    state: the safe torque is commanded and the entry counted under torque_limit."""
    supervisor = SafetySupervisor(limits(torque_action=TorqueLimitAction.STOP))
    assert supervisor.supervise(np.array([10.0, -5.0]), [], lambda: SAFE, INTERVAL).torque.tolist() == [10.0, -5.0]
    command = supervisor.supervise(np.array([10.0, -5.5]), [], lambda: SAFE, INTERVAL)
    assert not command.controlling
    assert command.torque.tolist() == SAFE.tolist()
    assert "beyond the limits" in command.entered
    assert supervisor.counts.entries == {"torque_limit": 1}
    assert supervisor.counts.saturated == 0
    assert supervisor.counts.safe_samples == 1


def test_rate_limit_bounds_the_change_per_sample_exactly():
    """|tau_k - tau_{k-1}| <= rate x interval: a larger step ends exactly rate x interval from the previous
    torque; a joint with rate 0 is not limited; the first sample has no previous torque to limit from."""
    supervisor = SafetySupervisor(limits(torque_rate=np.array([64.0, 0.0])))
    laws = [[8.0, 0.0], [9.5, 4.0], [3.0, -4.0], [3.0, -4.0], [7.25, 5.0], [20.0, 5.0]]
    commanded = [supervisor.supervise(np.array(law), [], lambda: SAFE, INTERVAL).torque.tolist() for law in laws]
    assert commanded == [[8.0, 0.0], [9.0, 4.0], [8.0, -4.0], [7.0, -4.0], [7.25, 5.0], [8.25, 5.0]]
    assert supervisor.counts.rate_limited == 4
    assert supervisor.counts.saturated == 0


def test_rate_limit_then_saturation():
    """A rate-limited torque beyond the limit is saturated too (both counted)."""
    supervisor = SafetySupervisor(limits(torque_rate=np.array([64.0, 64.0])))
    supervisor.supervise(np.array([9.5, 0.0]), [], lambda: SAFE, INTERVAL)
    assert supervisor.supervise(np.array([20.0, 0.5]), [], lambda: SAFE, INTERVAL).torque.tolist() == [10.0, 0.5]
    assert (supervisor.counts.rate_limited, supervisor.counts.saturated) == (1, 1)


@pytest.mark.parametrize("entry", ["watchdog", "sample"])
def test_resumed_control_is_rate_limited_from_the_safe_torque(entry):
    """The safe state ends with a sample that still commands the safe torque; at the next the torque moves
    at most rate x interval from it, whether the safe state began at a sample or by enter_safe (a watchdog)."""
    supervisor = SafetySupervisor(limits(torque_rate=np.array([64.0, 64.0]), resume_samples=1))
    supervisor.supervise(np.array([4.0, 4.0]), [], lambda: SAFE, INTERVAL)
    if entry == "watchdog":
        supervisor.enter_safe("stale_state", "no joint state")
    else:
        supervisor.supervise(np.array([4.0, 4.0]), [("stale_wrench", "no wrench")], lambda: SAFE, INTERVAL)
    last_safe = supervisor.supervise(np.array([4.0, 4.0]), [], lambda: SAFE, INTERVAL)
    assert last_safe.resumed and not last_safe.controlling and last_safe.torque.tolist() == SAFE.tolist()
    first = supervisor.supervise(np.array([4.0, 4.0]), [], lambda: SAFE, INTERVAL)
    assert first.controlling
    assert first.torque.tolist() == [1.5, 0.75]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_law_torque_enters_the_safe_state(bad):
    """A law torque that is not finite is never commanded: safe torque, entry counted under law."""
    supervisor = SafetySupervisor(limits())
    command = supervisor.supervise(np.array([1.0, bad]), [], lambda: SAFE, INTERVAL)
    assert not command.controlling
    assert command.torque.tolist() == SAFE.tolist()
    assert "not finite" in command.entered
    assert supervisor.counts.entries == {"law": 1}


def test_missing_law_torque_enters_the_safe_state():
    """No law torque (the law could not run) is a law fault."""
    supervisor = SafetySupervisor(limits())
    command = supervisor.supervise(None, [], lambda: SAFE, INTERVAL)
    assert command.entered == "the law gave no torque"
    assert supervisor.counts.entries == {"law": 1}


# ------------------------------------------------------------------ contact
def test_contact_is_only_lost_after_it_was_established():
    """lambda(0) = 0 and light touches before contact are no fault; lambda <= -threshold establishes
    contact, a light touch keeps it, lambda >= 0 loses it (a fault until lambda <= -threshold again)."""
    supervisor = SafetySupervisor(limits())
    states = []
    faults = []
    for force in (OFF, TOUCHING, np.array([-1.0]), TOUCHING, OFF, TOUCHING, np.array([-1.0])):
        fault = supervisor.contact_fault(force, ON_SURFACE)
        states.append(supervisor.contact)
        faults.append(None if fault is None else fault[0])
    not_yet, in_contact, lost = ContactState.NOT_YET, ContactState.IN_CONTACT, ContactState.LOST
    assert states == [not_yet, not_yet, in_contact, in_contact, lost, lost, in_contact]
    assert faults == [None, None, None, None, "contact_lost", "contact_lost", None]


def test_contact_loss_safe_state_and_resumption_sample():
    """lambda >= 0 after contact starts the safe state (rates discarded, safe torque); the safe state
    re-arms the contact check (its torque releases the force on purpose), so the samples after it are
    clean while the tool stays on the surface; the resume_samples-th of them ends the safe state, and
    control resumes at the next."""
    supervisor, controller = SafetySupervisor(limits()), StandInController()
    forces = [OFF, PRESSING, PRESSING, np.array([1e-9]), TOUCHING, OFF, PRESSING, PRESSING, PRESSING]
    commands = run_forces(supervisor, controller, forces)
    assert [c.controlling for c in commands] == [True, True, True, False, False, False, False, True, True]
    assert [i for i, c in enumerate(commands) if c.entered] == [3]
    assert "contact lost" in commands[3].entered
    assert [i for i, c in enumerate(commands) if c.resumed] == [6]
    assert all(c.torque.tolist() == SAFE.tolist() for c in commands[3:7])
    assert all(c.torque.tolist() == LAW.tolist() for c in commands[7:])
    assert controller.discards == 4
    assert supervisor.counts.safe_samples == 4
    assert supervisor.counts.entries == {"contact_lost": 1}
    assert supervisor.contact is ContactState.IN_CONTACT  # pressing again after the resumption


def test_a_fault_during_the_resume_count_restarts_it():
    """Two clean samples, then a fault (off the surface) while in the safe state: the count starts
    again, so the third clean sample after that fault ends the safe state; the entry is counted once."""
    supervisor, controller = SafetySupervisor(limits()), StandInController()
    forces = [PRESSING, OFF] + [PRESSING] * 7
    constraints = [ON_SURFACE] * 4 + [np.array([-0.02])] + [ON_SURFACE] * 4
    commands = run_forces(supervisor, controller, forces, constraints)
    assert [c.controlling for c in commands] == [True, False, False, False, False, False, False, False, True]
    assert [i for i, c in enumerate(commands) if c.resumed] == [7]
    assert supervisor.counts.entries == {"contact_lost": 1}


@pytest.mark.parametrize("force", [-100.0, 100.0])
def test_contact_force_limit_is_a_fault_at_any_time(force):
    """|lambda| = contact_force is allowed; beyond it is a contact_force fault, before contact too."""
    supervisor = SafetySupervisor(limits())
    assert supervisor.contact_fault(np.array([force]), ON_SURFACE) is None
    supervisor = SafetySupervisor(limits())
    kind, sentence = supervisor.contact_fault(np.array([np.nextafter(force, 2 * force)]), ON_SURFACE)
    assert kind == "contact_force"
    assert "beyond the limit 100 N" in sentence


@pytest.mark.parametrize("constraint", [-0.01, 0.01])
def test_off_surface_tolerance(constraint):
    """|r_f| = constraint_tolerance is allowed; beyond it is an off_surface fault."""
    supervisor = SafetySupervisor(limits())
    assert supervisor.contact_fault(OFF, np.array([constraint])) is None
    kind, sentence = supervisor.contact_fault(OFF, np.array([np.nextafter(constraint, 2 * constraint)]))
    assert kind == "off_surface"
    assert "beyond 0.01 m" in sentence


def test_off_surface_enters_the_safe_state_through_supervise():
    """A caller sees the off-surface fault as the entry of the safe state."""
    supervisor, controller = SafetySupervisor(limits()), StandInController()
    command = sample(supervisor, controller, constraint=np.array([0.5]))
    assert "off the surface" in command.entered
    assert controller.discards == 1


def test_caller_faults_and_watchdog_entries():
    """A fault the caller reports starts the safe state under its kind; enter_safe (a watchdog) starts it
    only once, restarts the resume count, and control resumes after resume_samples clean samples."""
    supervisor, controller = SafetySupervisor(limits()), StandInController()
    command = sample(supervisor, controller, faults=[("stale_wrench", "no wrench"), ("stale_state", "no state")])
    assert command.entered == "no wrench"
    assert supervisor.enter_safe("stale_state", "no state") is False
    sample(supervisor, controller)
    sample(supervisor, controller)
    assert supervisor.enter_safe("stale_state", "no state") is False
    assert [sample(supervisor, controller).controlling for _ in range(4)] == [False, False, False, True]
    assert supervisor.enter_safe("stale_state", "no state") is True
    assert supervisor.fault == "no state"
    assert supervisor.counts.entries == {"stale_wrench": 1, "stale_state": 1}


# ------------------------------------------------------------------ scenario builders
def baseline():
    return load_scenario(SCENARIOS / "baseline.yaml")


def test_safety_and_input_limits_are_built_from_their_parameters():
    """Each limits.*, safety.* and validation.* parameter lands in its own field."""
    controller = {
        "limits.torque": [11.0, 12.0],
        "limits.torque_action": "stop",
        "limits.torque_rate": [13.0, 0.0],
        "limits.contact_force": 14.0,
        "limits.contact_threshold": 1.5,
        "limits.constraint_tolerance": 0.016,
        "safety.resume_samples": 17,
        "validation.max_joint_position": 18.0,
        "validation.max_joint_speed": 19.0,
        "validation.max_force": 20.0,
        "validation.max_stamp_lead": 0.21,
        "validation.max_stamp_age": 2.2,
    }
    params = override_scenario(baseline(), {"controller": controller}).controller
    safety = build_safety_limits(params)
    assert safety.torque.tolist() == [11.0, 12.0]
    assert safety.torque_action is TorqueLimitAction.STOP
    assert safety.torque_rate.tolist() == [13.0, 0.0]
    assert (safety.contact_force, safety.contact_threshold, safety.constraint_tolerance) == (14.0, 1.5, 0.016)
    assert safety.resume_samples == 17
    inputs = build_input_limits(params)
    assert (inputs.max_joint_position, inputs.max_joint_speed, inputs.max_force) == (18.0, 19.0, 20.0)
    assert (inputs.max_stamp_lead, inputs.max_stamp_age) == (0.21, 2.2)


@pytest.mark.parametrize(
    "change",
    [
        {"limits.torque": [10.0]},
        {"limits.torque": [10.0, -1.0]},
        {"limits.torque_rate": [1.0, 1.0, 1.0]},
        {"limits.torque_action": "clip"},
        {"safety.resume_samples": 0},
        {"safety.safe_torque": "hold"},
    ],
)
def test_bad_safety_parameters_are_refused(change):
    """Wrong lengths, negative limits, unknown actions and zero resume samples are configuration errors."""
    with pytest.raises(ConfigError, match=next(iter(change))):
        override_scenario(baseline(), {"controller": change})


def test_safe_torque_is_zero_or_the_estimated_gravity():
    """safety.safe_torque = zero gives zeros; gravity gives g(q) with the estimated parameters."""
    model = SimpleNamespace(dof=2, gravity=lambda q, beta: q * beta[:2])
    controller = SimpleNamespace(parameter_estimate=np.array([0.5, -1.0, 7.0]))
    q = np.array([2.0, 3.0])
    zero = SupervisedController(controller, SafetySupervisor(limits()), model, SafeTorque.ZERO, 1.0)
    gravity = SupervisedController(controller, SafetySupervisor(limits()), model, SafeTorque.GRAVITY, 1.0)
    assert zero.safe_torque(q).tolist() == [0.0, 0.0]
    assert gravity.safe_torque(q).tolist() == [1.0, -3.0]


def test_runtime_parameters_cover_the_safety_groups_and_nothing_structural():
    """Every limits/safety/watchdog/validation parameter applies at run time; structural ones do not;
    every run-time name is a controller parameter."""
    grouped = {
        name for name in CONTROLLER_SCHEMA if name.split(".")[0] in ("limits", "safety", "watchdog", "validation")
    }
    assert len(grouped) == 18
    assert grouped <= RUNTIME_PARAMETERS
    assert set(RUNTIME_PARAMETERS) <= set(CONTROLLER_SCHEMA)
    for structural in ("initial_parameters", "estimated_parameters", "friction_compensation", "state_queue_depth"):
        assert structural not in RUNTIME_PARAMETERS


def test_apply_runtime_settings_sets_gains_adaptation_and_projects_the_estimate():
    """New gains and adaptation take effect, and a new upper bound projects beta_hat onto it at once."""
    scenario = baseline()
    model, surface = build_model(scenario.plant), build_surface(scenario.plant)
    controller = build_controller(scenario.controller, model, surface)
    controller.parameter_estimate = np.array([0.5, 0.18, 1.8])
    params = {
        **scenario.controller,
        "force_gain": [0.03],
        "adaptation": False,
        "parameter_upper_bound": [0.4, np.inf, np.inf],
    }
    apply_runtime_settings(controller, params)
    assert controller.gains.force_gain.tolist() == [0.03]
    assert controller.adaptation is False
    assert controller.parameter_estimate.tolist() == [0.4, 0.18, 1.8]


# ------------------------------------------------------------------ in-process loop
HUGE = {
    "limits.torque": [1e12, 1e12],
    "limits.contact_force": 1e12,
    "limits.contact_threshold": 1e12,  # contact is never established, so never lost
    "limits.constraint_tolerance": 1e12,
}


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda path: path.stem)
def test_default_limits_leave_the_shipped_scenarios_unchanged(path):
    """With the default limits every shipped scenario runs bit for bit as with limits that never act."""
    scenario = load_scenario(path)
    with_defaults = experiment.run(scenario)
    huge = {**HUGE, "limits.torque": [1e12] * len(scenario.controller["joints"])}
    unlimited = experiment.run(override_scenario(scenario, {"controller": huge}))
    assert (with_defaults.termination, with_defaults.message) == (unlimited.termination, unlimited.message)
    for name, values in with_defaults.series.items():
        np.testing.assert_array_equal(values, unlimited.series[name], err_msg=name)


def test_low_torque_limit_saturates_and_the_run_completes():
    """Limits (10, 4) N m below the baseline's peaks: the recorded torque reaches but never exceeds
    them and the run completes."""
    limit = np.array([10.0, 4.0])
    result = experiment.run(override_scenario(baseline(), {"controller": {"limits.torque": limit.tolist()}}))
    assert result.termination == "completed"
    torque = result.series["torque"]
    assert np.all(np.abs(torque) <= limit)
    assert np.all(np.any(np.abs(torque) == limit, axis=0))


def test_rate_limit_bounds_the_recorded_torque_steps():
    """limits.torque_rate = 64 N m/s: no two consecutive recorded torques differ by more than
    64 N m/s x T (up to rounding of the subtraction), the bound is reached, and the run completes."""
    changes = {"controller": {"limits.torque_rate": [64.0, 64.0]}, "experiment": {"duration": 2.0}}
    result = experiment.run(override_scenario(baseline(), changes))
    assert result.termination == "completed"
    steps = np.abs(np.diff(result.series["torque"], axis=0))
    bound = 64.0 * result.series["time"][1]
    assert np.all(steps <= bound + 1e-15)
    assert np.all(np.any(steps >= bound - 1e-15, axis=0))


def test_stop_action_holds_the_safe_state_with_frozen_estimates():
    """torque_action = stop with limits (10, 4) N m: the run matches the saturating one until the first
    sample whose torque the latter had to saturate; from there on the recorded torque is zero and the
    estimates stay at their value of that sample (bilateral plant, so the run goes on in the safe state)."""
    limit = [10.0, 4.0]
    plant = {"unilateral_contact": False}
    saturating = experiment.run(override_scenario(baseline(), {"controller": {"limits.torque": limit}, "plant": plant}))
    stopping = experiment.run(
        override_scenario(
            baseline(), {"controller": {"limits.torque": limit, "limits.torque_action": "stop"}, "plant": plant}
        )
    )
    entry = int(np.flatnonzero(np.any(np.abs(saturating.series["torque"]) == limit, axis=1))[0])
    assert entry > 0
    assert len(stopping.time) > entry + 100
    for name, values in stopping.series.items():
        np.testing.assert_array_equal(values[:entry], saturating.series[name][:entry], err_msg=name)
    assert np.all(stopping.series["torque"][entry:] == 0.0)
    for name in ("parameter_estimate", "friction_estimate"):
        estimates = stopping.series[name]
        np.testing.assert_array_equal(estimates[entry], saturating.series[name][entry])
        assert np.all(estimates[entry:] == estimates[entry])
