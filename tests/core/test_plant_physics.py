"""Physics of rigid_plant.ConstrainedPlant: constraint, energy, convergence, contact force and Coulomb friction.

Task torques T_r = [T_f; T_p] are applied as tau = J_q^T T_r, so T_f sets the normal force
(T_f = lambda at rest) and T_p pushes along the surface (r_p grows clockwise).
"""

import numpy as np
import pytest

from adaptive_force_control.control import task_space
from adaptive_force_control.plants import plant_interface, rigid_plant

SAMPLE_TIME = 0.005
PRELOAD = -10.0  # lambda: negative presses on the surface
MU = 0.2


def joint_torque(model, surface, q, task_torque):
    """tau = J_q^T T_r."""
    return task_space.task_kinematics(model, surface, q, np.zeros(model.dof)).joint_task_jacobian.T @ task_torque


def make_plant(model, surface, beta, motion, velocity, elbow, friction, task_torque=(PRELOAD, 0.0), **options):
    """A plant on the surface at r_p = motion, dr_p/dt = velocity, holding J_q^T task_torque."""
    q, qd = plant_interface.state_on_surface(model, surface, [motion], [velocity], elbow)
    options.setdefault("sample_time", SAMPLE_TIME)
    options.setdefault("substeps", 2)
    torque = joint_torque(model, surface, q, np.asarray(task_torque, dtype=float))
    return rigid_plant.ConstrainedPlant(
        model, surface, beta, [friction], position=q, velocity=qd, initial_torque=torque, **options
    )


def motion_state(sim):
    """r_p and dr_p/dt of the plant."""
    kin = task_space.task_kinematics(sim.model, sim.surface, sim.q, sim.qd)
    return kin.motion[0], kin.motion_velocity[0]


def surface_frame(surface, x):
    """Unit outward normal and unit tangent in the direction of growing r_p at x on the circle."""
    normal = x / np.linalg.norm(x)
    return normal, np.array([normal[1], -normal[0]])


def regulated_torque(sim, time):
    """Preload plus a PD hold of r_p near -0.1 m with a 1 Hz sinusoidal push: smooth, keeps contact."""
    r_p, v = motion_state(sim)
    t_p = -200.0 * (r_p + 0.1) - 20.0 * v + 5.0 * np.sin(2.0 * np.pi * time)
    return joint_torque(sim.model, sim.surface, sim.q, np.array([PRELOAD, t_p]))


def pushing_torque(sim, time, push):
    """A 15 N preload and a push along +r_p of push + 0.5 sin(4 pi t) N."""
    return joint_torque(sim.model, sim.surface, sim.q, np.array([-15.0, push + 0.5 * np.sin(4.0 * np.pi * time)]))


def task_space_normal_force(sim):
    """lambda from the two rows of (8) with rdd_f = 0: [M_12, I + B_1; M_22, B_2] [rdd_p; lambda] = T_r - C rd - g."""
    kin = task_space.task_kinematics(sim.model, sim.surface, sim.q, sim.qd)
    inertia = np.tensordot(sim.parameters, task_space.inertia_basis(sim.model, kin), axes=1)
    coriolis = np.tensordot(sim.parameters, task_space.coriolis_basis(sim.model, kin), axes=1)
    gravity = sim.parameters @ task_space.gravity_basis(sim.model, kin)
    friction = task_space.friction_matrix(sim.surface, kin, sim.friction, np.sign(kin.motion_velocity))
    system = np.column_stack([inertia[:, 1], np.array([1.0, 0.0]) + friction[:, 0]])
    task_torque = np.linalg.solve(kin.joint_task_jacobian.T, sim.torque)
    return np.linalg.solve(system, task_torque - coriolis @ kin.rd - gravity)[1]


# ------------------------------------------------------------------------------- constraint
@pytest.mark.parametrize("friction, elbow", [(0.0, "up"), (MU, "down")])
def test_constraint_holds_over_long_run(scara, semicircle, true_beta, friction, elbow):
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.0, elbow, friction)
    worst_phi, worst_rate, motions = 0.0, 0.0, []
    for _ in range(4000):
        sim.step(regulated_torque(sim, sim.time))
        kin = task_space.task_kinematics(scara, semicircle, sim.q, sim.qd)
        worst_phi, worst_rate = max(worst_phi, abs(kin.r[0])), max(worst_rate, abs(kin.rd[0]))
        motions.append(kin.r[1])
    assert worst_phi < 1e-12
    assert worst_rate < 1e-14  # d Phi / dt = J_qf qd, m/s
    assert sim.max_constraint_drift < 1e-9
    assert np.ptp(motions) > 0.015  # the end effector really travelled
    if friction:
        assert len(sim.reversals) > 10  # stick-slip events were crossed


# ----------------------------------------------------------------------------------- energy
@pytest.mark.parametrize("elbow", ["up", "down"])
def test_free_sliding_conserves_kinetic_energy(scara, semicircle, true_beta, elbow):
    """Frictionless, no torque, bilateral contact: 0.3 m/s over 2000 samples of 0.25 ms."""
    sim = make_plant(
        scara, semicircle, true_beta, -0.15, 0.3, elbow, 0.0, (0.0, 0.0), sample_time=0.00025, unilateral=False
    )
    energy = sim.kinetic_energy()
    speeds = []
    for _ in range(2000):
        sim.step(np.zeros(2))
        np.testing.assert_allclose(sim.kinetic_energy(), energy, rtol=1e-8)
        speeds.append(motion_state(sim)[1])
    assert motion_state(sim)[0] > -0.05  # covered > 0.1 m
    assert np.ptp(speeds) > 0.01  # the speed along the surface changed with the configuration


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_work_of_held_torque_equals_energy_gain(scara, semicircle, true_beta, elbow):
    """Frictionless: the constraint does no work, the torque held over a sample does tau_k^T (q_k+1 - q_k)."""
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.1, elbow, 0.0)
    energy, work = sim.kinetic_energy(), 0.0
    for _ in range(400):
        torque, start = regulated_torque(sim, sim.time), sim.q.copy()
        sim.step(torque)
        work += torque @ (sim.q - start)
    assert abs(work) > 1e-2
    np.testing.assert_allclose(sim.kinetic_energy() - energy, work, rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_friction_dissipates_mu_lambda_times_speed(scara, semicircle, true_beta, elbow):
    """dE/dt = tau^T qd - mu |lambda| |xd| under a constant joint torque, checked by Simpson's rule."""
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.2, elbow, MU, sample_time=0.001)
    torque, start_q, energy = sim.torque.copy(), sim.q.copy(), sim.kinetic_energy()
    power = []
    for index in range(401):
        if index:
            sim.step(torque)
        power.append(MU * abs(sim.measure().normal_force[0]) * np.linalg.norm(scara.jacobian(sim.q) @ sim.qd))
    assert not sim.reversals
    weights = np.ones(401)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    dissipated = sim.sample_time / 3.0 * weights @ power
    assert dissipated > 1e-3
    np.testing.assert_allclose(
        sim.kinetic_energy() - energy, torque @ (sim.q - start_q) - dissipated, rtol=0.0, atol=1e-8 * dissipated
    )


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_friction_of_a_pulling_bilateral_contact_still_dissipates(scara, semicircle, true_beta, elbow):
    """Zero torque, bilateral contact pulling (lambda > 0): friction mu |lambda| still brakes the slide."""
    sim = make_plant(scara, semicircle, true_beta, -0.15, 0.3, elbow, MU, task_torque=(0.0, 0.0), unilateral=False)
    energy = sim.kinetic_energy()
    assert sim.measure().normal_force[0] > 1.0
    for _ in range(40):
        sim.step(np.zeros(2))
        measured = sim.measure()
        _, tangent = surface_frame(semicircle, scara.forward_kinematics(sim.q))
        along_velocity = np.sign(motion_state(sim)[1]) * tangent
        assert measured.contact_force @ along_velocity == pytest.approx(MU * abs(measured.normal_force[0]), rel=1e-9)
    assert sim.kinetic_energy() < energy


# ------------------------------------------------------------------------------ convergence
@pytest.mark.parametrize("friction, elbow, push", [(0.0, "up", 0.3), (MU, "down", 3.5)])
def test_substep_refinement_converges_at_fourth_order(scara, semicircle, true_beta, friction, elbow, push):
    """Sliding one way all along (with friction the push exceeds mu |lambda| = 3 N)."""

    def final_state(substeps):
        sim = make_plant(scara, semicircle, true_beta, -0.2, 0.05, elbow, friction, substeps=substeps)
        for _ in range(400):
            sim.step(pushing_torque(sim, sim.time, push))
        assert not sim.reversals
        return np.concatenate([sim.q, sim.qd])

    reference = final_state(32)
    errors = np.array([np.linalg.norm(final_state(substeps) - reference) for substeps in (1, 2, 4, 8)])
    assert errors[0] > 1e-11  # well above round-off, so the ratios mean something
    assert np.all(errors[:-1] / errors[1:] > 8.0), errors


# ---------------------------------------------------------------------------- contact force
@pytest.mark.parametrize("friction", [0.0, MU])
@pytest.mark.parametrize("elbow", ["up", "down"])
def test_static_contact_force_is_the_preload(scara, semicircle, true_beta, elbow, friction):
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.0, elbow, friction)
    normal, _ = surface_frame(semicircle, scara.forward_kinematics(sim.q))
    start = sim.q.copy()
    for _ in range(3):
        reading = sim.measure()
        np.testing.assert_allclose(reading.normal_force, [PRELOAD], rtol=1e-12)
        np.testing.assert_allclose(reading.contact_force, PRELOAD * normal, rtol=0.0, atol=1e-11)
        np.testing.assert_array_equal(reading.applied_torque, sim.torque)
        sim.step(joint_torque(scara, semicircle, sim.q, np.array([PRELOAD, 0.0])))
    np.testing.assert_allclose(sim.q, start, rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(sim.qd, 0.0, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("friction", [0.0, MU])
def test_pulling_away_loses_contact(scara, semicircle, true_beta, friction):
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.0, "up", friction, (5.0, 0.0))
    with pytest.raises(plant_interface.ContactLostError):
        sim.step(sim.torque)
    bilateral = make_plant(scara, semicircle, true_beta, -0.1, 0.0, "up", friction, (5.0, 0.0), unilateral=False)
    bilateral.step(bilateral.torque)
    np.testing.assert_allclose(bilateral.measure().normal_force, [5.0], rtol=1e-9)


@pytest.mark.parametrize("friction", [0.0, MU])
@pytest.mark.parametrize("elbow", ["up", "down"])
def test_sliding_contact_force_matches_task_space_equations(scara, semicircle, true_beta, elbow, friction):
    """lambda and F of measure() agree with (8) solved in task space, and friction is mu |lambda| along xd."""
    rng = np.random.default_rng(30)
    for _ in range(10):
        sim = make_plant(
            scara,
            semicircle,
            true_beta,
            rng.uniform(-0.2, 0.05),
            rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.4),
            elbow,
            friction,
            (rng.uniform(-40.0, -25.0), rng.uniform(-3.0, 3.0)),
        )
        reading = sim.measure()
        assert reading.normal_force[0] < 0.0  # pressing, despite the centripetal pull
        np.testing.assert_allclose(reading.normal_force, [task_space_normal_force(sim)], rtol=1e-10)
        normal, _ = surface_frame(semicircle, scara.forward_kinematics(sim.q))
        xd = scara.jacobian(sim.q) @ sim.qd
        np.testing.assert_allclose(reading.contact_force @ normal, reading.normal_force[0], rtol=1e-12)
        np.testing.assert_allclose(
            reading.contact_force @ xd / np.linalg.norm(xd), friction * abs(reading.normal_force[0]), atol=1e-12
        )


# ---------------------------------------------------------------------------------- friction
def velocity_history(sim, task_torque, samples):
    """dr_p/dt after each of ``samples`` steps under J_q^T task_torque."""
    history = []
    for _ in range(samples):
        sim.step(joint_torque(sim.model, sim.surface, sim.q, np.asarray(task_torque)))
        history.append(motion_state(sim)[1])
    return np.array(history)


@pytest.mark.parametrize("direction", [1.0, -1.0])
@pytest.mark.parametrize("elbow", ["up", "down"])
def test_reversal_against_strong_push_slides_back(scara, semicircle, true_beta, elbow, direction):
    """|T_p| = 3.5 N > mu |lambda| = 2 N opposing the motion: one reversal, then sliding the other way."""
    task_torque = (PRELOAD, -3.5 * direction)
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.1 * direction, elbow, MU, task_torque)
    velocities = velocity_history(sim, task_torque, 120)
    assert len(sim.reversals) == 1
    sign_changes = np.count_nonzero(np.diff(np.sign(velocities)))
    assert sign_changes == len(sim.reversals)
    crossing = int(np.argmax(np.sign(velocities) != direction))  # first sample after the reversal
    assert crossing > 0
    assert crossing * SAMPLE_TIME < sim.reversals[0] < (crossing + 1) * SAMPLE_TIME
    assert np.all(np.sign(velocities[crossing:]) == -direction)
    assert np.all(np.diff(velocities[crossing:]) * direction < 0.0)  # accelerating away, no chattering

    refined = make_plant(scara, semicircle, true_beta, -0.1, 0.1 * direction, elbow, MU, task_torque, substeps=8)
    velocity_history(refined, task_torque, crossing + 1)
    np.testing.assert_allclose(refined.reversals, sim.reversals, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("direction", [1.0, -1.0])
@pytest.mark.parametrize("elbow", ["up", "down"])
def test_reversal_inside_friction_cone_sticks(scara, semicircle, true_beta, elbow, direction):
    """|T_p| = 1.8 N < mu |lambda| = 2 N: the end effector stops once and stays exactly at rest."""
    task_torque = np.array([PRELOAD, -1.8 * direction])
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.1 * direction, elbow, MU, task_torque)
    velocities = velocity_history(sim, task_torque, 120)
    assert len(sim.reversals) == 1
    stop = int(np.argmax(velocities == 0.0))
    assert stop > 0
    assert stop * SAMPLE_TIME < sim.reversals[0] <= (stop + 1) * SAMPLE_TIME
    assert np.all(np.sign(velocities[:stop]) == direction)
    assert np.all(velocities[stop:] == 0.0)
    rest = sim.q.copy()
    velocity_history(sim, task_torque, 20)
    np.testing.assert_array_equal(sim.q, rest)
    np.testing.assert_array_equal(sim.qd, np.zeros(2))
    # static friction: the robot's force is J_x^T T_r = lambda_0 n + T_p t, inside the cone
    normal, tangent = surface_frame(semicircle, scara.forward_kinematics(sim.q))
    reading = sim.measure()
    np.testing.assert_allclose(reading.contact_force, PRELOAD * normal + task_torque[1] * tangent, atol=1e-11)
    np.testing.assert_allclose(reading.normal_force, [PRELOAD], rtol=1e-12)


@pytest.mark.parametrize("push", [2.2, -2.2])
def test_push_beyond_friction_cone_starts_sliding_from_rest(scara, semicircle, true_beta, push):
    """|T_p| = 2.2 N > mu |lambda| = 2 N."""
    task_torque = (PRELOAD, push)
    sim = make_plant(scara, semicircle, true_beta, -0.1, 0.0, "down", MU, task_torque)
    velocities = velocity_history(sim, task_torque, 40)
    assert np.all(np.sign(velocities) == np.sign(push))
    assert not sim.reversals


# --------------------------------------------------------------------------- faults and setup
def test_leaving_the_surface_range_raises_workspace_error(scara, semicircle, true_beta):
    lower, _ = semicircle.motion_limits()
    sim = make_plant(scara, semicircle, true_beta, -0.25, -0.3, "up", 0.0, (PRELOAD, -2.0))
    with pytest.raises(plant_interface.WorkspaceError) as fault:
        for _ in range(200):
            sim.step(joint_torque(scara, semicircle, sim.q, np.array([PRELOAD, -2.0])))
    assert 0.0 < fault.value.time < 1.0
    assert motion_state(sim)[0] < lower[0]
    with pytest.raises(plant_interface.WorkspaceError):
        make_plant(scara, semicircle, true_beta, lower[0] - 0.01, 0.0, "up", 0.0)


@pytest.mark.parametrize("options", [{"sample_time": 0.0}, {"sample_time": -0.005}, {"substeps": 0}])
def test_invalid_timing_is_rejected(scara, semicircle, true_beta, options):
    with pytest.raises(ValueError):
        make_plant(scara, semicircle, true_beta, -0.1, 0.0, "up", 0.0, **options)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_a_step_over_several_samples_is_those_samples_in_one_stretch(scara, semicircle, true_beta, elbow):
    """step(tau, k) with k substeps integrates like k samples of one substep each, and keeps time in samples."""
    long, short = (
        make_plant(scara, semicircle, true_beta, -0.1, 0.2, elbow, MU, substeps=substeps) for substeps in (3, 1)
    )
    torque = long.torque + np.array([0.3, -0.2])
    long.step(torque, 3)
    for _ in range(3):
        short.step(torque)
    assert long.samples == short.samples == 3 and long.time == short.time == 3 * SAMPLE_TIME
    np.testing.assert_allclose(long.q, short.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(long.qd, short.qd, rtol=0, atol=1e-10)
