"""Compiled (numba) rigid-body dynamics for kinematic chains of revolute joints.

The model/data split follows pinocchio: a :class:`ChainParameters` is the
immutable description of the arm, extracted once from a ``pinocchio.Model``;
the kernels below take its arrays plus a reusable *workspace* and write into
preallocated outputs, so they can be called thousands of times per simulated
second from inside other ``numba.njit`` loops without allocating.

Supported models
----------------
Every joint must be a 1-DoF revolute joint with ``nq == nv == 1``:
``JointModelRX``, ``JointModelRY``, ``JointModelRZ`` or
``JointModelRevoluteUnaligned`` (unit axis).  The unbounded variants
(``JointModelRUBX/RUBY/RUBZ``, ``JointModelRevoluteUnboundedUnaligned``,
``nq == 2``), prismatic, helical, spherical, planar, free-flyer, universal,
mimic and composite joints are refused.  The joints must form a kinematic tree
with ``parent[i] < i`` (a serial chain is the special case ``parent[i] == i-1``)
and joint ``i`` must own configuration/velocity index ``i``.  ``model.armature``
must be zero: this module is the rigid arm only, motor/rotor inertia is added
by the plant (pinocchio's ``crba``/``rnea``/``aba`` would otherwise add
``diag(armature)`` silently).

Conventions and units
---------------------
``n`` is the number of joints; joint ``i`` (0-based) is pinocchio joint
``i + 1``.  ``q`` [rad], ``qd`` [rad/s], ``qdd`` [rad/s^2], ``tau`` [N m],
masses [kg], lengths [m], inertias [kg m^2], gravity [m/s^2].  Frames follow
pinocchio: the pose of joint ``i``'s frame in its parent joint's frame is
``jointPlacements[i+1] * exp(axis_i * q_i)``; a rotation matrix maps
child-frame coordinates to parent-frame coordinates.

Dynamics equation: ``tau = M(q) qdd + C(q, qd) qd + g(q)``, i.e. exactly
pinocchio's ``rnea`` (``bias = nonLinearEffects``, ``gravity =
computeGeneralizedGravity``, ``mass_matrix = crba`` symmetrised,
``forward_dynamics = aba``) for a model with zero armature.

Kernels (all ``@numba.njit(cache=True)``, no fastmath)
------------------------------------------------------
``args = params.kernel_args()`` is the named tuple :class:`ChainArgs`

    (parent, placement_rotation, placement_translation, axis, mass, com,
     inertia_com, gravity, work)

(the eight arrays of :class:`ChainParameters`, re-expressed in *z-aligned*
joint frames, followed by a fresh workspace of shape ``(n, WORK_COLUMNS + n)``).
Every joint frame is turned by a constant rotation ``Q_i`` with ``Q_i e_z = axis_i``
(``Q_i = I`` for a joint that already turns about ``z``, as every DH joint does), so
that all joints of ``kernel_args()`` turn about their own ``z`` axis; the kernels'
outputs are joint-space quantities and do not depend on that choice of link frames,
and the Articulated-Body Algorithm exploits it (``aba_kernel`` refuses other axes).
Then, with float64 C-contiguous arrays::

    rnea_kernel(*args, q, qd, qdd, out)          # out (n,)   <- tau  [N m]
    mass_matrix_kernel(*args, q, out)            # out (n, n) <- M(q) [kg m^2]
    bias_kernel(*args, q, qd, out)               # out (n,)   <- C(q,qd) qd + g(q) [N m]
    gravity_kernel(*args, q, out)                # out (n,)   <- g(q) [N m]
    forward_dynamics_kernel(*args, q, qd, tau, out)  # out (n,) <- qdd [rad/s^2]
    aba_kernel(*args, armature, q, qd, tau, out)     # out (n,) <- qdd with armature (ABA)

``q``, ``qd``, ``qdd``, ``tau`` have shape ``(n,)``.  The kernels check the
shapes of ``q``/``qd``/``qdd``/``tau``/``out``/``work`` (``ValueError``) but
trust the parameter arrays (validated once by :class:`ChainParameters`).
``out`` must not alias an input.  The workspace content is scratch and is
overwritten by every call: one workspace (one ``kernel_args()`` tuple) per
thread.  ``forward_dynamics_kernel`` raises ``ValueError`` if ``M(q)`` is not
numerically positive definite (e.g. a massless, inertia-free tip link).

The module-level names ``rnea``, ``mass_matrix``, ``bias``, ``gravity`` and
``forward_dynamics`` are aliases of the ``*_kernel`` dispatchers.

:class:`CompiledChain` wraps the kernels for Python use (returns new arrays).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()   # before the @njit(cache=True) decorators below

__all__ = [
    "WORK_COLUMNS",
    "ChainParameters",
    "ChainArgs",
    "CompiledChain",
    "make_workspace",
    "rnea_kernel",
    "mass_matrix_kernel",
    "bias_kernel",
    "gravity_kernel",
    "forward_dynamics_kernel",
    "aba_kernel",
    "rnea",
    "mass_matrix",
    "bias",
    "gravity",
    "forward_dynamics",
]

#: Per-joint scratch columns used by the kernels (the ABA uses 62); the workspace
#: has shape ``(n, WORK_COLUMNS + n)`` (the trailing ``n`` columns hold ``M`` for
#: the forward dynamics).
WORK_COLUMNS = 64

_REVOLUTE_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}
_REVOLUTE_UNALIGNED = "JointModelRevoluteUnaligned"
_AXIS_NORM_TOL = 1e-12


def _rotation_from_z(axis: np.ndarray) -> np.ndarray:
    """A rotation ``Q`` with ``Q e_z = axis`` (unit ``axis``, shape (3,)); exactly I for ``e_z``."""
    a = np.asarray(axis, dtype=np.float64)
    if a[0] == 0.0 and a[1] == 0.0 and a[2] > 0.0:
        return np.eye(3)
    c = float(a[2])                        # cos of the angle between e_z and a
    if c < -1.0 + 1e-12:                   # a = -e_z: half a turn about x
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-a[1], a[0], 0.0])       # e_z x a
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def make_workspace(n: int) -> np.ndarray:
    """Scratch array for the kernels of an ``n``-joint chain, shape ``(n, WORK_COLUMNS + n)``."""
    n = int(n)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    return np.zeros((n, WORK_COLUMNS + n), dtype=np.float64)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


class ChainArgs(NamedTuple):
    """The arrays of the ``*_kernel`` functions (:meth:`ChainParameters.kernel_args`), in z-aligned joint frames.

    A tuple (``kernel(*args, q, ..., out)`` unpacks it; numba compiles the named fields at no
    run-time cost). Shapes for ``n`` joints; see :class:`ChainParameters` for the first eight.
    """

    parent: np.ndarray                 #: (n,) int64
    placement_rotation: np.ndarray     #: (n, 3, 3)
    placement_translation: np.ndarray  #: (n, 3) [m]
    axis: np.ndarray                   #: (n, 3), every row e_z
    mass: np.ndarray                   #: (n,) [kg]
    com: np.ndarray                    #: (n, 3) [m]
    inertia_com: np.ndarray            #: (n, 3, 3) [kg m^2]
    gravity: np.ndarray                #: (3,) [m/s^2]
    work: np.ndarray                   #: (n, WORK_COLUMNS + n) scratch, one per thread



@dataclass(frozen=True, eq=False)
class ChainParameters:
    """Immutable, contiguous description of a revolute kinematic tree.

    Per joint ``i`` (0-based; pinocchio joint ``i + 1``):

    parent : (n,) int64
        Index of the parent joint, ``-1`` for the base; ``parent[i] < i``.
    placement_rotation : (n, 3, 3) float64
        Rotation of joint ``i``'s frame (at ``q_i = 0``) in its parent's frame
        (``model.jointPlacements[i+1].rotation``).
    placement_translation : (n, 3) float64 [m]
        Origin of joint ``i``'s frame in its parent's frame
        (``model.jointPlacements[i+1].translation``).
    axis : (n, 3) float64
        Unit rotation axis in joint ``i``'s frame.
    mass : (n,) float64 [kg]
        Mass of the body carried by joint ``i`` (``model.inertias[i+1].mass``).
    com : (n, 3) float64 [m]
        Centre of mass in joint ``i``'s frame (``model.inertias[i+1].lever``).
    inertia_com : (n, 3, 3) float64 [kg m^2]
        Rotational inertia about the COM, joint frame axes
        (``model.inertias[i+1].inertia``).
    gravity : (3,) float64 [m/s^2]
        Gravity acceleration in the base frame (``model.gravity.linear``).
    joint_names : tuple of str
        Joint names, for messages.
    """

    parent: np.ndarray
    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia_com: np.ndarray
    gravity: np.ndarray
    joint_names: tuple = ()

    def __post_init__(self) -> None:
        parent = np.asarray(self.parent)
        if parent.ndim != 1 or parent.shape[0] < 1:
            raise ValueError(f"parent must have shape (n,) with n >= 1, got {parent.shape}")
        if not np.issubdtype(parent.dtype, np.integer):
            if not np.all(parent == np.round(parent)):
                raise ValueError("parent must hold integer indices")
        n = parent.shape[0]
        fields = {
            "parent": (parent.astype(np.int64), (n,)),
            "placement_rotation": (np.asarray(self.placement_rotation, dtype=np.float64), (n, 3, 3)),
            "placement_translation": (np.asarray(self.placement_translation, dtype=np.float64), (n, 3)),
            "axis": (np.asarray(self.axis, dtype=np.float64), (n, 3)),
            "mass": (np.asarray(self.mass, dtype=np.float64), (n,)),
            "com": (np.asarray(self.com, dtype=np.float64), (n, 3)),
            "inertia_com": (np.asarray(self.inertia_com, dtype=np.float64), (n, 3, 3)),
            "gravity": (np.asarray(self.gravity, dtype=np.float64), (3,)),
        }
        for name, (arr, shape) in fields.items():
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            if name != "parent" and not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} contains non-finite values")
            object.__setattr__(self, name, _frozen(arr.copy()))
        names = tuple(str(s) for s in self.joint_names) or tuple(f"joint{i}" for i in range(n))
        if len(names) != n:
            raise ValueError(f"joint_names must have {n} entries, got {len(names)}")
        object.__setattr__(self, "joint_names", names)

        par = self.parent
        for i in range(n):
            if not (-1 <= par[i] < i):
                raise ValueError(
                    f"joint {i} ({names[i]!r}): parent index {par[i]} must satisfy -1 <= parent < {i} "
                    "(joints must be ordered parents first)"
                )
        norms = np.linalg.norm(self.axis, axis=1)
        for i in range(n):
            if abs(norms[i] - 1.0) > _AXIS_NORM_TOL:
                raise ValueError(
                    f"joint {i} ({names[i]!r}): rotation axis {self.axis[i].tolist()} is not a unit "
                    f"vector (norm {norms[i]!r}); normalise it when building the model"
                )
        R = self.placement_rotation
        err = np.abs(np.einsum("nij,nik->njk", R, R) - np.eye(3)).max(axis=(1, 2))
        det = np.linalg.det(R)
        for i in range(n):
            if err[i] > 1e-9 or det[i] < 0.0:
                raise ValueError(f"joint {i} ({names[i]!r}): placement_rotation is not a rotation matrix")
        if np.any(self.mass < 0.0):
            i = int(np.argmax(self.mass < 0.0))
            raise ValueError(f"joint {i} ({names[i]!r}): negative mass {self.mass[i]}")

    # ------------------------------------------------------------------ #
    @property
    def n(self) -> int:
        """Number of joints (== nq == nv)."""
        return int(self.parent.shape[0])

    @property
    def is_serial(self) -> bool:
        """True if ``parent[i] == i - 1`` for every joint."""
        return bool(np.all(self.parent == np.arange(-1, self.n - 1)))

    def workspace(self) -> np.ndarray:
        """A fresh kernel workspace, shape ``(n, WORK_COLUMNS + n)``."""
        return make_workspace(self.n)

    def kernel_args(self) -> ChainArgs:
        """``(parent, placement_rotation, placement_translation, axis, mass, com,
        inertia_com, gravity, work)`` for the ``*_kernel`` functions.

        The arrays describe the same chain in z-aligned joint frames
        (:meth:`z_aligned`). Each call allocates a new workspace ``work``: build the
        tuple once, outside hot loops, and use one tuple per thread.
        """
        z = self.z_aligned()
        return ChainArgs(
            z.parent,
            z.placement_rotation,
            z.placement_translation,
            z.axis,
            z.mass,
            z.com,
            z.inertia_com,
            z.gravity,
            self.workspace(),
        )

    def z_aligned(self) -> "ChainParameters":
        """The same chain with every joint turning about the ``z`` axis of its own frame.

        Joint ``i``'s frame is turned by the constant rotation ``Q_i`` that maps ``e_z``
        onto ``axis_i`` (the identity when ``axis_i = e_z``): the placement becomes
        ``(Q_p^T R_i Q_i, Q_p^T t_i)`` (``Q_p`` of the parent, identity for the base), the
        centre of mass ``Q_i^T c_i`` and the inertia ``Q_i^T I_i Q_i``. Joint-space
        quantities (``M``, ``g``, bias, forward dynamics) are unchanged. Computed once.
        """
        cached = self.__dict__.get("_z_aligned")
        if cached is not None:
            return cached
        n = self.n
        Q = np.empty((n, 3, 3))
        for i in range(n):
            Q[i] = _rotation_from_z(self.axis[i])
        if np.all(Q == np.eye(3)):
            out = self
        else:
            Rp = np.empty((n, 3, 3))
            tp = np.empty((n, 3))
            for i in range(n):
                Qp = Q[self.parent[i]] if self.parent[i] >= 0 else np.eye(3)
                Rp[i] = Qp.T @ self.placement_rotation[i] @ Q[i]
                tp[i] = Qp.T @ self.placement_translation[i]
            out = ChainParameters(
                parent=self.parent, placement_rotation=Rp, placement_translation=tp,
                axis=np.tile([0.0, 0.0, 1.0], (n, 1)), mass=self.mass,
                com=np.einsum("nji,nj->ni", Q, self.com),
                inertia_com=np.einsum("nki,nkl,nlj->nij", Q, self.inertia_com, Q),
                gravity=self.gravity, joint_names=self.joint_names)
            out.__dict__["_z_aligned"] = out
        self.__dict__["_z_aligned"] = out
        return out

    # ------------------------------------------------------------------ #
    @classmethod
    def from_pinocchio(cls, model) -> "ChainParameters":
        """Extract the parameters of a pinocchio ``Model`` (see module docstring for what is accepted)."""
        import pinocchio as pin  # local: the kernels themselves do not need pinocchio

        if not isinstance(model, pin.Model):
            raise TypeError(f"expected a pinocchio.Model, got {type(model).__name__}")
        n = model.njoints - 1
        if n < 1:
            raise ValueError("model has no joints besides the universe")
        names = [str(model.names[j]) for j in range(1, model.njoints)]
        parent = np.empty(n, dtype=np.int64)
        Rp = np.empty((n, 3, 3))
        tp = np.empty((n, 3))
        axis = np.empty((n, 3))
        mass = np.empty(n)
        com = np.empty((n, 3))
        Ic = np.empty((n, 3, 3))
        for i in range(n):
            j = i + 1
            jm = model.joints[j]
            kind = jm.shortname()
            label = f"joint {j} {names[i]!r} of type {kind}"
            if kind in _REVOLUTE_AXES:
                axis[i] = _REVOLUTE_AXES[kind]
            elif kind == _REVOLUTE_UNALIGNED:
                axis[i] = np.asarray(jm.extract().axis, dtype=np.float64).reshape(3)
                nrm = float(np.linalg.norm(axis[i]))
                if abs(nrm - 1.0) > _AXIS_NORM_TOL:
                    raise ValueError(
                        f"{label}: axis {axis[i].tolist()} has norm {nrm!r}; pinocchio does not "
                        "normalise RevoluteUnaligned axes, build the joint with a unit axis"
                    )
            else:
                hint = ""
                if kind.startswith("JointModelRUB") or kind == "JointModelRevoluteUnboundedUnaligned":
                    hint = (" (continuous/unbounded joints have nq=2, nv=1; build the joint as a bounded "
                            "revolute one, e.g. URDF type=\"revolute\" instead of \"continuous\")")
                raise ValueError(
                    f"{label} is not supported: only 1-DoF revolute joints "
                    f"(JointModelRX/RY/RZ/RevoluteUnaligned) are accepted{hint}"
                )
            if jm.nq != 1 or jm.nv != 1:
                raise ValueError(f"{label}: expected nq == nv == 1, got nq={jm.nq}, nv={jm.nv}")
            if jm.idx_q != i or jm.idx_v != i:
                raise ValueError(
                    f"{label}: expected idx_q == idx_v == {i}, got idx_q={jm.idx_q}, idx_v={jm.idx_v}"
                )
            parent[i] = int(model.parents[j]) - 1
            if parent[i] >= i:
                raise ValueError(f"{label}: parent joint {parent[i] + 1} must come before it")
            M = model.jointPlacements[j]
            Rp[i] = M.rotation
            tp[i] = M.translation
            inert = model.inertias[j]
            mass[i] = inert.mass
            com[i] = inert.lever
            Ic[i] = inert.inertia
        if model.nq != n or model.nv != n:
            raise ValueError(f"expected nq == nv == {n}, got nq={model.nq}, nv={model.nv}")
        armature = np.asarray(model.armature, dtype=np.float64)
        if np.any(armature != 0.0):
            raise ValueError(
                f"model.armature = {armature.tolist()} is nonzero: ChainParameters describes the rigid "
                "arm only (pinocchio's crba/rnea/aba would add diag(armature)); set it to zero and "
                "add rotor inertia in the plant"
            )
        grav = model.gravity
        if np.any(np.asarray(grav.angular) != 0.0):
            raise ValueError(f"model.gravity has a nonzero angular part {np.asarray(grav.angular).tolist()}")
        return cls(
            parent=parent,
            placement_rotation=Rp,
            placement_translation=tp,
            axis=axis,
            mass=mass,
            com=com,
            inertia_com=Ic,
            gravity=np.asarray(grav.linear, dtype=np.float64).copy(),
            joint_names=tuple(names),
        )


# ---------------------------------------------------------------------- #
# numba kernels
#
# Workspace layout, row i (joint i):
#   [0:9]   R_i, rotation of frame i in frame parent(i) (row-major)
#   RNEA:  [9:12] omega_i, [12:15] omegadot_i, [15:18] a_i (classical linear
#          acceleration of frame origin, gravity folded in), [18:21] f_i,
#          [21:24] n_i (moment about the frame origin), all in frame i
#   CRBA:  [9:18] composite rotational inertia about origin i, [18:21]
#          composite first moment (mass * com), [21] composite mass
#   FD:    [WORK_COLUMNS:WORK_COLUMNS+n] row i of M
# ---------------------------------------------------------------------- #

_W_OM = 9
_W_OMD = 12
_W_ACC = 15
_W_F = 18
_W_N = 21
_W_IC = 9
_W_H = 18
_W_M = 21


@numba.njit(cache=True)
def _joint_rotations(placement_rotation, axis, q, work):
    """work[i, 0:9] <- placement_rotation[i] @ exp(axis_i q_i) for all joints."""
    n = q.shape[0]
    for i in range(n):
        x = axis[i, 0]
        y = axis[i, 1]
        z = axis[i, 2]
        c = np.cos(q[i])
        s = np.sin(q[i])
        if x == 0.0 and y == 0.0 and z == 1.0:
            # z axis (every joint of kernel_args()): R = P Rz(q) mixes two columns only
            for r in range(3):
                p0 = placement_rotation[i, r, 0]
                p1 = placement_rotation[i, r, 1]
                work[i, 3 * r + 0] = p0 * c + p1 * s
                work[i, 3 * r + 1] = p1 * c - p0 * s
                work[i, 3 * r + 2] = placement_rotation[i, r, 2]
            continue
        v = 1.0 - c
        e00 = c + v * x * x
        e01 = v * x * y - s * z
        e02 = v * x * z + s * y
        e10 = v * x * y + s * z
        e11 = c + v * y * y
        e12 = v * y * z - s * x
        e20 = v * x * z - s * y
        e21 = v * y * z + s * x
        e22 = c + v * z * z
        for r in range(3):
            p0 = placement_rotation[i, r, 0]
            p1 = placement_rotation[i, r, 1]
            p2 = placement_rotation[i, r, 2]
            work[i, 3 * r + 0] = p0 * e00 + p1 * e10 + p2 * e20
            work[i, 3 * r + 1] = p0 * e01 + p1 * e11 + p2 * e21
            work[i, 3 * r + 2] = p0 * e02 + p1 * e12 + p2 * e22


@numba.njit(cache=True)
def _check_work(n, work):
    if work.ndim != 2 or work.shape[0] < n or work.shape[1] < WORK_COLUMNS + n:
        raise ValueError("work must have shape (n, WORK_COLUMNS + n); use ChainParameters.workspace()")


@numba.njit(cache=True)
def _check_vec(n, v):
    if v.shape[0] != n:
        raise ValueError("q, qd, qdd, tau and out must have shape (n,)")


@numba.njit(cache=True, inline="always")
def _force_to_parent(work, i, placement_translation, fx, fy, fz, nx, ny, nz):
    """A spatial force at joint ``i``'s frame (force f, moment n), expressed in its parent's frame.

    ``f_p = R f``, ``n_p = R n + t x f_p`` with the rotation ``R`` (rows in ``work[i, 0:9]``)
    and translation ``t`` of joint ``i`` in its parent. Returns ``(Fx, Fy, Fz, Nx, Ny, Nz)``.
    """
    r00 = work[i, 0]
    r01 = work[i, 1]
    r02 = work[i, 2]
    r10 = work[i, 3]
    r11 = work[i, 4]
    r12 = work[i, 5]
    r20 = work[i, 6]
    r21 = work[i, 7]
    r22 = work[i, 8]
    tx = placement_translation[i, 0]
    ty = placement_translation[i, 1]
    tz = placement_translation[i, 2]
    Fx = r00 * fx + r01 * fy + r02 * fz
    Fy = r10 * fx + r11 * fy + r12 * fz
    Fz = r20 * fx + r21 * fy + r22 * fz
    Nx = r00 * nx + r01 * ny + r02 * nz + (ty * Fz - tz * Fy)
    Ny = r10 * nx + r11 * ny + r12 * nz + (tz * Fx - tx * Fz)
    Nz = r20 * nx + r21 * ny + r22 * nz + (tx * Fy - ty * Fx)
    return Fx, Fy, Fz, Nx, Ny, Nz


@numba.njit(cache=True)
def _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, qdd, use_qd, use_qdd, out):
    """RNEA in body frames, classical accelerations, base acceleration = -gravity.

    Requires work[:, 0:9] to hold the joint rotations for q.
    """
    n = q.shape[0]
    # ---------------- forward pass: velocities / accelerations --------------
    for i in range(n):
        p = parent[i]
        tx = placement_translation[i, 0]
        ty = placement_translation[i, 1]
        tz = placement_translation[i, 2]
        if p < 0:
            wpx = 0.0
            wpy = 0.0
            wpz = 0.0
            dpx = 0.0
            dpy = 0.0
            dpz = 0.0
            apx = -gravity[0]
            apy = -gravity[1]
            apz = -gravity[2]
        else:
            wpx = work[p, _W_OM]
            wpy = work[p, _W_OM + 1]
            wpz = work[p, _W_OM + 2]
            dpx = work[p, _W_OMD]
            dpy = work[p, _W_OMD + 1]
            dpz = work[p, _W_OMD + 2]
            # a_p + omegadot_p x t + omega_p x (omega_p x t)   (parent frame)
            cx = wpy * tz - wpz * ty
            cy = wpz * tx - wpx * tz
            cz = wpx * ty - wpy * tx
            apx = work[p, _W_ACC] + (dpy * tz - dpz * ty) + (wpy * cz - wpz * cy)
            apy = work[p, _W_ACC + 1] + (dpz * tx - dpx * tz) + (wpz * cx - wpx * cz)
            apz = work[p, _W_ACC + 2] + (dpx * ty - dpy * tx) + (wpx * cy - wpy * cx)
        r00 = work[i, 0]
        r01 = work[i, 1]
        r02 = work[i, 2]
        r10 = work[i, 3]
        r11 = work[i, 4]
        r12 = work[i, 5]
        r20 = work[i, 6]
        r21 = work[i, 7]
        r22 = work[i, 8]
        # R^T * (.)  : parent frame -> frame i
        wlx = r00 * wpx + r10 * wpy + r20 * wpz
        wly = r01 * wpx + r11 * wpy + r21 * wpz
        wlz = r02 * wpx + r12 * wpy + r22 * wpz
        dlx = r00 * dpx + r10 * dpy + r20 * dpz
        dly = r01 * dpx + r11 * dpy + r21 * dpz
        dlz = r02 * dpx + r12 * dpy + r22 * dpz
        ax = r00 * apx + r10 * apy + r20 * apz
        ay = r01 * apx + r11 * apy + r21 * apz
        az = r02 * apx + r12 * apy + r22 * apz
        sx = axis[i, 0]
        sy = axis[i, 1]
        sz = axis[i, 2]
        qdi = qd[i] if use_qd else 0.0
        qddi = qdd[i] if use_qdd else 0.0
        wx = wlx + sx * qdi
        wy = wly + sy * qdi
        wz = wlz + sz * qdi
        # omegadot = R^T omegadot_p + s qdd + (R^T omega_p) x (s qd)
        vx = sx * qdi
        vy = sy * qdi
        vz = sz * qdi
        odx = dlx + sx * qddi + (wly * vz - wlz * vy)
        ody = dly + sy * qddi + (wlz * vx - wlx * vz)
        odz = dlz + sz * qddi + (wlx * vy - wly * vx)
        work[i, _W_OM] = wx
        work[i, _W_OM + 1] = wy
        work[i, _W_OM + 2] = wz
        work[i, _W_OMD] = odx
        work[i, _W_OMD + 1] = ody
        work[i, _W_OMD + 2] = odz
        work[i, _W_ACC] = ax
        work[i, _W_ACC + 1] = ay
        work[i, _W_ACC + 2] = az
        # ---- body i: force at COM and moment about frame origin ----
        m = mass[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        # omega x c, omega x (omega x c)
        ux = wy * cz - wz * cy
        uy = wz * cx - wx * cz
        uz = wx * cy - wy * cx
        acx = ax + (ody * cz - odz * cy) + (wy * uz - wz * uy)
        acy = ay + (odz * cx - odx * cz) + (wz * ux - wx * uz)
        acz = az + (odx * cy - ody * cx) + (wx * uy - wy * ux)
        fx = m * acx
        fy = m * acy
        fz = m * acz
        # I_c omega, I_c omegadot
        iwx = inertia_com[i, 0, 0] * wx + inertia_com[i, 0, 1] * wy + inertia_com[i, 0, 2] * wz
        iwy = inertia_com[i, 1, 0] * wx + inertia_com[i, 1, 1] * wy + inertia_com[i, 1, 2] * wz
        iwz = inertia_com[i, 2, 0] * wx + inertia_com[i, 2, 1] * wy + inertia_com[i, 2, 2] * wz
        idx_ = inertia_com[i, 0, 0] * odx + inertia_com[i, 0, 1] * ody + inertia_com[i, 0, 2] * odz
        idy = inertia_com[i, 1, 0] * odx + inertia_com[i, 1, 1] * ody + inertia_com[i, 1, 2] * odz
        idz = inertia_com[i, 2, 0] * odx + inertia_com[i, 2, 1] * ody + inertia_com[i, 2, 2] * odz
        nx = idx_ + (wy * iwz - wz * iwy) + (cy * fz - cz * fy)
        ny = idy + (wz * iwx - wx * iwz) + (cz * fx - cx * fz)
        nz = idz + (wx * iwy - wy * iwx) + (cx * fy - cy * fx)
        work[i, _W_F] = fx
        work[i, _W_F + 1] = fy
        work[i, _W_F + 2] = fz
        work[i, _W_N] = nx
        work[i, _W_N + 1] = ny
        work[i, _W_N + 2] = nz
    # ---------------- backward pass: forces --------------------------------
    for i in range(n - 1, -1, -1):
        fx = work[i, _W_F]
        fy = work[i, _W_F + 1]
        fz = work[i, _W_F + 2]
        nx = work[i, _W_N]
        ny = work[i, _W_N + 1]
        nz = work[i, _W_N + 2]
        out[i] = axis[i, 0] * nx + axis[i, 1] * ny + axis[i, 2] * nz
        p = parent[i]
        if p >= 0:
            Fx, Fy, Fz, Nx, Ny, Nz = _force_to_parent(work, i, placement_translation, fx, fy, fz, nx, ny, nz)
            work[p, _W_F] += Fx
            work[p, _W_F + 1] += Fy
            work[p, _W_F + 2] += Fz
            work[p, _W_N] += Nx
            work[p, _W_N + 1] += Ny
            work[p, _W_N + 2] += Nz


@numba.njit(cache=True)
def _crba_core(parent, placement_translation, axis, mass, com, inertia_com, work, M, m_off):
    """CRBA; writes the full symmetric M into M[:, m_off:m_off+n].

    Requires work[:, 0:9] to hold the joint rotations.
    """
    n = parent.shape[0]
    # composite inertias initialised with each body's own: about frame origin
    for i in range(n):
        m = mass[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        c2 = cx * cx + cy * cy + cz * cz
        for a in range(3):
            for b in range(3):
                work[i, _W_IC + 3 * a + b] = inertia_com[i, a, b] - m * com[i, a] * com[i, b]
            work[i, _W_IC + 4 * a] += m * c2
        work[i, _W_H] = m * cx
        work[i, _W_H + 1] = m * cy
        work[i, _W_H + 2] = m * cz
        work[i, _W_M] = m
    for i in range(n - 1, -1, -1):
        sx = axis[i, 0]
        sy = axis[i, 1]
        sz = axis[i, 2]
        hx = work[i, _W_H]
        hy = work[i, _W_H + 1]
        hz = work[i, _W_H + 2]
        # spatial force to give the composite body a unit acceleration about s:
        # f = s x h, n_O = I_O s
        fx = sy * hz - sz * hy
        fy = sz * hx - sx * hz
        fz = sx * hy - sy * hx
        nx = work[i, _W_IC + 0] * sx + work[i, _W_IC + 1] * sy + work[i, _W_IC + 2] * sz
        ny = work[i, _W_IC + 3] * sx + work[i, _W_IC + 4] * sy + work[i, _W_IC + 5] * sz
        nz = work[i, _W_IC + 6] * sx + work[i, _W_IC + 7] * sy + work[i, _W_IC + 8] * sz
        M[i, m_off + i] = sx * nx + sy * ny + sz * nz
        j = i
        k = parent[j]
        while k >= 0:
            fx, fy, fz, nx, ny, nz = _force_to_parent(work, j, placement_translation, fx, fy, fz, nx, ny, nz)
            v = axis[k, 0] * nx + axis[k, 1] * ny + axis[k, 2] * nz
            M[k, m_off + i] = v
            M[i, m_off + k] = v
            j = k
            k = parent[j]
        p = parent[i]
        if p >= 0:
            # add composite i to its parent, expressed in parent frame
            r = work[i, 0:9]
            tx = placement_translation[i, 0]
            ty = placement_translation[i, 1]
            tz = placement_translation[i, 2]
            m = work[i, _W_M]
            # h' = R h
            hpx = r[0] * hx + r[1] * hy + r[2] * hz
            hpy = r[3] * hx + r[4] * hy + r[5] * hz
            hpz = r[6] * hx + r[7] * hy + r[8] * hz
            t0 = tx
            t1 = ty
            t2 = tz
            ht = hpx * t0 + hpy * t1 + hpz * t2
            tt = t0 * t0 + t1 * t1 + t2 * t2
            # R I R^T
            for a in range(3):
                ra0 = r[3 * a]
                ra1 = r[3 * a + 1]
                ra2 = r[3 * a + 2]
                # row a of R I
                q0 = ra0 * work[i, _W_IC + 0] + ra1 * work[i, _W_IC + 3] + ra2 * work[i, _W_IC + 6]
                q1 = ra0 * work[i, _W_IC + 1] + ra1 * work[i, _W_IC + 4] + ra2 * work[i, _W_IC + 7]
                q2 = ra0 * work[i, _W_IC + 2] + ra1 * work[i, _W_IC + 5] + ra2 * work[i, _W_IC + 8]
                for b in range(3):
                    val = q0 * r[3 * b] + q1 * r[3 * b + 1] + q2 * r[3 * b + 2]
                    ta = t0 if a == 0 else (t1 if a == 1 else t2)
                    tb = t0 if b == 0 else (t1 if b == 1 else t2)
                    ha = hpx if a == 0 else (hpy if a == 1 else hpz)
                    hb = hpx if b == 0 else (hpy if b == 1 else hpz)
                    val += -m * ta * tb - ha * tb - ta * hb
                    if a == b:
                        val += m * tt + 2.0 * ht
                    work[p, _W_IC + 3 * a + b] += val
            work[p, _W_H] += hpx + m * t0
            work[p, _W_H + 1] += hpy + m * t1
            work[p, _W_H + 2] += hpz + m * t2
            work[p, _W_M] += m


# ABA workspace layout, row i (joint i), after [0:9] = R_i (see _joint_rotations):
#   [9:15] v_i spatial velocity (linear, angular), [15:21] c_i velocity-product
#   acceleration, [21:42] articulated inertia IA_i = [[A, B], [B^T, C]] about the
#   origin of frame i, stored as A (symmetric: 00 01 02 11 12 22), B (3x3 row-major),
#   C (symmetric, as A), [42:48] articulated bias force pA_i (force, moment),
#   [48:54] U_i = IA_i S_i, [54] D_i, [55] u_i, [56:62] spatial acceleration a_i;
#   all in frame i.
_A_V = 9
_A_C = 15
_A_I = 21
_A_P = 42
_A_U = 48
_A_D = 54
_A_UU = 55
_A_A = 56
_A_END = 62


@numba.njit(cache=True)
def _rot_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22, s00, s01, s02, s11, s12, s22):
    """R S R^T for a symmetric S given by its upper triangle; returns the upper triangle."""
    m00 = r00 * s00 + r01 * s01 + r02 * s02
    m01 = r00 * s01 + r01 * s11 + r02 * s12
    m02 = r00 * s02 + r01 * s12 + r02 * s22
    m10 = r10 * s00 + r11 * s01 + r12 * s02
    m11 = r10 * s01 + r11 * s11 + r12 * s12
    m12 = r10 * s02 + r11 * s12 + r12 * s22
    m20 = r20 * s00 + r21 * s01 + r22 * s02
    m21 = r20 * s01 + r21 * s11 + r22 * s12
    m22 = r20 * s02 + r21 * s12 + r22 * s22
    return (m00 * r00 + m01 * r01 + m02 * r02,
            m00 * r10 + m01 * r11 + m02 * r12,
            m00 * r20 + m01 * r21 + m02 * r22,
            m10 * r10 + m11 * r11 + m12 * r12,
            m10 * r20 + m11 * r21 + m12 * r22,
            m20 * r20 + m21 * r21 + m22 * r22)


@numba.njit(cache=True)
def _aba_core(parent, placement_translation, mass, com, inertia_com, gravity,
              work, armature, qd, tau, out):
    """Articulated-Body Algorithm; out <- (M + diag(armature))^-1 (tau - C qd - g).

    For z-aligned chains (:meth:`ChainParameters.z_aligned`): every joint turns about
    the z axis of its frame, so the motion subspace is ``S = e_6`` and ``U = IA S`` is a
    column of ``IA``. Spatial vectors are (linear, angular) about the origin of the
    joint frame, the base acceleration is -gravity (as pinocchio). Requires
    work[:, 0:9] to hold the joint rotations for q. ``tau`` may alias ``out``. Returns
    False (``out`` undefined) if a pivot ``D_i`` is not positive.
    """
    n = parent.shape[0]
    o = _A_I
    # ---------------- pass 1: velocities, bias terms, body inertias ----------
    for i in range(n):
        p = parent[i]
        r00 = work[i, 0]
        r01 = work[i, 1]
        r02 = work[i, 2]
        r10 = work[i, 3]
        r11 = work[i, 4]
        r12 = work[i, 5]
        r20 = work[i, 6]
        r21 = work[i, 7]
        r22 = work[i, 8]
        if p < 0:
            ux = 0.0
            uy = 0.0
            uz = 0.0
            wpx = 0.0
            wpy = 0.0
            wpz = 0.0
        else:
            tx = placement_translation[i, 0]
            ty = placement_translation[i, 1]
            tz = placement_translation[i, 2]
            wpx = work[p, _A_V + 3]
            wpy = work[p, _A_V + 4]
            wpz = work[p, _A_V + 5]
            # linear velocity at the origin of frame i: v_p + w_p x t
            ux = work[p, _A_V] + (wpy * tz - wpz * ty)
            uy = work[p, _A_V + 1] + (wpz * tx - wpx * tz)
            uz = work[p, _A_V + 2] + (wpx * ty - wpy * tx)
        qdi = qd[i]
        vx = r00 * ux + r10 * uy + r20 * uz
        vy = r01 * ux + r11 * uy + r21 * uz
        vz = r02 * ux + r12 * uy + r22 * uz
        wx = r00 * wpx + r10 * wpy + r20 * wpz
        wy = r01 * wpx + r11 * wpy + r21 * wpz
        wz = r02 * wpx + r12 * wpy + r22 * wpz + qdi
        work[i, _A_V] = vx
        work[i, _A_V + 1] = vy
        work[i, _A_V + 2] = vz
        work[i, _A_V + 3] = wx
        work[i, _A_V + 4] = wy
        work[i, _A_V + 5] = wz
        # c = v x (S qd) = [v x j; w x j] with j = (0, 0, qd)
        work[i, _A_C] = vy * qdi
        work[i, _A_C + 1] = -vx * qdi
        work[i, _A_C + 2] = 0.0
        work[i, _A_C + 3] = wy * qdi
        work[i, _A_C + 4] = -wx * qdi
        work[i, _A_C + 5] = 0.0
        # body spatial inertia about the frame origin: A = m 1, B = -m [c], C = I_O
        m = mass[i]
        cx = com[i, 0]
        cy = com[i, 1]
        cz = com[i, 2]
        mcx = m * cx
        mcy = m * cy
        mcz = m * cz
        c00 = inertia_com[i, 0, 0] + m * (cy * cy + cz * cz)
        c01 = inertia_com[i, 0, 1] - mcx * cy
        c02 = inertia_com[i, 0, 2] - mcx * cz
        c11 = inertia_com[i, 1, 1] + m * (cx * cx + cz * cz)
        c12 = inertia_com[i, 1, 2] - mcy * cz
        c22 = inertia_com[i, 2, 2] + m * (cx * cx + cy * cy)
        work[i, o] = m
        work[i, o + 1] = 0.0
        work[i, o + 2] = 0.0
        work[i, o + 3] = m
        work[i, o + 4] = 0.0
        work[i, o + 5] = m
        work[i, o + 6] = 0.0
        work[i, o + 7] = mcz
        work[i, o + 8] = -mcy
        work[i, o + 9] = -mcz
        work[i, o + 10] = 0.0
        work[i, o + 11] = mcx
        work[i, o + 12] = mcy
        work[i, o + 13] = -mcx
        work[i, o + 14] = 0.0
        work[i, o + 15] = c00
        work[i, o + 16] = c01
        work[i, o + 17] = c02
        work[i, o + 18] = c11
        work[i, o + 19] = c12
        work[i, o + 20] = c22
        # h = I v: f = m (v + w x c), n = I_O w + m c x v
        fx = m * vx + (mcz * wy - mcy * wz)
        fy = m * vy + (mcx * wz - mcz * wx)
        fz = m * vz + (mcy * wx - mcx * wy)
        nx = c00 * wx + c01 * wy + c02 * wz + (mcy * vz - mcz * vy)
        ny = c01 * wx + c11 * wy + c12 * wz + (mcz * vx - mcx * vz)
        nz = c02 * wx + c12 * wy + c22 * wz + (mcx * vy - mcy * vx)
        # pA = v x* h = [w x f; w x n + v x f]
        work[i, _A_P] = wy * fz - wz * fy
        work[i, _A_P + 1] = wz * fx - wx * fz
        work[i, _A_P + 2] = wx * fy - wy * fx
        work[i, _A_P + 3] = (wy * nz - wz * ny) + (vy * fz - vz * fy)
        work[i, _A_P + 4] = (wz * nx - wx * nz) + (vz * fx - vx * fz)
        work[i, _A_P + 5] = (wx * ny - wy * nx) + (vx * fy - vy * fx)
    # ---------------- pass 2: articulated inertias, backward ----------------
    for i in range(n - 1, -1, -1):
        a00 = work[i, o]
        a01 = work[i, o + 1]
        a02 = work[i, o + 2]
        a11 = work[i, o + 3]
        a12 = work[i, o + 4]
        a22 = work[i, o + 5]
        b00 = work[i, o + 6]
        b01 = work[i, o + 7]
        b02 = work[i, o + 8]
        b10 = work[i, o + 9]
        b11 = work[i, o + 10]
        b12 = work[i, o + 11]
        b20 = work[i, o + 12]
        b21 = work[i, o + 13]
        b22 = work[i, o + 14]
        c00 = work[i, o + 15]
        c01 = work[i, o + 16]
        c02 = work[i, o + 17]
        c11 = work[i, o + 18]
        c12 = work[i, o + 19]
        c22 = work[i, o + 20]
        # U = IA S = [B e_z; C e_z], D = S^T U + armature, u = tau - S^T pA
        u0 = b02
        u1 = b12
        u2 = b22
        u3 = c02
        u4 = c12
        u5 = c22
        D = c22 + armature[i]
        if not (D > 0.0):
            return False
        uu = tau[i] - work[i, _A_P + 5]
        work[i, _A_U] = u0
        work[i, _A_U + 1] = u1
        work[i, _A_U + 2] = u2
        work[i, _A_U + 3] = u3
        work[i, _A_U + 4] = u4
        work[i, _A_U + 5] = u5
        work[i, _A_D] = D
        work[i, _A_UU] = uu
        p = parent[i]
        if p < 0:
            continue
        invD = 1.0 / D
        v0 = u0 * invD
        v1 = u1 * invD
        v2 = u2 * invD
        v3 = u3 * invD
        v4 = u4 * invD
        v5 = u5 * invD
        # Ia = IA - U U^T / D
        a00 -= v0 * u0
        a01 -= v0 * u1
        a02 -= v0 * u2
        a11 -= v1 * u1
        a12 -= v1 * u2
        a22 -= v2 * u2
        b00 -= v0 * u3
        b01 -= v0 * u4
        b02 -= v0 * u5
        b10 -= v1 * u3
        b11 -= v1 * u4
        b12 -= v1 * u5
        b20 -= v2 * u3
        b21 -= v2 * u4
        b22 -= v2 * u5
        c00 -= v3 * u3
        c01 -= v3 * u4
        c02 -= v3 * u5
        c11 -= v4 * u4
        c12 -= v4 * u5
        c22 -= v5 * u5
        # pa = pA + Ia c + U u / D
        e0 = work[i, _A_C]
        e1 = work[i, _A_C + 1]
        e2 = work[i, _A_C + 2]
        e3 = work[i, _A_C + 3]
        e4 = work[i, _A_C + 4]
        e5 = work[i, _A_C + 5]
        fx = (work[i, _A_P] + v0 * uu + a00 * e0 + a01 * e1 + a02 * e2
              + b00 * e3 + b01 * e4 + b02 * e5)
        fy = (work[i, _A_P + 1] + v1 * uu + a01 * e0 + a11 * e1 + a12 * e2
              + b10 * e3 + b11 * e4 + b12 * e5)
        fz = (work[i, _A_P + 2] + v2 * uu + a02 * e0 + a12 * e1 + a22 * e2
              + b20 * e3 + b21 * e4 + b22 * e5)
        nx = (work[i, _A_P + 3] + v3 * uu + b00 * e0 + b10 * e1 + b20 * e2
              + c00 * e3 + c01 * e4 + c02 * e5)
        ny = (work[i, _A_P + 4] + v4 * uu + b01 * e0 + b11 * e1 + b21 * e2
              + c01 * e3 + c11 * e4 + c12 * e5)
        nz = (work[i, _A_P + 5] + v5 * uu + b02 * e0 + b12 * e1 + b22 * e2
              + c02 * e3 + c12 * e4 + c22 * e5)
        Fx, Fy, Fz, Nx, Ny, Nz = _force_to_parent(work, i, placement_translation, fx, fy, fz, nx, ny, nz)
        work[p, _A_P] += Fx
        work[p, _A_P + 1] += Fy
        work[p, _A_P + 2] += Fz
        work[p, _A_P + 3] += Nx
        work[p, _A_P + 4] += Ny
        work[p, _A_P + 5] += Nz
        # the inertia transform below needs R and t of joint i explicitly
        r00 = work[i, 0]
        r01 = work[i, 1]
        r02 = work[i, 2]
        r10 = work[i, 3]
        r11 = work[i, 4]
        r12 = work[i, 5]
        r20 = work[i, 6]
        r21 = work[i, 7]
        r22 = work[i, 8]
        tx = placement_translation[i, 0]
        ty = placement_translation[i, 1]
        tz = placement_translation[i, 2]
        # inertia to the parent: rotate the blocks (X <- R X R^T), then shift the
        # reference point by t: A_p = A, B_p = B - A T, C_p = C + T B - B^T T - T A T
        # with T = [t]x
        A00, A01, A02, A11, A12, A22 = _rot_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22,
                                                a00, a01, a02, a11, a12, a22)
        C00, C01, C02, C11, C12, C22 = _rot_sym(r00, r01, r02, r10, r11, r12, r20, r21, r22,
                                                c00, c01, c02, c11, c12, c22)
        # R B
        m00 = r00 * b00 + r01 * b10 + r02 * b20
        m01 = r00 * b01 + r01 * b11 + r02 * b21
        m02 = r00 * b02 + r01 * b12 + r02 * b22
        m10 = r10 * b00 + r11 * b10 + r12 * b20
        m11 = r10 * b01 + r11 * b11 + r12 * b21
        m12 = r10 * b02 + r11 * b12 + r12 * b22
        m20 = r20 * b00 + r21 * b10 + r22 * b20
        m21 = r20 * b01 + r21 * b11 + r22 * b21
        m22 = r20 * b02 + r21 * b12 + r22 * b22
        # B' = (R B) R^T
        B00 = m00 * r00 + m01 * r01 + m02 * r02
        B01 = m00 * r10 + m01 * r11 + m02 * r12
        B02 = m00 * r20 + m01 * r21 + m02 * r22
        B10 = m10 * r00 + m11 * r01 + m12 * r02
        B11 = m10 * r10 + m11 * r11 + m12 * r12
        B12 = m10 * r20 + m11 * r21 + m12 * r22
        B20 = m20 * r00 + m21 * r01 + m22 * r02
        B21 = m20 * r10 + m21 * r11 + m22 * r12
        B22 = m20 * r20 + m21 * r21 + m22 * r22
        # X = A T: row a of X = (row a of A) x t
        X00 = A01 * tz - A02 * ty
        X01 = A02 * tx - A00 * tz
        X02 = A00 * ty - A01 * tx
        X10 = A11 * tz - A12 * ty
        X11 = A12 * tx - A01 * tz
        X12 = A01 * ty - A11 * tx
        X20 = A12 * tz - A22 * ty
        X21 = A22 * tx - A02 * tz
        X22 = A02 * ty - A12 * tx
        # Y = T B: column b of Y = t x (column b of B)
        Y00 = ty * B20 - tz * B10
        Y10 = tz * B00 - tx * B20
        Y20 = tx * B10 - ty * B00
        Y01 = ty * B21 - tz * B11
        Y11 = tz * B01 - tx * B21
        Y21 = tx * B11 - ty * B01
        Y02 = ty * B22 - tz * B12
        Y12 = tz * B02 - tx * B22
        Y22 = tx * B12 - ty * B02
        # Z = T A T = T X (symmetric): column b of Z = t x (column b of X)
        Z00 = ty * X20 - tz * X10
        Z01 = ty * X21 - tz * X11
        Z02 = ty * X22 - tz * X12
        Z11 = tz * X01 - tx * X21
        Z12 = tz * X02 - tx * X22
        Z22 = tx * X12 - ty * X02
        # -B^T T = (T B)^T = Y^T
        work[p, o] += A00
        work[p, o + 1] += A01
        work[p, o + 2] += A02
        work[p, o + 3] += A11
        work[p, o + 4] += A12
        work[p, o + 5] += A22
        work[p, o + 6] += B00 - X00
        work[p, o + 7] += B01 - X01
        work[p, o + 8] += B02 - X02
        work[p, o + 9] += B10 - X10
        work[p, o + 10] += B11 - X11
        work[p, o + 11] += B12 - X12
        work[p, o + 12] += B20 - X20
        work[p, o + 13] += B21 - X21
        work[p, o + 14] += B22 - X22
        work[p, o + 15] += C00 + 2.0 * Y00 - Z00
        work[p, o + 16] += C01 + Y01 + Y10 - Z01
        work[p, o + 17] += C02 + Y02 + Y20 - Z02
        work[p, o + 18] += C11 + 2.0 * Y11 - Z11
        work[p, o + 19] += C12 + Y12 + Y21 - Z12
        work[p, o + 20] += C22 + 2.0 * Y22 - Z22
    # ---------------- pass 3: accelerations, forward ------------------------
    for i in range(n):
        p = parent[i]
        r00 = work[i, 0]
        r01 = work[i, 1]
        r02 = work[i, 2]
        r10 = work[i, 3]
        r11 = work[i, 4]
        r12 = work[i, 5]
        r20 = work[i, 6]
        r21 = work[i, 7]
        r22 = work[i, 8]
        if p < 0:
            ux = -gravity[0]
            uy = -gravity[1]
            uz = -gravity[2]
            apx = 0.0
            apy = 0.0
            apz = 0.0
        else:
            tx = placement_translation[i, 0]
            ty = placement_translation[i, 1]
            tz = placement_translation[i, 2]
            apx = work[p, _A_A + 3]
            apy = work[p, _A_A + 4]
            apz = work[p, _A_A + 5]
            ux = work[p, _A_A] + (apy * tz - apz * ty)
            uy = work[p, _A_A + 1] + (apz * tx - apx * tz)
            uz = work[p, _A_A + 2] + (apx * ty - apy * tx)
        a0 = r00 * ux + r10 * uy + r20 * uz + work[i, _A_C]
        a1 = r01 * ux + r11 * uy + r21 * uz + work[i, _A_C + 1]
        a2 = r02 * ux + r12 * uy + r22 * uz + work[i, _A_C + 2]
        a3 = r00 * apx + r10 * apy + r20 * apz + work[i, _A_C + 3]
        a4 = r01 * apx + r11 * apy + r21 * apz + work[i, _A_C + 4]
        a5 = r02 * apx + r12 * apy + r22 * apz + work[i, _A_C + 5]
        ua = (work[i, _A_U] * a0 + work[i, _A_U + 1] * a1 + work[i, _A_U + 2] * a2
              + work[i, _A_U + 3] * a3 + work[i, _A_U + 4] * a4 + work[i, _A_U + 5] * a5)
        qdd = (work[i, _A_UU] - ua) / work[i, _A_D]
        out[i] = qdd
        work[i, _A_A] = a0
        work[i, _A_A + 1] = a1
        work[i, _A_A + 2] = a2
        work[i, _A_A + 3] = a3
        work[i, _A_A + 4] = a4
        work[i, _A_A + 5] = a5 + qdd
    return True

@numba.njit(cache=True)
def _is_serial(parent):
    for i in range(parent.shape[0]):
        if parent[i] != i - 1:
            return False
    return True


@numba.njit(cache=True)
def rnea_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                gravity, work, q, qd, qdd, out):
    """Inverse dynamics: out (n,) <- M(q) qdd + C(q, qd) qd + g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, qdd)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, qdd, True, True, out)


@numba.njit(cache=True)
def bias_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                gravity, work, q, qd, out):
    """Nonlinear effects: out (n,) <- C(q, qd) qd + g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, q, True, False, out)


@numba.njit(cache=True)
def gravity_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
                   gravity, work, q, out):
    """Generalized gravity: out (n,) <- g(q)  [N m]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, q, q, False, False, out)


@numba.njit(cache=True)
def _zero_unrelated(parent, M, m_off):
    """Zero M entries of joint pairs that are not ancestor/descendant (trees only)."""
    n = parent.shape[0]
    for i in range(n):
        for k in range(i):
            # is k an ancestor of i?
            j = parent[i]
            while j > k:
                j = parent[j]
            if j != k:
                M[i, m_off + k] = 0.0
                M[k, m_off + i] = 0.0


@numba.njit(cache=True)
def mass_matrix_kernel(parent, placement_rotation, placement_translation, axis, mass, com,
                       inertia_com, gravity, work, q, out):
    """Joint-space inertia matrix: out (n, n) <- M(q), full and symmetric  [kg m^2]."""
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    if out.ndim != 2 or out.shape[0] != n or out.shape[1] != n:
        raise ValueError("out must have shape (n, n)")
    _joint_rotations(placement_rotation, axis, q, work)
    if not _is_serial(parent):
        _zero_unrelated(parent, out, 0)
    _crba_core(parent, placement_translation, axis, mass, com, inertia_com, work, out, 0)


@numba.njit(cache=True)
def forward_dynamics_kernel(parent, placement_rotation, placement_translation, axis, mass, com,
                            inertia_com, gravity, work, q, qd, tau, out):
    """Forward dynamics: out (n,) <- M(q)^-1 (tau - C(q, qd) qd - g(q))  [rad/s^2].

    Uses CRBA + in-place Cholesky in the workspace; raises ValueError if M(q)
    is not positive definite.
    """
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, tau)
    _check_vec(n, out)
    _joint_rotations(placement_rotation, axis, q, work)
    _rnea_core(parent, placement_translation, axis, mass, com, inertia_com, gravity,
               work, q, qd, q, True, False, out)
    for i in range(n):
        out[i] = tau[i] - out[i]
    off = WORK_COLUMNS
    if not _is_serial(parent):
        _zero_unrelated(parent, work, off)
    _crba_core(parent, placement_translation, axis, mass, com, inertia_com, work, work, off)
    # Cholesky M = L L^T, L stored in the lower triangle of the M block
    for j in range(n):
        d = work[j, off + j]
        for k in range(j):
            d -= work[j, off + k] * work[j, off + k]
        if not (d > 0.0):
            raise ValueError("forward_dynamics_kernel: mass matrix is not positive definite")
        d = np.sqrt(d)
        work[j, off + j] = d
        for i in range(j + 1, n):
            s = work[i, off + j]
            for k in range(j):
                s -= work[i, off + k] * work[j, off + k]
            work[i, off + j] = s / d
    # L y = b
    for i in range(n):
        s = out[i]
        for k in range(i):
            s -= work[i, off + k] * out[k]
        out[i] = s / work[i, off + i]
    # L^T x = y
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= work[k, off + i] * out[k]
        out[i] = s / work[i, off + i]


@numba.njit(cache=True)
def aba_kernel(parent, placement_rotation, placement_translation, axis, mass, com, inertia_com,
               gravity, work, armature, q, qd, tau, out):
    """Forward dynamics with joint armature by the O(n) Articulated-Body Algorithm:
    out (n,) <- (M(q) + diag(armature))^-1 (tau - C(q, qd) qd - g(q))  [rad/s^2].

    ``armature`` (n,) [kg m^2] is added on the joint-space diagonal exactly like
    pinocchio's ``model.armature`` (e.g. reflected rotor inertia ``Jm/r^2``).
    Raises ValueError if an articulated pivot is not positive (D not positive definite).
    """
    n = parent.shape[0]
    _check_work(n, work)
    _check_vec(n, q)
    _check_vec(n, qd)
    _check_vec(n, tau)
    _check_vec(n, out)
    _check_vec(n, armature)
    for i in range(n):
        if axis[i, 0] != 0.0 or axis[i, 1] != 0.0 or axis[i, 2] != 1.0:
            raise ValueError("aba_kernel: every joint axis must be e_z; pass ChainParameters.kernel_args()")
    _joint_rotations(placement_rotation, axis, q, work)
    if not _aba_core(parent, placement_translation, mass, com, inertia_com, gravity,
                     work, armature, qd, tau, out):
        raise ValueError("aba_kernel: M(q) + diag(armature) is not positive definite")


# Short aliases (same dispatchers).
rnea = rnea_kernel
mass_matrix = mass_matrix_kernel
bias = bias_kernel
gravity = gravity_kernel
forward_dynamics = forward_dynamics_kernel


# ---------------------------------------------------------------------- #
class CompiledChain:
    """Python-level convenience wrapper around the kernels.

    Methods take array-likes of shape ``(n,)`` and return new arrays. One
    instance holds one workspace: not thread-safe (use one instance, or one
    ``params.kernel_args()`` tuple, per thread).
    """

    def __init__(self, params: ChainParameters):
        if not isinstance(params, ChainParameters):
            raise TypeError(f"expected ChainParameters, got {type(params).__name__}")
        self.params = params
        self.n = params.n
        self._args = params.kernel_args()

    @classmethod
    def from_pinocchio(cls, model) -> "CompiledChain":
        return cls(ChainParameters.from_pinocchio(model))

    @property
    def args(self) -> tuple:
        """The kernel argument tuple (with this instance's workspace) used by the methods."""
        return self._args

    def _vec(self, x, name):
        a = np.ascontiguousarray(x, dtype=np.float64)
        if a.shape != (self.n,):
            raise ValueError(f"{name} must have shape ({self.n},), got {a.shape}")
        return a

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), (n, n) [kg m^2]."""
        out = np.empty((self.n, self.n))
        mass_matrix_kernel(*self._args, self._vec(q, "q"), out)
        return out

    def bias(self, q, qd) -> np.ndarray:
        """C(q, qd) qd + g(q), (n,) [N m]."""
        out = np.empty(self.n)
        bias_kernel(*self._args, self._vec(q, "q"), self._vec(qd, "qd"), out)
        return out

    def gravity(self, q) -> np.ndarray:
        """g(q), (n,) [N m]."""
        out = np.empty(self.n)
        gravity_kernel(*self._args, self._vec(q, "q"), out)
        return out

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = M(q) qdd + C(q, qd) qd + g(q), (n,) [N m]."""
        out = np.empty(self.n)
        rnea_kernel(*self._args, self._vec(q, "q"), self._vec(qd, "qd"), self._vec(qdd, "qdd"), out)
        return out

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """qdd = M(q)^-1 (tau - C(q, qd) qd - g(q)), (n,) [rad/s^2]."""
        out = np.empty(self.n)
        forward_dynamics_kernel(*self._args, self._vec(q, "q"), self._vec(qd, "qd"),
                                self._vec(tau, "tau"), out)
        return out
