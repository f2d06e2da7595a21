"""Rigid-body arm dynamics on pinocchio.

An :class:`Arm` wraps a ``pinocchio.Model`` (the description, built once) and one
``pinocchio.Data`` (the workspace, reused by every call), following pinocchio's
model/data split. It can be built from a Denavit-Hartenberg table
(:meth:`Arm.from_dh`) or from a URDF file (:meth:`Arm.from_urdf`). A DH arm checks its
table when it is built but builds its pinocchio model on first use (pinocchio is
imported then): reading its joint count, names and limits, or bounding its inertia
(:meth:`Arm.inertia_bounds`), as ``dfl validate`` does, needs no pinocchio.

The equation of motion is the paper's eq. (2) in the equivalent form::

    M(q) qdd + c(q, qd) + g(q) = tau

with ``M`` the joint-space inertia (the paper's ``A(q)``), ``c`` the Coriolis and
centripetal torques (``B(q)[qd qd] + C(q)[qd^2]``) and ``g`` the gravity torques.
Units: rad, rad/s, rad/s^2, N*m, kg*m^2.

Instances are not thread-safe (one shared workspace); use :meth:`Arm.copy` per thread.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from .._lazy import lazy_module
from .._validation import as_vector
from .inertia import check_inertia_tensor

if TYPE_CHECKING:
    import pinocchio as pin
    from numpy.typing import ArrayLike

    from .urdf import LockedJoint, UrdfJoint

__all__ = ["Arm", "DHJoint", "LinkInertia", "check_inertia_tensor"]

if not TYPE_CHECKING:
    pin = lazy_module("pinocchio")

_REVOLUTE_JOINTS = frozenset({"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"})


@dataclass(frozen=True)
class DHJoint:
    """One revolute joint in Denavit-Hartenberg form (lengths m, angles rad).

    For ``convention="standard"`` (Paul / Corke) the link transform is
    ``Rz(q + offset) Tz(d) Tx(a) Rx(alpha)``; for ``convention="modified"``
    (Craig) ``a`` and ``alpha`` are the previous link's ``a_{i-1}``,
    ``alpha_{i-1}`` and the transform is ``Rx(alpha) Tx(a) Rz(q + offset) Tz(d)``.
    """

    a: float
    d: float
    alpha: float
    offset: float = 0.0


@dataclass(frozen=True)
class LinkInertia:
    """Inertial parameters of one link, in that link's DH frame.

    Parameters
    ----------
    mass : float
        kg, >= 0.
    com : array_like, shape (3,)
        Centre of mass in the link frame, m.
    inertia : array_like, shape (3,) or (3, 3)
        Rotational inertia about the centre of mass, in link-frame axes, kg*m^2:
        either the principal moments ``[Ixx, Iyy, Izz]`` (products zero) or the
        full symmetric tensor.
    """

    mass: float
    com: ArrayLike
    inertia: ArrayLike

    def tensor(self) -> np.ndarray:
        """The 3 x 3 inertia tensor about the centre of mass, kg*m^2."""
        I = np.asarray(self.inertia, dtype=float)
        return np.diag(I) if I.shape == (3,) else I


def _dh_placements(joint: DHJoint, convention: str) -> tuple[pin.SE3, pin.SE3]:
    """(placement before the joint rotation, placement after it) for one DH joint."""
    def rot_x(angle):
        return pin.SE3(pin.utils.rotate("x", angle), np.zeros(3))

    def rot_z(angle):
        return pin.SE3(pin.utils.rotate("z", angle), np.zeros(3))

    def trans(x, y, z):
        return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))

    if convention == "standard":
        before = rot_z(joint.offset)
        after = trans(0, 0, joint.d) * trans(joint.a, 0, 0) * rot_x(joint.alpha)
    elif convention == "modified":
        before = rot_x(joint.alpha) * trans(joint.a, 0, 0) * rot_z(joint.offset)
        after = trans(0, 0, joint.d)
    else:
        raise ValueError(f"DH convention must be 'standard' or 'modified', got {convention!r}")
    return before, after


def _check_urdf_inertials(root, path) -> None:
    """Refuse unparsable or non-physical ``<inertial>`` data (pinocchio would silently drop it)."""
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        where = f"URDF link {name!r} in {path}"
        mass = inertial.find("mass")
        try:
            m = float(mass.get("value")) if mass is not None else 0.0
        except (TypeError, ValueError):
            raise ValueError(f"{where}: <mass value> must be a number (kg), got {mass.get('value')!r}") from None
        I = np.zeros((3, 3))
        tensor = inertial.find("inertia")
        if tensor is not None:
            for key, (i, j) in {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1), "ixz": (0, 2),
                                "iyz": (1, 2)}.items():
                raw = tensor.get(key, "0")
                try:
                    I[i, j] = I[j, i] = float(raw)
                except ValueError:
                    raise ValueError(f"{where}: <inertia {key}> must be a number (kg*m^2), got {raw!r}") from None
        origin = inertial.find("origin")
        xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
        try:
            com = [float(x) for x in xyz.split()]
        except ValueError:
            raise ValueError(f"{where}: <inertial><origin xyz> must be 3 numbers (m), got {xyz!r}") from None
        check_inertia_tensor(where, m, com, I)


def symmetric_mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """``M(q)`` (n, n), kg*m^2, of a pinocchio model: its CRBA's upper triangle, mirrored."""
    M = pin.crba(model, data, q).copy()
    return np.triu(M) + np.triu(M, 1).T


def _checked_limits(joint_limits, n: int) -> np.ndarray:
    """``joint_limits`` as a float array of shape (n, 2) with lower < upper in every row, rad."""
    limits = np.asarray(joint_limits, dtype=float)
    if limits.shape != (n, 2):
        raise ValueError(f"joint_limits must have shape ({n}, 2), got {limits.shape}")
    if np.any(np.isnan(limits)) or np.any(limits[:, 0] >= limits[:, 1]):
        bad = int(np.flatnonzero(~(limits[:, 0] < limits[:, 1]))[0])
        raise ValueError(f"joint_limits[{bad}] must satisfy lower < upper (rad), got {limits[bad].tolist()}")
    return limits


def _set_model_limits(model: pin.Model, limits: np.ndarray) -> None:
    model.lowerPositionLimit = limits[:, 0].copy()
    model.upperPositionLimit = limits[:, 1].copy()


class Arm:
    """Rigid serial arm with revolute joints, dynamics by pinocchio.

    Parameters
    ----------
    model : pinocchio.Model
        A model whose joints are all one-degree-of-freedom revolute joints.
    name : str
        A name for reports.
    joint_limits : array_like, shape (n, 2), optional
        ``[lower, upper]`` joint angle limits, rad. Defaults to the model's
        position limits.
    link_frame_ids : sequence of int, optional
        Pinocchio frame ids of the link (DH) frames, for :meth:`forward_kinematics`.

    Attributes
    ----------
    model : pinocchio.Model
        The description (not to be modified after construction).
    data : pinocchio.Data
        The workspace reused by every call.
    """

    def __init__(self, model: pin.Model, name: str = "arm", joint_limits=None,
                 link_frame_ids: Sequence[int] | None = None):
        for jid in range(1, model.njoints):
            short = model.joints[jid].shortname()
            if short not in _REVOLUTE_JOINTS:
                raise ValueError(f"joint {model.names[jid]!r} is of type {short}: only 1-DoF revolute "
                                 "joints (RX, RY, RZ or an unaligned revolute axis) are supported")
        n = model.nv
        if joint_limits is None:
            limits = np.column_stack([model.lowerPositionLimit, model.upperPositionLimit])
        else:
            limits = _checked_limits(joint_limits, n)
            _set_model_limits(model, limits)
        self._describe(name, limits, tuple(model.names[1:]))
        self._model: pin.Model | None = model
        self._data = model.createData()
        self._link_frame_ids = tuple(link_frame_ids) if link_frame_ids is not None else ()
        self._pending_dh: tuple | None = None

    def _describe(self, name: str, limits: np.ndarray, joint_names: tuple[str, ...]) -> None:
        """The attributes every arm has, whether its pinocchio model is built yet or not."""
        self.name = name
        limits = limits.copy()
        limits.setflags(write=False)
        self.joint_limits = limits
        self.joint_names = joint_names
        n = len(joint_names)
        self._n = n
        #: For DH-built arms: ``(convention, joints, links)`` as given; None otherwise.
        self.dh: tuple[str, tuple[DHJoint, ...], tuple[LinkInertia, ...]] | None = None
        #: For URDF arms: True per joint that is continuous in the URDF (no position limits), shape (n,).
        self.continuous = np.zeros(n, dtype=bool)
        #: For URDF arms: the joints welded in the reduced model (:class:`dfl.models.urdf.LockedJoint`).
        self.locked_joints: tuple[LockedJoint, ...] = ()
        #: For URDF arms: joint name -> :class:`dfl.models.urdf.UrdfJoint` of each controlled joint.
        self.urdf_joints: dict[str, UrdfJoint] = {}
        #: For URDF arms: the file read; None otherwise.
        self.urdf_path: str | None = None

    def _build_model(self) -> pin.Model:
        """Build (on first use) and return the pinocchio model of a DH arm from its checked table."""
        pending = self._pending_dh
        assert pending is not None, "an arm without a model has its DH table"
        convention, joints, inertias, gravity, name = pending
        model = pin.Model()
        model.name = name
        model.gravity = pin.Motion(gravity, np.zeros(3))
        parent = 0
        after_prev = pin.SE3.Identity()
        frame_ids = []
        parent_frame = 0
        for i, (joint, (m, c, I)) in enumerate(zip(joints, inertias), start=1):
            before, after = _dh_placements(joint, convention)
            jid = model.addJoint(parent, pin.JointModelRZ(), after_prev * before, f"joint{i}")
            model.appendBodyToJoint(jid, after.act(pin.Inertia(m, c, I)), pin.SE3.Identity())
            joint_frame = model.addFrame(pin.Frame(f"joint{i}", jid, parent_frame, pin.SE3.Identity(),
                                                   pin.FrameType.JOINT))
            fid = model.addFrame(pin.Frame(f"link{i}", jid, joint_frame, after, pin.FrameType.BODY))
            frame_ids.append(fid)
            parent_frame = fid
            parent = jid
            after_prev = after
        _set_model_limits(model, self.joint_limits)
        self._model = model
        self._data = model.createData()
        self._link_frame_ids = tuple(frame_ids)
        self._pending_dh = None
        return model

    @property
    def model(self) -> pin.Model:
        """The description, a ``pinocchio.Model`` (not to be modified); a DH arm builds it on first use."""
        model = self._model
        return self._build_model() if model is None else model

    @property
    def data(self) -> pin.Data:
        """The workspace, a ``pinocchio.Data`` reused by every call."""
        if self._model is None:
            self._build_model()
        return self._data

    @property
    def link_frame_ids(self) -> tuple[int, ...]:
        """Pinocchio frame ids of the link (DH) frames (empty for a URDF arm), for :meth:`forward_kinematics`."""
        if self._model is None:
            self._build_model()
        return self._link_frame_ids

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dh(cls, joints: Sequence[DHJoint], links: Sequence[LinkInertia], *,
                convention: str = "standard", gravity=(0.0, 0.0, -9.81),
                joint_limits=None, name: str = "arm") -> "Arm":
        """Build an arm from a DH table and link inertial data.

        The table is checked here; the pinocchio model is built when first needed
        (:attr:`model`, the dynamics).

        Parameters
        ----------
        joints : sequence of DHJoint, length n
        links : sequence of LinkInertia, length n
            Link ``i``'s parameters are expressed in DH frame ``i`` (the frame at
            the end of link ``i``'s transform for the standard convention, at
            joint ``i`` for the modified one), as in Corke's toolbox.
        convention : {"standard", "modified"}
        gravity : array_like, shape (3,)
            Gravity acceleration in the base frame, m/s^2.
        joint_limits : array_like, shape (n, 2), optional
            rad; default ``[-pi, pi]`` for every joint.
        name : str
        """
        if len(joints) != len(links):
            raise ValueError(f"the DH table has {len(joints)} joints but {len(links)} links were given")
        if len(joints) == 0:
            raise ValueError("the DH table must have at least one joint")
        g = as_vector("gravity", gravity, 3)
        if not isinstance(name, str):
            raise TypeError(f"name must be a str, got {name!r}")
        inertias = []
        for i, (joint, link) in enumerate(zip(joints, links), start=1):
            for field_name in ("a", "d", "alpha", "offset"):
                value = getattr(joint, field_name)
                if not np.isfinite(float(value)):
                    raise ValueError(f"dh[{i - 1}].{field_name} must be finite, got {value}")
            if convention not in ("standard", "modified"):  # (after the first row's numbers, as built)
                raise ValueError(f"DH convention must be 'standard' or 'modified', got {convention!r}")
            inertias.append(check_inertia_tensor(f"links[{i - 1}]", link.mass, link.com, link.inertia))
        n = len(joints)
        if joint_limits is None:
            limits = np.column_stack([np.full(n, -np.pi), np.full(n, np.pi)])
        else:
            limits = _checked_limits(joint_limits, n)
        arm = cls.__new__(cls)
        arm._describe(name, limits, tuple(f"joint{i}" for i in range(1, n + 1)))
        arm._model = None
        arm._pending_dh = (convention, tuple(joints), tuple(inertias), g, name)
        arm.dh = (convention, tuple(joints), tuple(links))
        return arm

    @classmethod
    def from_urdf(cls, path, joints: Sequence[str] | None = None, *, locked=None, gravity=(0.0, 0.0, -9.81),
                  joint_limits=None, name: str | None = None) -> "Arm":
        """Load an arm from a URDF file (meshes are not needed and not read).

        Parameters
        ----------
        path : str or Path
            URDF file, or ``"example-robot-data:<folder>/<file>.urdf"`` for a file
            of the ``example-robot-data`` package.
        joints : sequence of str, optional
            Names of the controlled joints, base first: revolute or continuous
            joints on one chain of the tree. Every other movable joint (gripper
            fingers, a second arm, a head, a linear axis, ...) is locked and its
            links welded to their parent. Default: every movable joint of the file.
        locked : mapping of str to float, optional
            Configuration of locked joints, rad or m; default 0, or the middle
            of the joint's limits when 0 is outside them
            (:func:`dfl.models.urdf.default_lock_value`).
        gravity : array_like, shape (3,)
            m/s^2 in the base frame.
        joint_limits : array_like, shape (n, 2), optional
            rad; default the URDF's limits, ``[-inf, inf]`` for continuous joints.

        Raises
        ------
        dfl.models.urdf.UrdfError
            A :class:`ValueError` naming the joint and the study key it concerns.
        """
        from .urdf import build_reduced_model, read_urdf, resolve_urdf_path

        path = resolve_urdf_path(path)
        tree = read_urdf(path)
        _check_urdf_inertials(tree.root, path)
        model, continuous, locked_joints = build_reduced_model(tree, joints, locked, where=str(path))
        g = as_vector("gravity", gravity, 3)
        model.gravity = pin.Motion(g, np.zeros(3))
        model.name = name or tree.name or path.stem
        if joint_limits is None:
            joint_limits = np.column_stack([model.lowerPositionLimit, model.upperPositionLimit])
            joint_limits[continuous] = [-np.inf, np.inf]
        arm = cls(model, name=model.name, joint_limits=joint_limits)
        arm.continuous = continuous
        arm.locked_joints = locked_joints
        arm.urdf_joints = {n: tree.joints[n] for n in arm.joint_names}
        arm.urdf_path = str(path)
        return arm

    def copy(self) -> "Arm":
        """An arm sharing the description but with its own workspace."""
        model = self.model
        other = object.__new__(Arm)
        other.__dict__.update(self.__dict__)
        other._data = model.createData()
        return other

    # ------------------------------------------------------------------ properties
    @property
    def n(self) -> int:
        """Number of joints."""
        return self._n

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in the base frame, m/s^2, shape (3,)."""
        return np.array(self.model.gravity.linear)

    def chain_parameters(self):
        """The compiled-kernel description of this arm (:class:`dfl.models.compiled.ChainParameters`).

        Extracted from :attr:`model` on the first call and kept: like the model, it is
        a description that does not change after construction.
        """
        params = self.__dict__.get("_chain_parameters")
        if params is None:
            from .compiled import ChainParameters

            params = ChainParameters.from_pinocchio(self.model)
            self.__dict__["_chain_parameters"] = params
        return params

    def inertia_bounds(self) -> tuple[float, float] | None:
        """Bounds ``(lo, hi)`` on every eigenvalue of ``M(q)``, for every ``q``, kg*m^2, from the DH table alone.

        ``M(q) = sum_i (m_i Jv_i' Jv_i + Jw_i' I_i Jw_i)`` over the links; link ``i`` moves with
        joints ``1..i``, so its Jacobians have ``i`` nonzero columns: ``Jw_i``'s are unit axes,
        ``Jv_i``'s are no longer than ``R_i = sum_{k <= i} (|a_k| + |d_k|) + |com_i|`` (a bound on
        the distance of its centre of mass from any point of those axes, in either DH
        convention). With ``S_i`` the sum of the absolute entries of ``I_i`` (at least its
        largest principal moment in size) and ``mu_i = min(0, smallest principal moment)``
        (``check_inertia_tensor`` lets it be a rounding error below 0)::

            hi = sum_i i (m_i R_i^2 + S_i),    lo = sum_i i mu_i

        Returns None for an arm made from a pinocchio model (URDF, a perturbed copy): evaluate
        :meth:`mass_matrix` there.
        """
        if self.dh is None:
            return None
        _, joints, links = self.dh
        lo = hi = reach = 0.0
        for i, (joint, link) in enumerate(zip(joints, links), start=1):
            m, com, inertia = check_inertia_tensor(f"links[{i - 1}]", link.mass, link.com, link.inertia)
            reach += abs(float(joint.a)) + abs(float(joint.d))
            R = reach + float(np.linalg.norm(com))
            hi += i * (m * R * R + float(np.sum(np.abs(inertia))))
            lo += i * min(0.0, float(np.linalg.eigvalsh(inertia)[0]))
        return lo, hi

    def link_masses(self) -> np.ndarray:
        """Mass of each joint's body, kg, shape (n,)."""
        return np.array([self.model.inertias[j].mass for j in range(1, self.model.njoints)])

    def _q(self, q) -> np.ndarray:
        return as_vector("q", q, self.n)

    def _qd(self, qd) -> np.ndarray:
        return as_vector("qd", qd, self.n)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrix ``M(q)`` (the paper's ``A(q)``), kg*m^2, shape (n, n)."""
        return symmetric_mass_matrix(self.model, self.data, self._q(q))

    def gravity(self, q) -> np.ndarray:
        """Gravity torques ``g(q)``, N*m, shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def bias(self, q, qd) -> np.ndarray:
        """Coriolis, centripetal and gravity torques ``c(q, qd) + g(q)``, N*m, shape (n,)."""
        return pin.nonLinearEffects(self.model, self.data, self._q(q), self._qd(qd)).copy()

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """A Coriolis matrix ``C(q, qd)`` with ``C qd = c(q, qd)`` and ``Mdot - 2C`` skew, shape (n, n)."""
        return pin.computeCoriolisMatrix(self.model, self.data, self._q(q), self._qd(qd)).copy()

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Joint torques ``tau = M qdd + c + g``, N*m, shape (n,)."""
        return pin.rnea(self.model, self.data, self._q(q), self._qd(qd), as_vector("qdd", qdd, self.n)).copy()

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint accelerations ``qdd`` under torques ``tau`` (N*m), rad/s^2, shape (n,)."""
        return pin.aba(self.model, self.data, self._q(q), self._qd(qd), as_vector("tau", tau, self.n)).copy()

    def kinetic_energy(self, q, qd) -> float:
        """``0.5 qd' M(q) qd``, J."""
        return float(pin.computeKineticEnergy(self.model, self.data, self._q(q), self._qd(qd)))

    def potential_energy(self, q) -> float:
        """Gravitational potential energy relative to the base origin, J."""
        return float(pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def armstrong_split(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The paper's eq. (2) matrices ``B(q)`` and ``C(q)`` (Armstrong, Khatib & Burdick notation).

        ``c(q, qd) = B(q) [qd qd] + C(q) [qd^2]`` where ``[qd qd]`` lists the
        products ``qd_j qd_k`` for ``j < k`` in lexicographic order and ``[qd^2]``
        the squares.

        Returns
        -------
        B : ndarray, shape (n, n(n-1)/2)
            Coriolis coefficients, N*m*s^2/rad^2.
        C : ndarray, shape (n, n)
            Centrifugal coefficients, N*m*s^2/rad^2.
        """
        q = self._q(q)
        n = self.n
        zero = np.zeros(n)
        g = self.bias(q, zero)
        eye = np.eye(n)
        C = np.column_stack([self.bias(q, eye[j]) - g for j in range(n)])
        cols = []
        for j in range(n):
            for k in range(j + 1, n):
                # c is a quadratic form in qd: c(e_j + e_k) - c(e_j) - c(e_k) is the cross term.
                cols.append(self.bias(q, eye[j] + eye[k]) - g - C[:, j] - C[:, k])
        B = np.column_stack(cols) if cols else np.zeros((n, 0))
        return B, C

    def forward_kinematics(self, q) -> np.ndarray:
        """Homogeneous transforms of the link frames in the base frame, shape (n, 4, 4).

        For DH-built arms these are the DH frames ``1..n``; for URDF arms the
        joint frames.
        """
        q = self._q(q)
        pin.forwardKinematics(self.model, self.data, q)
        if self.link_frame_ids:
            pin.updateFramePlacements(self.model, self.data)
            return np.array([self.data.oMf[f].homogeneous for f in self.link_frame_ids])
        return np.array([self.data.oMi[j].homogeneous for j in range(1, self.model.njoints)])

    def check_within_limits(self, q, name: str = "q") -> None:
        """Raise :class:`ValueError` if any joint angle is outside :attr:`joint_limits`."""
        q = as_vector(name, q, self.n)
        low, high = self.joint_limits[:, 0], self.joint_limits[:, 1]
        bad = np.flatnonzero((q < low) | (q > high))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"{name}[{i}] = {q[i]:.6g} rad is outside the joint limits "
                             f"[{low[i]:.6g}, {high[i]:.6g}] rad of joint {i + 1}")

    def __repr__(self) -> str:
        return f"Arm(name={self.name!r}, n={self.n})"
