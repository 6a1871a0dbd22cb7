"""MujocoPlant against independent facts: pinocchio's dynamics of the same URDF, energy, Coulomb's law."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

from adaptive_force_control.models.payload import Payload  # noqa: E402
from adaptive_force_control.plants.mujoco_plant import MujocoPlant  # noqa: E402
from adaptive_force_control.plants.plant_interface import ContactLostError, PlantFaultError  # noqa: E402
from support import robots  # noqa: E402

UR5_URDF, PANDA_URDF = robots.UR5_FILE, robots.PANDA_FILE
TOOL = "tool0"
SAMPLE_TIME = 0.005
TABLE_HEIGHT = 0.3
NORMAL_FORCE = 20.0
#: the tool's orientation while pressing: its z axis (the tool axis) pointing down
TOOL_DOWN = np.diag([1.0, -1.0, -1.0])

pytestmark = pytest.mark.skipif(not UR5_URDF.exists(), reason="example-robot-data is not installed")


@pytest.fixture(scope="module")
def ur5_pinocchio() -> tuple[str, pin.Model]:
    return robots.ur5_pinocchio()


def tool_down_pose(model: pin.Model, position: np.ndarray) -> np.ndarray:
    """Joint angles with tool0 at ``position`` pointing down (Newton's method on the SE(3) error)."""
    data = model.createData()
    frame = model.getFrameId(TOOL)
    target = pin.SE3(TOOL_DOWN, np.asarray(position, dtype=float))
    q = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    for _ in range(50):
        pin.framesForwardKinematics(model, data, q)
        error = pin.log6(data.oMf[frame].actInv(target)).vector
        if np.linalg.norm(error) < 1e-13:
            return q
        q = q + np.linalg.solve(pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL), error)
    raise AssertionError("inverse kinematics did not converge")


def pressing_plant(ur5_pinocchio: tuple[str, pin.Model], friction: float = 0.3, **options: float) -> MujocoPlant:
    text, model = ur5_pinocchio
    q = tool_down_pose(model, np.array([0.45, 0.1, TABLE_HEIGHT]))
    return MujocoPlant(
        description=text,
        tool_frame=TOOL,
        plane_point=(0.0, 0.0, TABLE_HEIGHT),
        plane_normal=(0.0, 0.0, 1.0),
        friction=friction,
        sample_time=SAMPLE_TIME,
        position=q,
        velocity=np.zeros(6),
        **options,
    )


def run_force_loop(
    plant: MujocoPlant, model: pin.Model, force: np.ndarray, duration: float, sliding_damping: float = 0.0
) -> list[tuple]:
    """Push the tool with Cartesian ``force`` (tau = g + J^T F, pinocchio's g and J), the tool held pointing down.

    ``sliding_damping`` (N s/m) brakes the tangential velocity so that sliding settles to a steady speed.
    Returns, per sample: the measurement, the contact point's velocity, the penetration and the
    force of the last physics step (the measurement's is the mean over the sample).
    """
    data = model.createData()
    frame = model.getFrameId(TOOL)
    samples = []
    while plant.time < duration - 1e-12:
        measurement = plant.measure()
        q, qd = measurement.position, measurement.velocity
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        twist = jacobian @ qd
        # the probe touches the plane one radius below the tool point
        contact_velocity = twist[:3] + np.cross(twist[3:], -plant.probe_radius * plant.plane_normal)
        samples.append((measurement, contact_velocity, plant.penetration(), plant.probe_force()))
        tangential_velocity = twist[:3] - plant.plane_normal * (plant.plane_normal @ twist[:3])
        push = force - sliding_damping * tangential_velocity
        orientation_error = pin.log3(TOOL_DOWN @ data.oMf[frame].rotation.T)
        moment = 50.0 * orientation_error - 5.0 * twist[3:]
        gravity = pin.computeGeneralizedGravity(model, data, q)
        plant.step(gravity + jacobian[:3].T @ push + jacobian[3:].T @ moment)
    return samples


def test_inertia_and_bias_forces_equal_pinocchio_with_payload(ur5_pinocchio):
    """Without contact, mj_fullM and qfrc_bias are pinocchio's crba and rnea(q, qd, 0) of the same URDF + payload."""
    text, model = ur5_pinocchio
    payload = Payload("wrist_3_link", 1.2, (0.01, 0.02, 0.05), (0.011, 0.001, 0.002, 0.012, 0.0005, 0.008))
    plant = MujocoPlant(
        description=text,
        tool_frame=TOOL,
        plane_point=(0.0, 0.0, -10.0),
        plane_normal=(0.0, 0.0, 1.0),
        friction=0.3,
        sample_time=SAMPLE_TIME,
        position=np.zeros(6),
        velocity=np.zeros(6),
        payload=payload,
    )
    frame = model.frames[model.getFrameId(payload.link)]
    inertia = pin.Inertia(payload.mass, np.array(payload.center_of_mass), payload.inertia_matrix())
    model = model.copy()
    model.appendBodyToJoint(frame.parentJoint, inertia, frame.placement)
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2.0, 2.0, 6)
        plant.data.qpos[:], plant.data.qvel[:] = q, qd
        pin_mass = pin.crba(model, data, q)
        pin_bias = pin.rnea(model, data, q, qd, np.zeros(6))
        mj_mass = np.zeros((6, 6))
        mujoco.mj_forward(plant.model, plant.data)
        mujoco.mj_fullM(plant.model, plant.data, mj_mass)
        assert np.abs(mj_mass - pin_mass).max() < 1e-10
        assert np.abs(plant.data.qfrc_bias - pin_bias).max() < 1e-10
        assert plant.data.ncon == 0


def free_fall_energy_error(ur5_pinocchio: tuple[str, pin.Model], integrator: str, timestep: float) -> float:
    """Largest |E(t) - E(0)| over 1 s of free motion with zero torque (pinocchio's kinetic + potential energy)."""
    text, model = ur5_pinocchio
    data = model.createData()
    rng = np.random.default_rng(1)
    plant = MujocoPlant(
        description=text,
        tool_frame=TOOL,
        plane_point=(0.0, 0.0, -10.0),
        plane_normal=(0.0, 0.0, 1.0),
        friction=0.3,
        sample_time=SAMPLE_TIME,
        position=rng.uniform(-2.0, 2.0, 6),
        velocity=rng.uniform(-1.0, 1.0, 6),
        timestep=timestep,
        integrator=integrator,
        max_lost_contact_steps=10**9,
    )

    def energy() -> float:
        return pin.computeKineticEnergy(model, data, plant.q, plant.qd) + pin.computePotentialEnergy(
            model, data, plant.q
        )

    start = energy()
    error = 0.0
    for _ in range(200):
        plant.step(np.zeros(6))
        error = max(error, abs(energy() - start))
    return error


def test_free_fall_conserves_energy_to_the_integrators_order(ur5_pinocchio):
    """RK4 conserves energy (E ~ 33 J, KE ~ 4 J) to ~3e-10 J over 1 s at 0.5 ms and converges as h^4;
    semi-implicit Euler drifts ~0.08 J/s and converges as h."""
    rk4_fine = free_fall_energy_error(ur5_pinocchio, "RK4", 0.0005)
    rk4_coarse = free_fall_energy_error(ur5_pinocchio, "RK4", 0.001)
    assert rk4_fine < 1e-8
    assert 10.0 < rk4_coarse / rk4_fine < 25.0
    euler_fine = free_fall_energy_error(ur5_pinocchio, "Euler", 0.0005)
    euler_coarse = free_fall_energy_error(ur5_pinocchio, "Euler", 0.001)
    assert euler_fine < 0.2
    assert 1.7 < euler_coarse / euler_fine < 2.3


def test_pressing_settles_to_the_commanded_normal_force(ur5_pinocchio):
    """tau = g(q) + J^T (0, 0, -20) on a table: at rest J^T f = J^T F, so f = F exactly; the soft contact
    only adds a small penetration."""
    _, model = ur5_pinocchio
    plant = pressing_plant(ur5_pinocchio)
    samples = run_force_loop(plant, model, np.array([0.0, 0.0, -NORMAL_FORCE]), duration=1.0)
    settled = [sample for sample in samples if sample[0].time >= 0.5]
    for measurement, _, penetration, _ in settled:
        assert measurement.normal_force[0] == pytest.approx(-NORMAL_FORCE, abs=1e-3)
        np.testing.assert_allclose(measurement.contact_force, [0.0, 0.0, -NORMAL_FORCE, 0.0, 0.0, 0.0], atol=1e-3)
        assert 0.0 < penetration < 5e-4
        assert np.linalg.norm(measurement.velocity) < 1e-3
    assert plant.steps_without_contact == 0


@pytest.mark.parametrize("direction", [(1.0, 0.0), (1.0, 1.0), (-1.0, 2.0)])
def test_sliding_friction_is_mu_times_normal_force_along_the_velocity(ur5_pinocchio, direction):
    """Pushing 10 N sideways at mu = 0.3, F_n = 20 N: while sliding, the tangential force the probe exerts on
    the plane is mu |lambda| (Coulomb, to 1e-6) and points along the contact point's velocity (friction on the
    probe opposes it); the probe stays in contact at ~5 cm/s.

    The direction is MuJoCo's soft friction, not exact Coulomb: it follows the constraint-space acceleration
    residual weighted by the arm's anisotropic effective mass, measured 1.6 mrad off the slip velocity along x,
    up to 52 mrad diagonally (independent of the timestep); the bound is 70 mrad."""
    _, model = ur5_pinocchio
    friction = 0.3
    push = 10.0 * np.append(np.asarray(direction) / np.linalg.norm(direction), 0.0)
    plant = pressing_plant(ur5_pinocchio, friction=friction)
    # damping (push - mu F_n) / 5 cm/s: a steady slide at about 5 cm/s
    damping = (10.0 - friction * NORMAL_FORCE) / 0.05
    samples = run_force_loop(plant, model, push + np.array([0.0, 0.0, -NORMAL_FORCE]), 0.6, sliding_damping=damping)
    sliding = [sample for sample in samples if np.linalg.norm(sample[1][:2]) > 0.005]
    assert len(sliding) > 60
    for _, contact_velocity, _, force in sliding:
        normal = float(plant.plane_normal @ force)
        tangential = force - plant.plane_normal * normal
        assert normal < -0.5 * NORMAL_FORCE
        assert np.linalg.norm(tangential) == pytest.approx(friction * abs(normal), rel=1e-6)
        slip = contact_velocity - plant.plane_normal * (plant.plane_normal @ contact_velocity)
        cosine = tangential @ slip / (np.linalg.norm(tangential) * np.linalg.norm(slip))
        assert np.arccos(min(cosine, 1.0)) < 0.07
    assert plant.steps_without_contact == 0
    speeds = [np.linalg.norm(sample[1][:2]) for sample in samples if sample[0].time > 0.4]
    assert 0.04 < np.mean(speeds) < 0.06


def test_the_measured_contact_force_is_the_mean_over_the_sample(ur5_pinocchio):
    """measure() after a sample equals the mean of its physics steps' forces (the same plant stepped one
    physics step per sample), and the first measurement is the present force."""
    text, model = ur5_pinocchio
    q = tool_down_pose(model, np.array([0.45, 0.1, TABLE_HEIGHT]))
    common = dict(description=text, tool_frame=TOOL, plane_point=(0.0, 0.0, TABLE_HEIGHT))
    common.update(plane_normal=(0.0, 0.0, 1.0), friction=0.3, position=q, velocity=np.zeros(6))
    per_sample = MujocoPlant(sample_time=SAMPLE_TIME, **common)
    per_step = MujocoPlant(sample_time=per_sample.timestep, **common)
    np.testing.assert_array_equal(per_sample.measure().contact_force, per_step.measure().contact_force)
    data = model.createData()
    torque = pin.computeGeneralizedGravity(model, data, q)
    torque += pin.computeFrameJacobian(model, data, q, model.getFrameId(TOOL), pin.LOCAL_WORLD_ALIGNED)[:3].T @ [
        0.0,
        0.0,
        -NORMAL_FORCE,
    ]
    for _ in range(3):
        per_sample.step(torque)
        forces = []
        for _ in range(per_sample.steps_per_sample):
            per_step.step(torque)
            forces.append(per_step.probe_force())
        np.testing.assert_allclose(per_sample.measure().contact_force[:3], np.mean(forces, axis=0), atol=1e-12)
        assert np.any(np.ptp(forces, axis=0) > 1e-6)  # the force varies inside a sample: the mean is not a copy


def test_lifting_the_tool_raises_contact_lost(ur5_pinocchio):
    _, model = ur5_pinocchio
    plant = pressing_plant(ur5_pinocchio, max_lost_contact_steps=4)
    with pytest.raises(ContactLostError, match="5 consecutive physics steps") as raised:
        run_force_loop(plant, model, np.array([0.0, 0.0, NORMAL_FORCE]), duration=1.0)
    assert 0.0 < raised.value.time < 0.1
    assert plant.lost_contact_steps == 5


def test_diverging_state_raises_plant_fault(ur5_pinocchio):
    plant = pressing_plant(ur5_pinocchio)
    with pytest.raises(PlantFaultError, match="BADQACC"):
        plant.step(np.full(6, 1e9))
    with pytest.raises(PlantFaultError, match="BADCTRL"):
        pressing_plant(ur5_pinocchio).step(np.full(6, 1e300))


def test_constructor_refuses_inconsistent_settings(ur5_pinocchio):
    with pytest.raises(ValueError, match="integer multiple"):
        pressing_plant(ur5_pinocchio, timestep=0.0007)
    text, _ = ur5_pinocchio
    options = {
        "description": text,
        "plane_point": (0.0, 0.0, 0.0),
        "plane_normal": (0.0, 0.0, 1.0),
        "friction": 0.3,
        "sample_time": SAMPLE_TIME,
        "position": np.zeros(6),
        "velocity": np.zeros(6),
    }
    with pytest.raises(ValueError, match="tool frame 'flange' is not a link"):
        MujocoPlant(tool_frame="flange", **options)
    with pytest.raises(ValueError, match="6 joints"):
        MujocoPlant(tool_frame=TOOL, locked_joints={"wrist_3_joint": 0.0}, **options)
    with pytest.raises(ValueError, match="plane_normal must not be zero"):
        MujocoPlant(tool_frame=TOOL, **{**options, "plane_normal": (0.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match="position must hold 6"):
        MujocoPlant(tool_frame=TOOL, **{**options, "position": np.zeros(5)})


@pytest.mark.skipif(not PANDA_URDF.exists(), reason="the Panda URDF is not installed")
def test_locked_joints_match_pinocchios_reduced_model():
    """The Panda with joint 7 and both fingers (one mimics the other) locked: pin.buildReducedModel's M and bias."""
    full = pin.buildModelFromUrdf(str(PANDA_URDF))
    locked = {"panda_joint7": 0.4, "panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    plant = MujocoPlant(
        description=PANDA_URDF.read_text(),
        tool_frame="panda_hand",
        plane_point=(0.0, 0.0, -10.0),
        plane_normal=(0.0, 0.0, 1.0),
        friction=0.3,
        sample_time=SAMPLE_TIME,
        position=np.zeros(6),
        velocity=np.zeros(6),
        locked_joints=locked,
    )
    reference = pin.neutral(full)
    for name, value in locked.items():
        reference[full.joints[full.getJointId(name)].idx_q] = value
    model = pin.buildReducedModel(full, [full.getJointId(name) for name in locked], reference)
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, qd = rng.uniform(-2.0, 2.0, 6), rng.uniform(-1.0, 1.0, 6)
        plant.data.qpos[:], plant.data.qvel[:] = q, qd
        mujoco.mj_forward(plant.model, plant.data)
        mj_mass = np.zeros((6, 6))
        mujoco.mj_fullM(plant.model, plant.data, mj_mass)
        assert np.abs(mj_mass - pin.crba(model, data, q)).max() < 1e-10
        assert np.abs(plant.data.qfrc_bias - pin.rnea(model, data, q, qd, np.zeros(6))).max() < 1e-10
    with pytest.raises(ValueError, match="coupled"):
        MujocoPlant(
            description=PANDA_URDF.read_text(),
            tool_frame="panda_hand",
            plane_point=(0.0, 0.0, -10.0),
            plane_normal=(0.0, 0.0, 1.0),
            friction=0.3,
            sample_time=SAMPLE_TIME,
            position=np.zeros(6),
            velocity=np.zeros(6),
            locked_joints={"panda_joint7": 0.0, "panda_finger_joint1": 0.02},
        )
