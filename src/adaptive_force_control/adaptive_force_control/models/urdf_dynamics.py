"""The joint-space dynamics of a URDF robot, eq. (1), through pinocchio: linear in beta (Property 3).

The dynamics are those of pinocchio's rigid-body model, written in the standard inertial
parameters pi (10 per joint: m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz about the joint
frame). The controller's parameters are beta = T pi for chosen rows T; the rest of pi stays at
its URDF value and enters as one known parameter "known_rest" (the paper's beta_R).
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from adaptive_force_control.models.payload import Payload
from adaptive_force_control.models.urdf_kernels import combined_regressor, regressor_arguments

PARAMETER_SUFFIXES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
ALL_PARAMETERS = "*"
KNOWN_REST = "known_rest"
KNOWN_REST_TOLERANCE = 1e-12
#: below this mass (kg) a body's inertia is not rebuilt from its dynamic parameters (c = m c / m)
MIN_BODY_MASS = 1e-6

_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_TERM = re.compile(rf"\s*(?P<sign>[+-])?\s*(?:(?P<coefficient>{_NUMBER})\s*\*\s*)?(?P<name>[A-Za-z_][\w/]*\.\w+)\s*")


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
        #: a copy whose gravity is set to 4 s g for each regressor evaluation (see physical_regressor)
        self.scaled_model = pin.Model(self.model)
        self.scaled_data = self.scaled_model.createData()
        #: the scaled model's gravity (a reference into it: setting its linear part sets the model's gravity)
        self._scaled_gravity = self.scaled_model.gravity
        self._gravity = np.array(self.model.gravity.linear)
        self.dof = self.model.nv
        self._zero = np.zeros(self.dof)
        self._no_mapping = np.zeros((0, 0))
        self._zero_rows = np.zeros((self.dof, 10 * (self.model.njoints - 1)))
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
        #: P of Y_beta = Y_pi P as urdf_kernels.combined_regressor takes it (empty: P = I)
        self.parameter_map = np.zeros((0, 0)) if self._pi_of_beta is None else np.ascontiguousarray(mapping)
        self.parameter_names = tuple(names)
        self.parameter_count = len(names)
        self.nominal_parameters = nominal
        self.nominal_parameters.flags.writeable = False
        self._nominal_bytes = self.nominal_parameters.tobytes()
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
        """Y_pi with Y_pi pi = M(q) a + C(q, qd) w [+ g(q)] (Property 3), shape (n, 10 n), in two pinocchio calls.

        pinocchio's C satisfies C(q, v) w = C(q, w) v, so with h(v) = C(q, v) v and s = |qd| / |w|
        (both arguments of the same size) C(q, qd) w = [h(qd + s w) - h(qd - s w)] / (4 s); and
        pinocchio's regressor Y(q, v, a) (Y pi = M a + h(v) + g) is linear in a and in the gravity
        vector, so [Y(q, qd + s w, 4 s a; gravity 4 s g) - Y(q, qd - s w, 0; no gravity)] / (4 s) is Y_pi
        (urdf_kernels.regressor_arguments, regressor_terms, urdf_kernels.combined_regressor).
        """
        polarized, four_s, plus, scaled, minus = regressor_arguments(
            _floats(qd), _floats(acceleration), _floats(velocity)
        )
        y_plus, y_minus = self.regressor_terms(q, polarized, four_s, plus, scaled, minus, gravity)
        return combined_regressor(y_plus, y_minus, four_s, self._no_mapping)

    def regressor_terms(
        self,
        q: np.ndarray,
        polarized: bool,
        four_s: float,
        plus: np.ndarray,
        scaled_acceleration: np.ndarray,
        minus: np.ndarray,
        gravity: bool,
    ) -> tuple[np.ndarray, np.ndarray]:
        """pinocchio's two regressors of physical_regressor for urdf_kernels.regressor_arguments' output:
        Y(q, qd + s w, 4 s a; gravity 4 s g) and Y(q, qd - s w, 0; no gravity), or (Y(q, 0, a), 0) when
        not ``polarized`` (qd or w zero)."""
        if not polarized:
            model, data = (self.model, self.data) if gravity else (self.free_model, self.free_data)
            return pin.computeJointTorqueRegressor(model, data, q, self._zero, scaled_acceleration), self._zero_rows
        if gravity:
            self._scaled_gravity.linear = four_s * self._gravity
            model, data = self.scaled_model, self.scaled_data
        else:
            model, data = self.free_model, self.free_data
        y_plus = pin.computeJointTorqueRegressor(model, data, q, plus, scaled_acceleration)
        return y_plus, pin.computeJointTorqueRegressor(self.free_model, self.free_data, q, minus, self._zero)

    def regressor(
        self, q: np.ndarray, qd: np.ndarray, acceleration: np.ndarray, velocity: np.ndarray, gravity: bool = True
    ) -> np.ndarray:
        """Y_beta = Y_pi P (P = pinv(T), and the known_rest column), Y_beta beta = M a + C w + g of (1)."""
        polarized, four_s, plus, scaled, minus = regressor_arguments(
            _floats(qd), _floats(acceleration), _floats(velocity)
        )
        y_plus, y_minus = self.regressor_terms(q, polarized, four_s, plus, scaled, minus, gravity)
        return combined_regressor(y_plus, y_minus, four_s, self.parameter_map)

    def _is_nominal(self, beta: np.ndarray) -> bool:
        """beta == the nominal parameters (equal bytes first: the cheap test the plant's true beta passes)."""
        nominal = self.nominal_parameters
        if beta is nominal or (isinstance(beta, np.ndarray) and beta.tobytes() == self._nominal_bytes):
            return True
        return np.array_equal(beta, nominal)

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


def _floats(values: np.ndarray) -> np.ndarray:
    """A C-contiguous float64 array (what the kernels take)."""
    return np.ascontiguousarray(values, dtype=np.float64)
