"""UrdfRobot against independent facts: pinocchio's own algorithms, finite differences, the analytic SCARA.

The UR5 and the Panda come from example-robot-data, the SCARA twin of eq. (40) from
src/adaptive_force_control/robots/scara.urdf (package://adaptive_force_control/robots/scara.urdf).
"""

import numpy as np
import pinocchio as pin
import pytest

from adaptive_force_control.models.payload import Payload
from adaptive_force_control.models.robot_description import read_robot_description
from adaptive_force_control.models.scara import ScaraRobot
from adaptive_force_control.models.urdf_dynamics import KNOWN_REST, JointSpaceDynamics
from adaptive_force_control.models.urdf_robot import UrdfRobot
from support import robots
from support.finite_differences import FD_STEP, central_difference
from support.paths import ROOT

SCARA_URDF = ROOT / "src" / "adaptive_force_control" / "robots" / "scara.urdf"
SCARA_PARAMETERS = ["0.36*link2.mx", "link2.Izz", "link1.Izz + 0.1296*link2.m + link2.Izz"]
PAPER_BETA = np.array([0.363, 0.353, 3.694])
TOOL_DOWN = pin.rpy.rpyToMatrix(np.pi, 0.0, 0.0)
UR5_SEED = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
PANDA_FINGERS = {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
UR5, PANDA = robots.UR5_DESCRIPTION, robots.PANDA_DESCRIPTION
PANDA_SEED = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.8])
STATES = 12


def reference_model(location, locked=None):
    """pinocchio model built here, independently of UrdfRobot."""
    model = pin.buildModelFromXML(read_robot_description(location))
    if locked:
        reference = pin.neutral(model)
        for name, position in locked.items():
            reference[model.joints[model.getJointId(name)].idx_q] = position
        model = pin.buildReducedModel(model, [model.getJointId(name) for name in locked], reference)
    return model


def random_inertias(rng, count):
    """Physically consistent random inertias (positive mass, SPD rotational inertia about the centre of mass)."""
    inertias = []
    for _ in range(count):
        axes = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        principal = rng.uniform(0.01, 0.2, 3)
        principal[2] = rng.uniform(abs(principal[0] - principal[1]), principal[0] + principal[1])
        inertias.append(
            pin.Inertia(rng.uniform(0.5, 5.0), rng.uniform(-0.2, 0.2, 3), axes @ np.diag(principal) @ axes.T)
        )
    return inertias


def with_inertias(model, inertias, joints):
    """A copy of model whose listed joints carry the given inertias."""
    changed = pin.Model(model)
    for joint, inertia in zip(joints, inertias, strict=True):
        changed.inertias[joint] = inertia
    return changed


def joint_dynamics(model, q, qd, a, w, gravity=True):
    """M a + C(q, qd) w [+ g] from crba, computeCoriolisMatrix and computeGeneralizedGravity."""
    data = model.createData()
    torque = pin.crba(model, data, q) @ a + pin.computeCoriolisMatrix(model, data, q, qd) @ w
    return torque + pin.computeGeneralizedGravity(model, data, q) if gravity else torque


def random_states(rng, dof, center=None, spread=np.pi):
    """q around center, qd, a, w, including a = 0, w = 0 and |qd| >> |w| cases."""
    center = np.zeros(dof) if center is None else center
    states = []
    for i in range(STATES):
        q = center + rng.uniform(-spread, spread, dof)
        qd, a, w = rng.normal(size=(3, dof))
        if i % 4 == 1:
            a = np.zeros(dof)
        elif i % 4 == 2:
            w = np.zeros(dof)
        elif i % 4 == 3:
            qd, w = 1e3 * qd, 1e-3 * w
        states.append((q, qd, a, w))
    return states


def wrapped(x, robot):
    """x with the orientation angles mapped into [-pi, pi) (for differences of pose coordinates)."""
    x = np.array(x, dtype=float)
    x[robot.position_dimension :] = (x[robot.position_dimension :] + np.pi) % (2 * np.pi) - np.pi
    return x


@pytest.fixture(scope="module")
def ur5():
    return robots.ur5(orientation_reference=TOOL_DOWN, ik_seed=UR5_SEED)


@pytest.fixture(scope="module")
def panda6():
    return robots.panda(fingers=0.02, ik_seed=PANDA_SEED)


@pytest.fixture(scope="module")
def scara_twin():
    return UrdfRobot(SCARA_URDF.read_text(), "tool", "planar", parameters=SCARA_PARAMETERS)


@pytest.fixture(scope="module")
def paper_scara():
    return ScaraRobot(link_lengths=(0.36, 0.24), base_position=(-0.5, 0.0))


@pytest.fixture(scope="module", params=["ur5", "panda6", "scara_twin"])
def robot(request):
    return request.getfixturevalue(request.param)


@pytest.fixture(scope="module", params=["ur5", "panda6"])
def arm(request):
    return request.getfixturevalue(request.param)


def arm_reference(arm, ur5):
    return reference_model(UR5) if arm is ur5 else reference_model(PANDA, {**PANDA_FINGERS, "panda_joint7": 0.6})


def random_beta(rng, robot):
    """beta of random physical inertias on every joint (parameters "*": beta = pi)."""
    return np.concatenate([inertia.toDynamicParameters() for inertia in random_inertias(rng, robot.dof)])


# --------------------------------------------------------------------- regressor (Property 3) vs pinocchio
def test_regressor_times_nominal_parameters_equals_pinocchio(arm, ur5):
    model = arm_reference(arm, ur5)
    free = pin.Model(model)
    free.gravity = pin.Motion.Zero()
    rng = np.random.default_rng(1)
    for q, qd, a, w in random_states(rng, arm.dof):
        for gravity, reference in ((True, model), (False, free)):
            expected = joint_dynamics(reference, q, qd, a, w, gravity)
            actual = arm.regressor(q, qd, a, w, gravity) @ arm.nominal_parameters
            np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-12 * max(1.0, np.abs(expected).max()))
        rnea = pin.rnea(model, model.createData(), q, qd, a)
        actual = arm.regressor(q, qd, a, qd) @ arm.nominal_parameters
        np.testing.assert_allclose(actual, rnea, rtol=0, atol=1e-12 * max(1.0, np.abs(rnea).max()))


def test_seven_joint_panda_dynamics_and_refusal_of_pose_coordinates():
    model = reference_model(PANDA, PANDA_FINGERS)
    assert model.nv == 7
    dynamics = JointSpaceDynamics(model)
    rng = np.random.default_rng(2)
    for q, qd, a, w in random_states(rng, 7):
        expected = joint_dynamics(model, q, qd, a, w)
        actual = dynamics.regressor(q, qd, a, w) @ dynamics.nominal_parameters
        np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-12 * max(1.0, np.abs(expected).max()))
    with pytest.raises(ValueError, match=r"7-joint arm\. Lock 1 joint\(s\) with locked_joints to make it 6"):
        UrdfRobot(robots.description(PANDA), "panda_hand_tcp", "pose", locked_joints=PANDA_FINGERS)


def test_fast_paths_equal_pinocchio_and_regressor_path(arm, ur5):
    model = arm_reference(arm, ur5)
    data = model.createData()
    rng = np.random.default_rng(3)
    nominal = arm.nominal_parameters
    perturbed = nominal.copy()  # one ulp off: not array_equal, takes the regressor path
    perturbed[0] = np.nextafter(nominal[0], np.inf)
    for q, qd, _, _ in random_states(rng, arm.dof)[:4]:
        expected = (
            pin.crba(model, data, q),
            pin.computeCoriolisMatrix(model, data, q, qd),
            pin.computeGeneralizedGravity(model, data, q),
            pin.rnea(model, data, q, qd, np.zeros(arm.dof)),
        )
        for beta in (nominal, perturbed):
            actual = (
                arm.inertia(q, beta),
                arm.coriolis(q, qd, beta),
                arm.gravity(q, beta),
                arm.bias_forces(q, qd, beta),
            )
            for got, want in zip(actual, expected, strict=True):
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("parameters", [None, ["wrist_3_link", "forearm_link.Izz - upper_arm_link.Izz"]])
def test_property_3_linearity_for_random_inertias(parameters):
    """M, C, g of random link inertias equal pinocchio's for a model carrying those inertias."""
    robot = UrdfRobot(read_robot_description(UR5), "tool0", "pose", parameters=parameters)
    model = reference_model(UR5)
    rng = np.random.default_rng(4)
    for q, qd, a, w in random_states(rng, 6)[:4]:
        if parameters is None:
            inertias, joints = random_inertias(rng, 6), range(1, 7)
            beta = np.concatenate([inertia.toDynamicParameters() for inertia in inertias])
        else:
            inertias, joints = random_inertias(rng, 1), [6]
            difference = model.inertias[3].toDynamicParameters()[9] - model.inertias[2].toDynamicParameters()[9]
            beta = np.concatenate([inertias[0].toDynamicParameters(), [difference, 1.0]])
        changed = with_inertias(model, inertias, joints)
        data = changed.createData()
        np.testing.assert_allclose(robot.inertia(q, beta), pin.crba(changed, data, q), rtol=0, atol=1e-11)
        coriolis = pin.computeCoriolisMatrix(changed, data, q, qd)
        np.testing.assert_allclose(robot.coriolis(q, qd, beta), coriolis, rtol=0, atol=1e-11)
        gravity = pin.computeGeneralizedGravity(changed, data, q)
        np.testing.assert_allclose(robot.gravity(q, beta), gravity, rtol=0, atol=1e-11)
        expected = joint_dynamics(changed, q, qd, a, w)
        np.testing.assert_allclose(robot.regressor(q, qd, a, w) @ beta, expected, rtol=0, atol=1e-11)
        basis_sum = (
            np.tensordot(beta, robot.inertia_basis(q), 1) @ a
            + np.tensordot(beta, robot.coriolis_basis(q, qd), 1) @ w
            + beta @ robot.gravity_basis(q)
        )
        np.testing.assert_allclose(basis_sum, expected, rtol=0, atol=1e-11)


# --------------------------------------------------------------------- Properties 1 and 2
def test_property_1_inertia_is_symmetric_positive_definite(arm):
    rng = np.random.default_rng(5)
    for q, _, _, _ in random_states(rng, arm.dof):
        for beta in (arm.nominal_parameters, arm.nominal_parameters * rng.uniform(0.999, 1.001, arm.parameter_count)):
            inertia = arm.inertia(q, beta)
            np.testing.assert_allclose(inertia, inertia.T, rtol=0, atol=1e-14)
            assert np.linalg.eigvalsh(inertia).min() > 0.0


def test_property_2_mdot_minus_2c_is_skew_symmetric(robot):
    rng = np.random.default_rng(6)
    for q, qd, _, _ in random_states(rng, robot.dof)[:6]:
        qd = qd / max(1.0, np.abs(qd).max())
        for beta in (robot.nominal_parameters, robot.nominal_parameters * rng.uniform(0.9, 1.1, robot.parameter_count)):
            m_dot = central_difference(lambda p, b=beta: robot.inertia(p, b), q, qd)
            assert np.abs(m_dot).max() > 1e-4  # not vacuous
            skew = m_dot - 2.0 * robot.coriolis(q, qd, beta)
            np.testing.assert_allclose(skew + skew.T, 0.0, rtol=0, atol=1e-7)


# --------------------------------------------------------------------- kinematics
def test_jacobian_matches_finite_differences_of_forward_kinematics(robot):
    rng = np.random.default_rng(7)
    center = robot.ik_seed
    for q, _, _, _ in random_states(rng, robot.dof, center, 0.5):
        jacobian = robot.jacobian(q)
        for j, unit in enumerate(np.eye(robot.dof)):
            step = FD_STEP * unit
            column = wrapped(robot.forward_kinematics(q + step) - robot.forward_kinematics(q - step), robot)
            np.testing.assert_allclose(jacobian[:, j], column / (2 * FD_STEP), rtol=0, atol=1e-8)


def test_jacobian_dot_matches_finite_differences_of_jacobian(robot):
    rng = np.random.default_rng(8)
    for q, qd, _, _ in random_states(rng, robot.dof, robot.ik_seed, 0.5):
        qd = qd / max(1.0, np.abs(qd).max())
        expected = central_difference(robot.jacobian, q, qd)
        np.testing.assert_allclose(robot.jacobian_dot(q, qd), expected, rtol=0, atol=1e-7)


def test_tool_rotation_is_the_tool_frame_orientation(arm, ur5):
    model = arm_reference(arm, ur5)
    data = model.createData()
    frame = model.getFrameId("tool0" if arm is ur5 else "panda_hand_tcp")
    rng = np.random.default_rng(9)
    for q, _, _, _ in random_states(rng, arm.dof)[:4]:
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(arm.tool_rotation(q), data.oMf[frame].rotation, rtol=0, atol=1e-14)
        rotation = arm.orientation_reference @ pin.rpy.rpyToMatrix(arm.forward_kinematics(q)[3:])
        np.testing.assert_allclose(rotation, data.oMf[frame].rotation, rtol=0, atol=1e-12)


def test_pose_inverse_kinematics_round_trip(arm):
    rng = np.random.default_rng(10)
    for q, _, _, _ in random_states(rng, arm.dof, arm.ik_seed, 0.3)[:4]:
        x = arm.forward_kinematics(q)
        solution = arm.inverse_kinematics(x, "seed")
        np.testing.assert_allclose(wrapped(arm.forward_kinematics(solution) - x, arm), 0.0, rtol=0, atol=1e-11)
    with pytest.raises(ValueError, match="out of reach"):
        arm.inverse_kinematics(np.array([3.0, 0.0, 0.0, 0.0, 0.0, 0.0]), "seed")
    with pytest.raises(ValueError, match="branch 'seed'"):
        arm.inverse_kinematics(x, "up")


# --------------------------------------------------------------------- payload and parametrization
def test_payload_changes_only_the_estimated_block():
    urdf = read_robot_description(UR5)
    payload = Payload("tool0", 1.3, (0.01, -0.02, 0.05), (0.004, 0.0002, -0.0001, 0.005, 0.0003, 0.003))
    bare = UrdfRobot(urdf, "tool0", "pose", parameters=["wrist_3_link"])
    loaded = UrdfRobot(urdf, "tool0", "pose", parameters=["wrist_3_link"], payload=payload)
    assert loaded.parameter_names[-1] == KNOWN_REST
    np.testing.assert_array_equal(loaded.estimated_by_default, [True] * 10 + [False])
    changed = loaded.nominal_parameters != bare.nominal_parameters
    assert changed[:10].any() and not changed[10:].any()
    assert loaded.nominal_parameters[0] - bare.nominal_parameters[0] == pytest.approx(payload.mass, abs=1e-14)
    # the same body as an extra URDF link welded to tool0: pinocchio merges it into wrist_3_link
    ixx, ixy, ixz, iyy, iyz, izz = payload.inertia
    welded = urdf.replace(
        "</robot>",
        f'<link name="payload"><inertial><origin xyz="{" ".join(map(str, payload.center_of_mass))}"/>'
        f'<mass value="{payload.mass}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}"'
        f' izz="{izz}"/></inertial></link><joint name="payload_joint" type="fixed"><parent link="tool0"/>'
        '<child link="payload"/></joint></robot>',
    )
    model = pin.buildModelFromXML(welded)
    data = model.createData()
    rng = np.random.default_rng(11)
    for q, qd, a, w in random_states(rng, 6)[:4]:
        np.testing.assert_allclose(
            loaded.regressor(q, qd, a, w) @ loaded.nominal_parameters,
            joint_dynamics(model, q, qd, a, w),
            rtol=0,
            atol=1e-11,
        )
        np.testing.assert_allclose(loaded.inertia(q, loaded.nominal_parameters), pin.crba(model, data, q), atol=1e-12)
        np.testing.assert_allclose(
            loaded.regressor(q, qd, a, w)[:, -1], bare.regressor(q, qd, a, w)[:, -1], rtol=0, atol=1e-12
        )


def test_parameter_entries_by_link_joint_and_combination(ur5):
    urdf = read_robot_description(UR5)
    by_link = UrdfRobot(urdf, "tool0", parameters=["forearm_link", "0.5*wrist_1_link.Izz - 2e-1*wrist_2_link.mx"])
    by_joint = UrdfRobot(urdf, "tool0", parameters=["elbow_joint", "0.5*wrist_1_joint.Izz - 0.2*wrist_2_joint.mx"])
    np.testing.assert_array_equal(by_link.nominal_parameters, by_joint.nominal_parameters)
    assert by_link.parameter_count == 12 and by_link.parameter_names[:2] == ("forearm_link.m", "forearm_link.mx")
    model = reference_model(UR5)
    wrist_1, wrist_2 = (model.inertias[model.getJointId(f"wrist_{i}_joint")].toDynamicParameters() for i in (1, 2))
    np.testing.assert_array_equal(by_link.nominal_parameters[:10], model.inertias[3].toDynamicParameters())
    assert by_link.nominal_parameters[10] == pytest.approx(0.5 * wrist_1[9] - 0.2 * wrist_2[1], rel=1e-15)
    assert by_link.parameter_names[-1] == KNOWN_REST and by_link.nominal_parameters[-1] == 1.0
    assert ur5.parameter_count == 60 and KNOWN_REST not in ur5.parameter_names and ur5.estimated_by_default.all()


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        (["link7.Izz"], r"names 'link7\.Izz'.*valid names: shoulder_link\.m, "),
        (["0.5*wrist_1_link.Izq"], r"names 'wrist_1_link\.Izq'"),
        (["2 wrist_1_link.Izz"], "cannot read parameter entry"),
        (["wrist_1_link.Izz", "wrist_1_joint.Izz"], "linearly dependent"),
        ([], "parameters is empty"),
    ],
)
def test_parametrization_errors(parameters, message):
    with pytest.raises(ValueError, match=message):
        UrdfRobot(read_robot_description(UR5), "tool0", parameters=parameters)


def test_construction_errors():
    urdf = read_robot_description(UR5)
    with pytest.raises(ValueError, match=r"'planar' coordinates need 2 .* robot has 6: a 6-joint arm\. Lock 4"):
        UrdfRobot(urdf, "tool0", "planar")
    with pytest.raises(ValueError, match="tool frame 'tool9'"):
        UrdfRobot(urdf, "tool9")
    with pytest.raises(ValueError, match="coordinates must be one of"):
        UrdfRobot(urdf, "tool0", "cartesian")
    with pytest.raises(ValueError, match="not joints of the robot"):
        UrdfRobot(urdf, "tool0", locked_joints={"wrist_9_joint": 0.0})
    with pytest.raises(ValueError, match="payload link 'gripper'"):
        UrdfRobot(urdf, "tool0", payload=Payload("gripper", 1.0))
    with pytest.raises(ValueError, match="orientation_reference must be a 3x3 rotation"):
        UrdfRobot(urdf, "tool0", orientation_reference=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="ik_seed needs 6 entries"):
        UrdfRobot(urdf, "tool0", ik_seed=np.zeros(7))


# --------------------------------------------------------------------- the SCARA twin of eq. (40)
def scara_states(rng, count=20):
    q = np.column_stack([rng.uniform(-np.pi, np.pi, count), rng.choice([-1, 1], count) * rng.uniform(0.3, 2.8, count)])
    return zip(q, *rng.normal(size=(3, count, 2)), strict=True)


def test_scara_twin_parameters(scara_twin):
    assert scara_twin.parameter_count == 3 and KNOWN_REST not in scara_twin.parameter_names
    np.testing.assert_allclose(scara_twin.nominal_parameters, PAPER_BETA, rtol=0, atol=1e-12)


def test_scara_twin_equals_analytic_scara(scara_twin, paper_scara):
    rng = np.random.default_rng(12)
    for q, qd, a, w in scara_states(rng):
        beta = PAPER_BETA if rng.uniform() < 0.5 else PAPER_BETA * rng.uniform(0.5, 2.0, 3)
        for method, arguments in (
            ("forward_kinematics", (q,)),
            ("jacobian", (q,)),
            ("jacobian_dot", (q, qd)),
            ("tool_rotation", (q,)),
            ("inertia", (q, beta)),
            ("coriolis", (q, qd, beta)),
            ("gravity", (q, beta)),
            ("bias_forces", (q, qd, beta)),
            ("regressor", (q, qd, a, w)),
            ("inertia_basis", (q,)),
            ("coriolis_basis", (q, qd)),
            ("gravity_basis", (q,)),
        ):
            twin, analytic = getattr(scara_twin, method)(*arguments), getattr(paper_scara, method)(*arguments)
            np.testing.assert_allclose(twin, analytic, rtol=0, atol=1e-12, err_msg=method)
        np.testing.assert_allclose(
            scara_twin.inertia(q, scara_twin.nominal_parameters), paper_scara.inertia(q, PAPER_BETA), atol=1e-12
        )


@pytest.mark.parametrize("branch", ["up", "down"])
def test_scara_twin_inverse_kinematics_equals_analytic(scara_twin, paper_scara, branch):
    rng = np.random.default_rng(13)
    for q, _, _, _ in scara_states(rng, 10):
        x = paper_scara.forward_kinematics(q)
        twin, analytic = scara_twin.inverse_kinematics(x, branch), paper_scara.inverse_kinematics(x, branch)
        np.testing.assert_allclose(np.angle(np.exp(1j * (twin - analytic))), 0.0, rtol=0, atol=1e-12)
        assert np.sign(twin[1]) == (-1 if branch == "up" else 1)
    with pytest.raises(ValueError, match="out of the robot's reach"):
        scara_twin.inverse_kinematics(np.array([0.2, 0.0]), branch)
    with pytest.raises(ValueError, match="elbow branch"):
        scara_twin.inverse_kinematics(np.array([-0.1, 0.3]), "seed")


# --------------------------------------------------------------------- robot descriptions
def test_read_robot_description(tmp_path, monkeypatch):
    assert "<robot" in read_robot_description(UR5)
    assert read_robot_description(str(SCARA_URDF)) == SCARA_URDF.read_text()
    share = tmp_path / "prefix" / "share" / "my_robot" / "urdf"
    share.mkdir(parents=True)
    (share / "arm.urdf").write_text("<robot name='arm'/>")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{tmp_path / 'elsewhere'}:{tmp_path / 'prefix'}")
    assert read_robot_description("package://my_robot/urdf/arm.urdf") == "<robot name='arm'/>"
    with pytest.raises(FileNotFoundError, match=r"looked in:\n.*elsewhere/share/my_robot/urdf/gone\.urdf"):
        read_robot_description("package://my_robot/urdf/gone.urdf")
    with pytest.raises(FileNotFoundError, match="no such file"):
        read_robot_description(str(tmp_path / "missing.urdf"))


@pytest.mark.parametrize("parameters", [None, ["wrist_3_link"]])
def test_inertia_at_other_parameters_from_crba_equals_the_regressor_columns(parameters):
    """M(q, beta) for a beta other than the nominal one (a model rebuilt with those inertias, crba) equals
    the columns Y(q, 0, e_j, 0) beta of the regressor; and a body with no mass falls back to those columns."""
    robot = robots.ur5(parameters=parameters, ik_seed=UR5_SEED)
    rng = np.random.default_rng(8)
    zero = np.zeros(robot.dof)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, robot.dof)
        beta = robot.nominal_parameters * rng.uniform(0.8, 1.2, robot.parameter_count)
        if parameters is not None:
            beta[-1] = 1.0
        columns = np.column_stack(
            [robot.regressor(q, zero, unit, zero, gravity=False) @ beta for unit in np.eye(robot.dof)]
        )
        np.testing.assert_allclose(robot.inertia(q, beta), columns, rtol=0.0, atol=1e-12 * np.abs(columns).max())
    massless = beta.copy()
    massless[0] = 0.0
    columns = np.column_stack(
        [robot.regressor(q, zero, unit, zero, gravity=False) @ massless for unit in np.eye(robot.dof)]
    )
    np.testing.assert_allclose(robot.inertia(q, massless), columns, rtol=0.0, atol=1e-12 * np.abs(columns).max())
