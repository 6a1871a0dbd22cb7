"""A robot described by a URDF, eq. (1), through pinocchio: dynamics linear in beta (Property 3).

The joint-space dynamics are those of pinocchio's rigid-body model, written in the standard
inertial parameters pi (10 per joint: m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the joint
frame). The controller's parameters are beta = T pi for chosen rows T; the rest of pi stays at
its URDF value and enters as one known parameter "known_rest" (the paper's beta_R).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from adaptive_force_control.models.payload import Payload
from adaptive_force_control.models.robot_model import RobotModel

PARAMETER_SUFFIXES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
ALL_PARAMETERS = "*"
KNOWN_REST = "known_rest"
#: joints each task-coordinate choice needs
COORDINATE_JOINTS = {"planar": 2, "pose": 6}
POSITION_DIMENSION = {"planar": 2, "pose": 3}
ELBOW_BRANCHES = ("up", "down")
SEED_BRANCH = "seed"
IK_TOLERANCE = 1e-12
IK_ITERATIONS = 200
IK_DAMPING = 1e-3
IK_MAX_STEP = 0.5
KNOWN_REST_TOLERANCE = 1e-12
#: below this mass (kg) a body's inertia is not rebuilt from its dynamic parameters (c = m c / m)
MIN_BODY_MASS = 1e-6

_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_TERM = re.compile(rf"\s*(?P<sign>[+-])?\s*(?:(?P<coefficient>{_NUMBER})\s*\*\s*)?(?P<name>[A-Za-z_][\w/]*\.\w+)\s*")


def _wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles mapped into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


class JointSpaceDynamics:
    """M(q), C(q, qd), g(q) of (1) for a pinocchio model, linear in beta = T pi (Property 3).

    Each ``parameters`` entry adds rows to T: a link (or joint) name its 10 parameters, "*" all of
    them, or a linear combination such as "link1.Izz + 0.1296*link2.m + link2.Izz". With P = pinv(T),
    Y_beta = Y_pi P, and the part of pi that T does not see, (I - P T) pi_nominal, is one more
    parameter "known_rest" of value 1 with column Y_pi (I - P T) pi_nominal, left out when that
    column vanishes. ``payload`` is added to the inertia of the joint that carries ``payload.link``.
    """

    def __init__(self, model: pin.Model, parameters: Sequence[str] | None = None, payload: Payload | None = None):
        self.model = pin.Model(model)
        if payload is not None:
            self._attach(payload)
        self.free_model = pin.Model(self.model)
        self.free_model.gravity = pin.Motion.Zero()
        self.data = self.model.createData()
        self.free_data = self.free_model.createData()
        self.dof = self.model.nv
        self._zero = np.zeros(self.dof)
        self.physical_names, self._blocks, self._singles = self._physical_names()
        self.physical_parameters = np.concatenate(
            [self.model.inertias[joint].toDynamicParameters() for joint in range(1, self.model.njoints)]
        )
        rows, names = self._parameter_rows([ALL_PARAMETERS] if parameters is None else list(parameters))
        pseudo_inverse = np.linalg.pinv(rows)
        rest = self.physical_parameters - pseudo_inverse @ (rows @ self.physical_parameters)
        mapping = pseudo_inverse
        nominal = rows @ self.physical_parameters
        if not self._column_vanishes(rest):
            mapping = np.column_stack([pseudo_inverse, rest])
            names = [*names, KNOWN_REST]
            nominal = np.append(nominal, 1.0)
        self._pi_of_beta: np.ndarray | None = None if np.array_equal(mapping, np.eye(len(rest))) else mapping
        self.parameter_names = tuple(names)
        self.parameter_count = len(names)
        self.nominal_parameters = nominal
        self.nominal_parameters.flags.writeable = False
        self.estimated_by_default = np.array([name != KNOWN_REST for name in names])
        #: (model, data, physical parameters it holds) for M(q) at parameters other than the nominal ones
        self._estimate: tuple[pin.Model, pin.Data, np.ndarray] | None = None

    # ------------------------------------------------------------------ parameters
    def _attach(self, payload: Payload) -> None:
        """Add the payload to the inertia of the joint carrying ``payload.link``."""
        if not self.model.existFrame(payload.link):
            raise ValueError(f"payload link {payload.link!r} is not a frame of the robot")
        frame = self.model.frames[self.model.getFrameId(payload.link)]
        body = pin.Inertia(payload.mass, np.array(payload.center_of_mass, dtype=float), payload.inertia_matrix())
        joint = frame.parentJoint
        if joint == 0:
            raise ValueError(f"payload link {payload.link!r} is fixed to the world: it adds no dynamics")
        self.model.inertias[joint] = self.model.inertias[joint] + frame.placement.act(body)

    def _physical_names(self) -> tuple[list[str], dict[str, list[int]], dict[str, int]]:
        """Names "<child link>.<suffix>" of pi; link or joint name -> its 10 indices; "<link|joint>.<suffix>" -> one."""
        names: list[str] = []
        blocks: dict[str, list[int]] = {}
        singles: dict[str, int] = {}
        for joint in range(1, self.model.njoints):
            joint_name = self.model.names[joint]
            joint_frame = self.model.getFrameId(joint_name, pin.JOINT)
            link = next(
                frame.name
                for frame in self.model.frames
                if frame.type == pin.BODY and frame.parentFrame == joint_frame and frame.parentJoint == joint
            )
            first = len(names)
            names += [f"{link}.{suffix}" for suffix in PARAMETER_SUFFIXES]
            indices = list(range(first, first + len(PARAMETER_SUFFIXES)))
            for prefix in (link, joint_name):
                blocks[prefix] = indices
                for suffix, index in zip(PARAMETER_SUFFIXES, indices, strict=True):
                    singles[f"{prefix}.{suffix}"] = index
        return names, blocks, singles

    def _parameter_rows(self, entries: list[str]) -> tuple[np.ndarray, list[str]]:
        """Rows T of beta = T pi and the name of each beta_i, from the ``parameters`` entries."""
        count = len(self.physical_names)
        rows: list[np.ndarray] = []
        names: list[str] = []
        for entry in entries:
            text = entry.strip()
            if text == ALL_PARAMETERS:
                rows += list(np.eye(count))
                names += self.physical_names
            elif text in self._blocks:
                for index in self._blocks[text]:
                    rows.append(np.eye(count)[index])
                    names.append(self.physical_names[index])
            else:
                rows.append(self._combination(text))
                names.append(text)
        if not rows:
            raise ValueError("parameters is empty: name at least one parameter to estimate (or '*' for all)")
        matrix = np.array(rows)
        if np.linalg.matrix_rank(matrix) < len(rows):
            raise ValueError(f"the parameters entries are linearly dependent: {entries}")
        return matrix, names

    def _combination(self, text: str) -> np.ndarray:
        """The row of a linear combination such as "link1.Izz + 0.1296*link2.m"."""
        row = np.zeros(len(self.physical_names))
        position = 0
        while position < len(text):
            term = _TERM.match(text, position)
            if term is None or term.end() == position or (position > 0 and term["sign"] is None):
                raise ValueError(
                    f"cannot read parameter entry {text!r}: expected a link or joint name, '*', or a sum of "
                    f"[number*]<link>.<{'|'.join(PARAMETER_SUFFIXES)}> terms"
                )
            name = term["name"]
            if name not in self._singles:
                raise ValueError(
                    f"parameter entry {text!r} names {name!r}, which the robot does not have; valid names: "
                    + ", ".join(self.physical_names)
                )
            sign = -1.0 if term["sign"] == "-" else 1.0
            coefficient = float(term["coefficient"]) if term["coefficient"] else 1.0
            row[self._singles[name]] += sign * coefficient
            position = term.end()
        return row

    def _column_vanishes(self, rest: np.ndarray) -> bool:
        """Whether Y_pi rest is zero on random states, relative to |Y_pi| |pi| (then known_rest is left out)."""
        rng = np.random.default_rng(0)
        for _ in range(4):
            q = pin.normalize(self.model, rng.uniform(-np.pi, np.pi, self.model.nq))
            qd, a, w = rng.normal(size=(3, self.dof))
            y = self.physical_regressor(q, qd, a, w, True)
            scale = np.linalg.norm(y) * np.linalg.norm(self.physical_parameters)
            if np.linalg.norm(y @ rest) > KNOWN_REST_TOLERANCE * scale:
                return False
        return True

    # ------------------------------------------------------------------ dynamics
    def physical_regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool
    ) -> np.ndarray:
        """Y_pi with Y_pi pi = M(q) a + C(q, qd) w [+ g(q)] (Property 3), shape (n, 10 n).

        pinocchio's C satisfies C(q, v) w = C(q, w) v, so C(q, qd) w = [h(qd + s w) - h(qd - s w)] / (4 s)
        with h(v) = C(q, v) v; s = |qd| / |w| keeps both arguments of the same size.
        """
        model, data = (self.model, self.data) if gravity else (self.free_model, self.free_data)
        y = pin.computeJointTorqueRegressor(model, data, q, self._zero, acceleration)
        speed_squared, size_squared = qd @ qd, velocity @ velocity
        if speed_squared > 0.0 and size_squared > 0.0:
            s = math.sqrt(speed_squared / size_squared)
            scaled = s * velocity
            model, data = self.free_model, self.free_data
            ahead = pin.computeJointTorqueRegressor(model, data, q, qd + scaled, self._zero)
            ahead -= pin.computeJointTorqueRegressor(model, data, q, qd - scaled, self._zero)
            ahead *= 0.25 / s
            y += ahead
        return y

    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        """Y_beta = Y_pi P (P = pinv(T), and the known_rest column), Y_beta beta = M a + C w + g of (1)."""
        physical = self.physical_regressor(q, qd, acceleration, velocity, gravity)
        return physical if self._pi_of_beta is None else physical @ self._pi_of_beta

    def _is_nominal(self, beta: np.ndarray) -> bool:
        return beta is self.nominal_parameters or np.array_equal(beta, self.nominal_parameters)

    def _model_with(self, beta: np.ndarray) -> tuple[pin.Model, pin.Data] | None:
        """A copy of the model whose inertias are pi(beta), or None if some body's mass is too small for that.

        M(q) is linear in each body's spatial inertia, which pinocchio rebuilds exactly (to rounding) from
        the dynamic parameters (m, m c, I about the joint) when m is not near zero; any beta then costs
        one crba instead of n regressor calls. Only bodies whose parameters changed are rebuilt.
        """
        physical = beta if self._pi_of_beta is None else self._pi_of_beta @ beta
        if self._estimate is None:
            model = pin.Model(self.free_model)
            self._estimate = (model, model.createData(), np.full_like(physical, np.nan))
        model, data, current = self._estimate
        for joint in range(1, model.njoints):
            block = slice(10 * (joint - 1), 10 * joint)
            values = physical[block]
            if np.array_equal(values, current[block]):
                continue
            if not values.any():
                model.inertias[joint] = pin.Inertia.Zero()
            elif values[0] > MIN_BODY_MASS:
                model.inertias[joint] = pin.Inertia.FromDynamicParameters(values)
            else:
                current[:] = np.nan
                return None
            current[block] = values
        return model, data

    def inertia(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """M(q) of (1): pinocchio's crba, for other parameters on a model holding them (see _model_with)."""
        if self._is_nominal(beta):
            return pin.crba(self.model, self.data, q)
        estimate = self._model_with(beta)
        if estimate is not None:
            return pin.crba(*estimate, q)
        columns = [self.regressor(q, self._zero, unit, self._zero, gravity=False) @ beta for unit in np.eye(self.dof)]
        return np.column_stack(columns)

    def coriolis(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) of (1); pinocchio's computeCoriolisMatrix for the nominal parameters."""
        if self._is_nominal(beta):
            return pin.computeCoriolisMatrix(self.model, self.data, q, qd)
        columns = [self.regressor(q, qd, self._zero, unit, gravity=False) @ beta for unit in np.eye(self.dof)]
        return np.column_stack(columns)

    def gravity(self, q: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """g(q) of (1); pinocchio's computeGeneralizedGravity for the nominal parameters."""
        if self._is_nominal(beta):
            return pin.computeGeneralizedGravity(self.model, self.data, q)
        return self.regressor(q, self._zero, self._zero, self._zero) @ beta

    def bias_forces(self, q: np.ndarray, qd: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """C(q, qd) qd + g(q) of (1); pinocchio's rnea for the nominal parameters."""
        if self._is_nominal(beta):
            return pin.rnea(self.model, self.data, q, qd, self._zero)
        return self.regressor(q, qd, self._zero, qd) @ beta

    def inertia_basis(self, q: np.ndarray) -> np.ndarray:
        """M_i(q), shape (k, n, n): column j of M_i is entry i of Y(q, 0, e_j, 0) without gravity."""
        columns = [self.regressor(q, self._zero, unit, self._zero, gravity=False) for unit in np.eye(self.dof)]
        return np.stack(columns, axis=2).transpose(1, 0, 2)

    def coriolis_basis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C_i(q, qd), shape (k, n, n): column j of C_i is entry i of Y(q, qd, 0, e_j) without gravity."""
        columns = [self.regressor(q, qd, self._zero, unit, gravity=False) for unit in np.eye(self.dof)]
        return np.stack(columns, axis=2).transpose(1, 0, 2)

    def gravity_basis(self, q: np.ndarray) -> np.ndarray:
        """g_i(q), shape (k, n)."""
        return self.regressor(q, self._zero, self._zero, self._zero).T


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
        self._reference_transposed = np.ascontiguousarray(reference.T)
        self.ik_seed = np.zeros(self.dof) if ik_seed is None else np.array(ik_seed, dtype=float)
        if self.ik_seed.shape != (self.dof,):
            raise ValueError(f"ik_seed needs {self.dof} entries, got {self.ik_seed.shape}")
        #: the last configuration's (x, J) and the last state's dJ/dt, keyed by the bytes of q (and qd)
        self._pose_key: bytes | None = None
        self._pose_value: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._rate_key: bytes | None = None
        self._rate_value = np.zeros(0)

    # ------------------------------------------------------------------ kinematics
    def _tool_placement(self, q: np.ndarray) -> pin.SE3:
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool_frame)

    def _pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) and J(q), computed once per configuration (one kinematics pass serves both).

        The arrays are shared by the calls at the same q, hence read-only.
        """
        key = q.tobytes()
        if key != self._pose_key:
            pin.computeJointJacobians(self.model, self.data, q)
            placement = pin.updateFramePlacement(self.model, self.data, self.tool_frame)
            frame_jacobian = pin.getFrameJacobian(self.model, self.data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED)
            if self.coordinates == "planar":
                x, jacobian = placement.translation[:2].copy(), frame_jacobian[:2].copy()
            else:
                theta, rates_of_omega = self._orientation_rates(placement.rotation)
                x = np.concatenate([placement.translation, theta])
                jacobian = frame_jacobian
                jacobian[3:] = rates_of_omega @ frame_jacobian[3:]
            x.flags.writeable = jacobian.flags.writeable = False
            self._pose_key, self._pose_value = key, (x, jacobian)
        return self._pose_value

    def _orientation_rates(self, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """theta and E(theta)^-1 R_ref^T, E the roll-pitch-yaw Jacobian of omega in the reference frame.

        With R = R_z(yaw) R_y(pitch) R_x(roll), omega = E d(theta)/dt for E = [R_z R_y e_x, R_z e_y, e_z],
        whose inverse is written out (pinocchio's matrixToRpy and computeRpyJacobianInverse, WORLD, in closed form).
        """
        relative = self._reference_transposed @ rotation
        (r00, _, _), (r10, _, _), (r20, r21, r22) = relative.tolist()
        yaw = math.atan2(r10, r00)
        pitch = math.atan2(-r20, math.hypot(r00, r10))
        roll = math.atan2(r21, r22)
        cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
        inverse = np.array([[cy / cp, sy / cp, 0.0], [-sy, cy, 0.0], [cy * sp / cp, sy * sp / cp, 1.0]])
        return np.array([roll, pitch, yaw]), inverse @ self._reference_transposed

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        return self._pose(q)[0]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J = dx/dq: [J_v; E(theta)^-1 R_ref^T J_w] of the LOCAL_WORLD_ALIGNED tool-frame Jacobian."""
        return self._pose(q)[1]

    def jacobian_dot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """dJ/dt along qd: [dJ_v/dt; E^-1 (R_ref^T dJ_w/dt - dE/dt J_theta)], J_theta = E^-1 R_ref^T J_w."""
        key = q.tobytes() + qd.tobytes()
        if key == self._rate_key:
            return self._rate_value
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        frame = pin.LOCAL_WORLD_ALIGNED
        frame_jacobian_dot = pin.getFrameJacobianTimeVariation(self.model, self.data, self.tool_frame, frame)
        if self.coordinates == "planar":
            frame_jacobian_dot = frame_jacobian_dot[:2].copy()
        else:
            angle_jacobian = self._pose(q)[1][3:]
            theta, rates_of_omega = self._orientation_rates(self.data.oMf[self.tool_frame].rotation)
            rpy_jacobian_dot = pin.rpy.computeRpyJacobianTimeDerivative(theta, angle_jacobian @ qd, pin.WORLD)
            inverse_rpy_jacobian = rates_of_omega @ self.orientation_reference
            frame_jacobian_dot[3:] = rates_of_omega @ frame_jacobian_dot[3:] - inverse_rpy_jacobian @ (
                rpy_jacobian_dot @ angle_jacobian
            )
        frame_jacobian_dot.flags.writeable = False
        self._rate_key, self._rate_value = key, frame_jacobian_dot
        return frame_jacobian_dot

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
