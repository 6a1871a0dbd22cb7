"""A robot described by a URDF, eq. (1), through pinocchio: its tool's kinematics in task
coordinates (planar, or the tool's pose), the inverse kinematics, and the dynamics of
``urdf_dynamics`` (linear in beta, Property 3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from adaptive_force_control.models.payload import Payload
from adaptive_force_control.models.robot_model import ELBOW_BRANCHES, RobotModel
from adaptive_force_control.models.urdf_dynamics import JointSpaceDynamics
from adaptive_force_control.models.urdf_kernels import FRAME_ROWS, tool_terms

#: joints each task-coordinate choice needs
COORDINATE_JOINTS = {"planar": 2, "pose": 6}
POSITION_DIMENSION = {"planar": 2, "pose": 3}
SEED_BRANCH = "seed"
IK_TOLERANCE = 1e-12
IK_ITERATIONS = 200
IK_DAMPING = 1e-3
IK_MAX_STEP = 0.5


def _wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles mapped into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


class UrdfRobot(RobotModel):
    """An n-joint robot from URDF text, eq. (1), with task coordinates x of the tool frame (eq. 4-6 build on x).

    ``coordinates`` "planar" (2 joints): x = (x, y) of the tool origin in the world frame.
    "pose" (6 joints): x = [p; theta], p the tool origin, theta the roll-pitch-yaw angles
    (pinocchio's convention, R = Rz Ry Rx) of R_ref^T R_tool, R_ref = ``orientation_reference``.
    R_ref defaults to the identity. ``locked_joints`` fix joints at the given positions (e.g. a
    gripper's fingers, or one joint of a 7-joint arm). ``gravity`` is the world-frame gravity vector.
    ``parameters`` and ``payload`` choose beta, see JointSpaceDynamics.
    """

    def __init__(
        self,
        urdf: str,
        tool_frame: str,
        coordinates: str = "pose",
        parameters: Sequence[str] | None = None,
        payload: Payload | None = None,
        locked_joints: Mapping[str, float] | None = None,
        orientation_reference: np.ndarray | None = None,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        ik_seed: Sequence[float] | None = None,
    ):
        model = build_model(urdf, locked_joints, gravity)
        if coordinates not in COORDINATE_JOINTS:
            raise ValueError(f"coordinates must be one of {tuple(COORDINATE_JOINTS)}, got {coordinates!r}")
        if model.nv != COORDINATE_JOINTS[coordinates] or model.nq != model.nv:
            raise ValueError(_joint_count_message(model, coordinates))
        if not model.existFrame(tool_frame):
            raise ValueError(
                f"tool frame {tool_frame!r} is not in the URDF; frames: {', '.join(f.name for f in model.frames)}"
            )
        self.coordinates = coordinates
        self.dynamics = JointSpaceDynamics(model, parameters, payload)
        self.model, self.data = self.dynamics.model, self.dynamics.model.createData()
        self.tool_frame = self.model.getFrameId(tool_frame)
        self.dof = self.model.nv
        self.position_dimension = POSITION_DIMENSION[coordinates]
        self.parameter_names = self.dynamics.parameter_names
        self.parameter_count = self.dynamics.parameter_count
        self.nominal_parameters = self.dynamics.nominal_parameters
        self.estimated_by_default = self.dynamics.estimated_by_default
        reference = np.eye(3) if orientation_reference is None else np.asarray(orientation_reference, dtype=float)
        if (
            reference.shape != (3, 3)
            or not np.allclose(reference.T @ reference, np.eye(3), atol=1e-9)
            or np.linalg.det(reference) < 0.0
        ):
            raise ValueError("orientation_reference must be a 3x3 rotation matrix")
        self.orientation_reference = reference
        #: R_ref^T, C-contiguous
        self.reference_transposed = np.ascontiguousarray(reference.T)
        self.ik_seed = np.zeros(self.dof) if ik_seed is None else np.array(ik_seed, dtype=float)
        if self.ik_seed.shape != (self.dof,):
            raise ValueError(f"ik_seed needs {self.dof} entries, got {self.ik_seed.shape}")
        #: the last configuration's (x, J) and the last state's dJ/dt, keyed by the bytes of q (and qd)
        self._pose_key: bytes | None = None
        self._pose_value: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._rate_key: bytes | None = None
        self._rate_value = np.zeros(0)
        self._zero_velocity = np.zeros(self.dof)
        self._zero_frame_jacobian = np.zeros((FRAME_ROWS, self.dof))

    # ------------------------------------------------------------------ kinematics
    def _tool_placement(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool_frame)

    def frame_terms(
        self, q: np.ndarray, qd: np.ndarray, rates: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tool frame's p, R_tool and LOCAL_WORLD_ALIGNED Jacobian (and its time variation along qd when
        ``rates``, else zeros), from one pinocchio pass: what urdf_kernels.tool_terms takes."""
        frame = pin.LOCAL_WORLD_ALIGNED
        if rates:
            pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        else:
            pin.computeJointJacobians(self.model, self.data, q)
        placement = pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        frame_jacobian = pin.getFrameJacobian(self.model, self.data, self.tool_frame, frame)
        if rates:
            frame_jacobian_dot = pin.getFrameJacobianTimeVariation(self.model, self.data, self.tool_frame, frame)
        else:
            frame_jacobian_dot = self._zero_frame_jacobian
        return placement.translation, placement.rotation, frame_jacobian, frame_jacobian_dot

    def _tool_terms(self, q: np.ndarray, qd: np.ndarray, rates: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, J, dJ/dt (zeros unless ``rates``) as read-only arrays: pinocchio, then urdf_kernels.tool_terms."""
        translation, rotation, frame_jacobian, frame_jacobian_dot = self.frame_terms(q, qd, rates)
        terms = tool_terms(
            self.coordinates == "pose",
            self.reference_transposed,
            translation,
            rotation,
            frame_jacobian,
            frame_jacobian_dot,
            qd,
            rates,
        )
        for array in terms:
            array.flags.writeable = False
        return terms

    def _pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) and J(q), computed once per configuration (one kinematics pass serves both).

        The arrays are shared by the calls at the same q, hence read-only.
        """
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        if key != self._pose_key:
            x, jacobian, _ = self._tool_terms(q, self._zero_velocity, False)
            self._pose_key, self._pose_value = key, (x, jacobian)
        return self._pose_value

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        return self._pose(q)[0]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J = dx/dq: [J_v; E(theta)^-1 R_ref^T J_w] of the LOCAL_WORLD_ALIGNED tool-frame Jacobian."""
        return self._pose(q)[1]

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dJ/dt along qd: [dJ_v/dt; E^-1 (R_ref^T dJ_w/dt - dE/dt J_theta)], J_theta = E^-1 R_ref^T J_w."""
        return self.kinematics(q, qd)[2]

    def kinematics(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, J and dJ/dt from one pinocchio pass: computeJointJacobiansTimeVariation computes the joint
        placements and Jacobians as well as their time variation."""
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        pose_key, rate_key = q.tobytes(), q.tobytes() + qd.tobytes()
        if pose_key != self._pose_key or rate_key != self._rate_key:
            x, jacobian, jacobian_dot = self._tool_terms(q, qd, True)
            self._pose_key, self._pose_value = pose_key, (x, jacobian)
            self._rate_key, self._rate_value = rate_key, jacobian_dot
        return (*self._pose_value, self._rate_value)

    def tool_rotation(self, q: np.ndarray) -> np.ndarray:
        """R_tool in the world frame; "planar": the 2x2 rotation by the angle of the tool's x axis in the xy plane."""
        rotation = self._tool_placement(q).rotation
        if self.coordinates == "pose":
            return rotation.copy()
        angle = math.atan2(rotation[1, 0], rotation[0, 0])
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s], [s, c]])

    def _task_error(self, target: np.ndarray, q: np.ndarray) -> np.ndarray:
        error = target - self.forward_kinematics(q)
        if self.coordinates == "pose":
            error[3:] = _wrap_angle(error[3:])
        return error

    def _newton(self, target: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """Damped-least-squares Newton from ``seed`` until |x(q) - target| < IK_TOLERANCE; None if it stalls.

        One more step after that brings q itself to rounding level (|dq| ~ |J^-1| |dx|).
        """
        q = seed.copy()
        for _ in range(IK_ITERATIONS):
            error = self._task_error(target, q)
            converged = np.linalg.norm(error) < IK_TOLERANCE
            jacobian = self.jacobian(q)
            step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + IK_DAMPING**2 * np.eye(self.dof), error)
            q = q + step * min(1.0, IK_MAX_STEP / max(np.linalg.norm(step), 1e-300))
            if converged:
                return q
        return None

    def inverse_kinematics(self, x: np.ndarray, branch: str) -> np.ndarray:
        """Numerical inverse kinematics (damped-least-squares Newton to 1e-12), angles in [-pi, pi).

        "planar": ``branch`` "up" (q2 < 0) or "down" (q2 > 0), as ScaraRobot; "pose": "seed", starting from ik_seed.
        """
        target = np.asarray(x, dtype=float)
        if self.coordinates == "pose":
            if branch != SEED_BRANCH:
                raise ValueError(f"'pose' coordinates take branch {SEED_BRANCH!r} (start from ik_seed), got {branch!r}")
            q = self._newton(target, self.ik_seed)
            if q is None:
                raise ValueError(f"pose {tuple(target)} is out of reach from ik_seed {tuple(self.ik_seed)}")
            return q
        if branch not in ELBOW_BRANCHES:
            raise ValueError(f"elbow branch must be one of {ELBOW_BRANCHES}, got {branch!r}")
        elbow = -1.0 if branch == "up" else 1.0
        for shoulder in np.linspace(-math.pi, math.pi, 8, endpoint=False):
            q = self._newton(target, np.array([shoulder, elbow * math.pi / 2.0]))
            if q is not None:
                q = _wrap_angle(q)
                if elbow * q[1] > 0.0:
                    return q
        raise ValueError(f"point {tuple(target)} is out of the robot's reach on the {branch!r} branch")

    # ------------------------------------------------------------------ dynamics (JointSpaceDynamics)
    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        return self.dynamics.regressor(q, qd, acceleration, velocity, gravity)

    def inertia(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        return self.dynamics.inertia(q, beta)

    def coriolis(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        return self.dynamics.coriolis(q, qd, beta)

    def gravity(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        return self.dynamics.gravity(q, beta)

    def bias_forces(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        return self.dynamics.bias_forces(q, qd, beta)

    def inertia_basis(self, q: np.ndarray) -> np.ndarray:
        return self.dynamics.inertia_basis(q)

    def coriolis_basis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self.dynamics.coriolis_basis(q, qd)

    def gravity_basis(self, q: np.ndarray) -> np.ndarray:
        return self.dynamics.gravity_basis(q)


def _joint_count_message(model: pin.Model, coordinates: str) -> str:
    """Why the robot's joints do not fit the coordinates, and how to make them fit."""
    wanted = COORDINATE_JOINTS[coordinates]
    have = f"{coordinates!r} coordinates need {wanted} one-dimensional joints, but the robot has {model.nv}"
    if model.nq != model.nv:
        return f"{have} velocities in a configuration of {model.nq} (continuous or free joints are not supported)"
    if model.nv > wanted:
        extra = model.nv - wanted
        example = f", e.g. locked_joints={{{model.names[model.njoints - 1]!r}: 0.0}}" if extra == 1 else ""
        return f"{have}: a {model.nv}-joint arm. Lock {extra} joint(s) with locked_joints to make it {wanted}{example}"
    return f"{have}: a {model.nv}-joint robot cannot move its tool in these coordinates; choose the other coordinates"


def build_model(urdf: str, locked_joints: Mapping[str, float] | None, gravity: Sequence[float]) -> pin.Model:
    """pinocchio model of the URDF text with ``locked_joints`` fixed at their positions and the given gravity."""
    model = pin.buildModelFromXML(urdf)
    if locked_joints:
        unknown = [name for name in locked_joints if not model.existJointName(name)]
        if unknown:
            raise ValueError(f"locked_joints {unknown} are not joints of the robot; joints: {list(model.names[1:])}")
        reference = pin.neutral(model)
        for name, position in locked_joints.items():
            joint = model.joints[model.getJointId(name)]
            if joint.nq != 1:
                raise ValueError(f"locked joint {name!r} has {joint.nq} configuration entries; only 1 is supported")
            reference[joint.idx_q] = float(position)
        model = pin.buildReducedModel(model, [model.getJointId(name) for name in locked_joints], reference)
    gravity = np.asarray(gravity, dtype=float)
    if gravity.shape != (3,):
        raise ValueError(f"gravity must be a 3-vector, got {gravity}")
    model.gravity = pin.Motion(gravity, np.zeros(3))
    return model
