"""Compiled (numba) rigid-body dynamics for kinematic chains of revolute joints.

The model/data split follows pinocchio: a :class:`ChainParameters` is the
immutable description of the arm, extracted once from a ``pinocchio.Model``;
the kernels take its arrays plus a reusable *workspace* and write into
preallocated outputs, so they can be called thousands of times per simulated
second from inside other ``numba.njit`` loops without allocating.

:class:`ChainParameters` (the model, plain Python) and :class:`CompiledChain` are
defined here; the kernels are in :mod:`dfl.models.rigid_body`, one algorithm per
module (``workspace``, ``rnea``, ``crba``, ``aba`` and the public ``dynamics``), and
every name of theirs that this module had, private ones included, is importable from
here. Compiled code elsewhere that calls (or inlines) them depends on every file of
:data:`SOURCES` for numba's cache (:func:`dfl._numba_cache.drop_stale_cache`).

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
``args = params.kernel_args()`` is the plain tuple, in the field order of :class:`ChainArgs`,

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
from pathlib import Path

import numpy as np

from .rigid_body import SOURCES as _KERNEL_SOURCES
from .rigid_body.dynamics import (aba_kernel, bias, bias_kernel, forward_dynamics, forward_dynamics_kernel, gravity,
                                  gravity_kernel, mass_matrix, mass_matrix_kernel, rnea, rnea_kernel)
from .rigid_body.workspace import WORK_COLUMNS, make_workspace

# The kernels' private names that lived here before the split (the simulation kernels and the
# sweep's batch loop compile against some of them), still importable from this module.
from .rigid_body.aba import _A_A, _A_C, _A_D, _A_END, _A_I, _A_P, _A_U, _A_UU, _A_V, _aba_core, _rot_sym  # noqa: F401
from .rigid_body.crba import _crba_core, _is_serial, _zero_unrelated  # noqa: F401
from .rigid_body.rnea import _rnea_core  # noqa: F401
from .rigid_body.workspace import (_W_ACC, _W_F, _W_H, _W_IC, _W_M, _W_N, _W_OM, _W_OMD,  # noqa: F401
                                   _check_vec, _check_work, _force_to_parent, _joint_rotations)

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
    "SOURCES",
]

#: The source files of the model and its kernels (this module and :mod:`dfl.models.rigid_body`'s):
#: compiled code that calls the kernels is stale when any of them changed, so modules with such
#: code pass all of them to :func:`dfl._numba_cache.drop_stale_cache`.
SOURCES: tuple[Path, ...] = (Path(__file__), *_KERNEL_SOURCES)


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


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


# The kernel_args() tuple, nine arrays; its fixed length lets mypy check ``kernel(*args, q, ..., out)``.
_KernelArgs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                    np.ndarray]


class ChainArgs(NamedTuple):
    """The arrays of the ``*_kernel`` functions (:meth:`ChainParameters.kernel_args`), in z-aligned joint frames.

    numba compiles the named fields at no run-time cost; the simulator's bundles carry the
    chain as one. :meth:`ChainParameters.kernel_args` returns the same arrays as a *plain* tuple,
    because numba cannot star-unpack a named tuple (``kernel(*args, q, ..., out)`` inside
    ``@njit`` code). Shapes for ``n`` joints; see :class:`ChainParameters` for the first eight.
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

    def kernel_args(self) -> _KernelArgs:
        """``(parent, placement_rotation, placement_translation, axis, mass, com,
        inertia_com, gravity, work)`` for the ``*_kernel`` functions.

        The arrays describe the same chain in z-aligned joint frames
        (:meth:`z_aligned`). Each call allocates a new workspace ``work``: build the
        tuple once, outside hot loops, and use one tuple per thread. A plain tuple in the
        field order of :class:`ChainArgs` (``ChainArgs(*args)`` names it), so that numba code
        can call ``kernel(*args, ...)``.
        """
        z = self.z_aligned()
        return (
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
