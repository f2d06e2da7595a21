"""Results of a closed-loop simulation.

A :class:`SimulationResult` holds the time histories on the output grid (all
``(k, n)`` arrays, ``k`` output points, ``n`` joints) and, for digital runs, the
per-sample quantities of the controller (``(K, n)`` arrays, ``K`` samples).
:meth:`SimulationResult.summary` reduces it to per-joint figures of merit
(:class:`RunSummary`); :meth:`SimulationResult.to_csv` writes it to a file.

Units: s, rad, rad/s, rad/s^2, V, N*m.

Conventions
-----------
* ``V`` at an output time ``t`` is the voltage applied *from* ``t`` on (right
  continuous). For a digital run it is the held (zero-order-hold) value of the
  interval containing ``t``; at the final time it is the last applied value.
* ``u = r^-1 km R^-1 V`` is the generalised input of the *plant* produced by the
  applied voltage (N*m), and ``tau_l`` the load torque the arm feels,
  :meth:`dfl.models.plant.Plant.load_torque` (including Coulomb friction if the
  plant has it).
* ``saturated[k, j]`` is True where the command behind ``V[k, j]`` exceeded
  ``V_max`` (it was clipped if saturation was on; for a continuous run with
  ``saturate=False`` it marks where the unclipped command is beyond the limit).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult", "RunSummary", "SimulationDiverged", "CSV_QUANTITIES", "alternating_component"]

#: (attribute, column prefix, unit suffix) written by :meth:`SimulationResult.to_csv`, in order.
CSV_QUANTITIES = (
    ("q", "q", "_rad"),
    ("qd", "qd", "_rad_s"),
    ("q_d", "q_d", "_rad"),
    ("error", "error", "_rad"),
    ("V", "V", "_V"),
    ("u", "u", "_Nm"),
    ("tau_l", "tau_l", "_Nm"),
    ("saturated", "saturated", ""),
)


@dataclass(frozen=True, eq=False)
class RunSummary:
    """Per-joint figures of merit of one run, arrays of shape (n,).

    Attributes
    ----------
    max_abs_error_rad : ndarray
        ``max |q_d - q|`` over the output points, rad.
    rms_error_rad : ndarray
        Root mean square of ``q_d - q`` over the output points, rad.
    max_abs_voltage_V : ndarray
        ``max |V|`` of the applied voltage, V.
    saturated_fraction : ndarray
        Fraction of controller *samples* whose command saturated (digital runs),
        or of output points (continuous runs), in [0, 1].
    max_abs_load_torque_Nm : ndarray
        ``max |tau_l|``, N*m (NaN when the run did not record ``qdd`` at every output
        point, ``metadata["record_acceleration"]`` False).
    """

    max_abs_error_rad: np.ndarray
    rms_error_rad: np.ndarray
    max_abs_voltage_V: np.ndarray
    saturated_fraction: np.ndarray
    max_abs_load_torque_Nm: np.ndarray

    def to_dict(self) -> dict:
        """Plain-data view: the five attribute names mapped to lists of floats."""
        return {
            "max_abs_error_rad": [float(v) for v in self.max_abs_error_rad],
            "rms_error_rad": [float(v) for v in self.rms_error_rad],
            "max_abs_voltage_V": [float(v) for v in self.max_abs_voltage_V],
            "saturated_fraction": [float(v) for v in self.saturated_fraction],
            "max_abs_load_torque_Nm": [float(v) for v in self.max_abs_load_torque_Nm],
        }


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time histories of a closed-loop run.

    Output-grid arrays (shape ``(k, n)`` unless noted)
    ---------------------------------------------------
    t : ndarray, shape (k,)
        Output times, s.
    q, qd, qdd : ndarray
        Joint position (rad), velocity (rad/s), acceleration (rad/s^2) of the plant
        (``qdd`` right-continuous, i.e. with the voltage applied from ``t`` on). A digital
        run with ``metadata["record_acceleration"]`` False did not record ``qdd`` inside
        the sample intervals: NaN there (and in ``tau_l``).
    q_d, qd_d, qdd_d : ndarray
        Desired trajectory, rad, rad/s, rad/s^2.
    error : ndarray
        ``q_d - q``, rad.
    V : ndarray
        Applied motor voltage, V (held value for digital runs).
    u : ndarray
        Plant generalised input ``r^-1 km R^-1 V``, N*m.
    tau_l : ndarray
        Load torque felt by the arm, N*m (from ``qdd``: NaN where that is).
    saturated : ndarray of bool
        Whether the command behind ``V`` saturated.

    Digital runs only (``None`` otherwise; shape ``(K, n)`` unless noted)
    ---------------------------------------------------------------------
    t_samples : ndarray, shape (K,)
        Sample instants ``t_k = k Ts``, s.
    q_measured_samples : ndarray
        Position the controller read (after encoder quantization), rad.
    qd_estimate_samples : ndarray
        Velocity the controller used, rad/s.
    error_samples : ndarray
        ``e_k = q_d(t_k) - q_measured``, rad.
    compensator_output_samples : ndarray
        Output of ``D(z)`` (replaces ``Kd e' + Kp e``), rad/s^2.
    v_samples : ndarray
        ``v_k = qdd_d(t_k) + (D(z) e)_k``, rad/s^2.
    u_samples : ndarray
        Controller's ``u_k = D(q) v_k + h(q, qd)`` with its model, N*m.
    V_command_samples : ndarray
        ``R km^-1 r u_k`` before saturation, V.
    V_samples : ndarray
        Command issued at ``t_k`` (after saturation), V.
    V_applied_samples : ndarray
        Voltage held on ``[t_k, t_k+1)`` (``V_samples`` delayed by ``delay_samples``), V.
    saturated_samples : ndarray of bool
        ``|V_command_samples| > V_max``.

    Metadata
    --------
    kind : str
        ``"continuous"`` or ``"digital"``.
    Ts : float or None
        Sampling period, s.
    method : str or None
        Discretization method of the compensator.
    delay_samples : int
        Computation delay, samples.
    metadata : dict
        Everything else (options, integrator statistics, plant names ...).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    error: np.ndarray
    V: np.ndarray
    u: np.ndarray
    tau_l: np.ndarray
    saturated: np.ndarray
    kind: str = "continuous"
    Ts: float | None = None
    method: str | None = None
    delay_samples: int = 0
    t_samples: np.ndarray | None = None
    q_measured_samples: np.ndarray | None = None
    qd_estimate_samples: np.ndarray | None = None
    error_samples: np.ndarray | None = None
    compensator_output_samples: np.ndarray | None = None
    v_samples: np.ndarray | None = None
    u_samples: np.ndarray | None = None
    V_command_samples: np.ndarray | None = None
    V_samples: np.ndarray | None = None
    V_applied_samples: np.ndarray | None = None
    saturated_samples: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        for name, value in list(self.__dict__.items()):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """Last output time, s."""
        return float(self.t[-1]) if self.t.size else 0.0

    def summary(self) -> RunSummary:
        """Per-joint figures of merit (see :class:`RunSummary`).

        Extremes are taken over the output points: for a digital run with
        ``output="samples"`` they miss what happens between samples; use
        ``output="dense"`` for the inter-sample behaviour.
        """
        n = self.n_joints
        if self.t.size == 0:
            z = np.zeros(n)
            return RunSummary(z, z, z, z, z)
        err = np.abs(self.error)
        if self.kind == "digital" and self.saturated_samples is not None and len(self.saturated_samples):
            frac = np.mean(self.saturated_samples, axis=0)
        else:
            frac = np.mean(self.saturated, axis=0)
        return RunSummary(
            max_abs_error_rad=err.max(axis=0),
            rms_error_rad=np.sqrt(np.mean(self.error**2, axis=0)),
            max_abs_voltage_V=np.abs(self.V).max(axis=0),
            saturated_fraction=np.asarray(frac, dtype=float),
            max_abs_load_torque_Nm=np.abs(self.tau_l).max(axis=0),
        )

    def csv_columns(self) -> list[str]:
        """Column names of :meth:`to_csv`: ``t_s`` then ``q1_rad ... saturated<n>``."""
        cols = ["t_s"]
        for _, prefix, unit in CSV_QUANTITIES:
            cols += [f"{prefix}{j + 1}{unit}" for j in range(self.n_joints)]
        return cols

    def to_csv(self, path) -> Path:
        """Write the output-grid histories to ``path`` (atomically).

        Columns: ``t_s``, then for each quantity the ``n`` joints: ``q<j>_rad``,
        ``qd<j>_rad_s``, ``q_d<j>_rad``, ``error<j>_rad``, ``V<j>_V``, ``u<j>_Nm``,
        ``tau_l<j>_Nm``, ``saturated<j>`` (0/1), ``j = 1..n``. The file is written
        to a temporary file in the same folder and moved into place with
        :func:`os.replace`, so a reader never sees a partial file.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        path = Path(path)
        if path.parent and not path.parent.exists():
            raise ValueError(f"folder of the CSV file does not exist: {path.parent}")
        blocks = [self.t[:, None]]
        for attr, _, _ in CSV_QUANTITIES:
            a = getattr(self, attr)
            blocks.append(a.astype(float))
        data = np.hstack(blocks)
        fmt = ["%.17g"] * (1 + (len(CSV_QUANTITIES) - 1) * self.n_joints) + ["%d"] * self.n_joints
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
        try:
            with os.fdopen(fd, "w", newline="") as fh:
                np.savetxt(fh, data, delimiter=",", header=",".join(self.csv_columns()), comments="", fmt=fmt)
            mask = os.umask(0o022)
            os.umask(mask)
            os.chmod(tmp, 0o666 & ~mask)  # mkstemp creates 0600; give the file the umask's permissions
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        return path


class SimulationDiverged(RuntimeError):
    """The simulated state blew up (NaN/inf or beyond the bounds) or the integrator failed.

    Attributes
    ----------
    time : float
        Time at which the divergence was detected, s.
    joint : int or None
        1-based joint number involved (None when not joint specific).
    reason : str
        What was detected.
    partial_result : SimulationResult or None
        The result up to the last output point before the divergence.
    """

    def __init__(self, message: str, *, time: float, joint: int | None, reason: str,
                 partial_result: SimulationResult | None = None):
        super().__init__(message)
        self.time = float(time)
        self.joint = joint
        self.reason = reason
        self.partial_result = partial_result

    def __reduce__(self):
        # pickled by its arguments (a forked worker sends it back so): the default calls
        # __init__ with the message alone, without the keyword-only ones
        return _rebuild_diverged, (str(self), self.time, self.joint, self.reason, self.partial_result)


def _rebuild_diverged(message, time, joint, reason, partial_result) -> SimulationDiverged:
    """A pickled :class:`SimulationDiverged` again."""
    return SimulationDiverged(message, time=time, joint=joint, reason=reason, partial_result=partial_result)


def alternating_component(V_samples) -> np.ndarray:
    """Amplitude of the sample-to-sample alternating (z = -1) part of a sampled signal, per joint.

    ``max_k |V[k+1] - 2 V[k] + V[k-1]| / 4``: exactly ``a`` for ``a (-1)^k``, and
    ``O(Ts^2 |V''|)`` for a smooth signal. Shape (K, n) in, (n,) out.
    """
    V = np.asarray(V_samples, dtype=float)
    if V.shape[0] < 3:
        return np.zeros(V.shape[1])
    return np.max(np.abs(V[2:] - 2 * V[1:-1] + V[:-2]), axis=0) / 4.0
