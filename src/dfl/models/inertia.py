"""The physical-validity check of one link's inertial data (numpy only, so that the study schema can use it
without importing pinocchio)."""

from __future__ import annotations

import numpy as np

__all__ = ["check_inertia_tensor"]


def check_inertia_tensor(name: str, mass, com, inertia) -> tuple[float, np.ndarray, np.ndarray]:
    """Validate one link's mass, centre of mass and inertia tensor.

    A physical rigid body has ``mass >= 0`` and a symmetric positive
    semi-definite inertia tensor. The triangle inequality between principal
    moments is *not* enforced: idealised rotors such as the PUMA 560 link 1 of
    the standard data set (``I = [0, 0.35, 0]``, mass 0) violate it on purpose.

    Returns
    -------
    mass : float, com : ndarray (3,), tensor : ndarray (3, 3)

    Raises
    ------
    ValueError
        Naming the link and the offending quantity.
    """
    try:
        m = float(mass)
    except (TypeError, ValueError):
        raise ValueError(f"{name}.mass must be a number (kg), got {mass!r}") from None
    if not np.isfinite(m) or m < 0:
        raise ValueError(f"{name}.mass must be a finite number >= 0 kg, got {m}")
    c = np.asarray(com, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"{name}.com must be 3 finite numbers (m), got {np.asarray(com).tolist()}")
    I = np.asarray(inertia, dtype=float)
    if I.shape == (3,):
        I = np.diag(I)
    if I.shape != (3, 3) or not np.all(np.isfinite(I)):
        raise ValueError(f"{name}.inertia must be 3 principal moments or a 3x3 tensor of finite "
                         f"numbers (kg*m^2), got {np.asarray(inertia).tolist()}")
    scale = max(1.0, float(np.max(np.abs(I))))
    if not np.allclose(I, I.T, rtol=0.0, atol=1e-12 * scale):
        raise ValueError(f"{name}.inertia must be symmetric, got {I.tolist()}")
    eig = np.linalg.eigvalsh(0.5 * (I + I.T))
    if eig[0] < -1e-12 * scale:
        raise ValueError(f"{name}.inertia must be positive semi-definite (a physical inertia tensor); "
                         f"its smallest principal moment is {eig[0]:g} kg*m^2")
    return m, c, 0.5 * (I + I.T)
