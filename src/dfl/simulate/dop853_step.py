"""One step of the Dormand-Prince 8(5,3) pair in numba, plain or exponential, with its error estimate.

Dormand & Prince's explicit Runge-Kutta 8(5,3) ("DOP853", Hairer, Norsett & Wanner,
*Solving ODEs I*, §II.10) with the coefficients (:mod:`dfl.simulate._dop853_tableau`) and
the error estimator (combined 5th/3rd order) of ``scipy.integrate.solve_ivp(method="DOP853")``;
``rtol`` and ``atol`` act per state component as in scipy. :func:`_dop853_step` takes one
step; the step-size control, the dense output and the integration over an interval are in
:mod:`dfl.simulate.dop853_advance`.

Optionally (``IF.enabled``, the digital loop's default "exponential" integrator) the same
pair is applied after taking the motors' linear velocity damping out exactly (Lawson-type
exponential Runge-Kutta, see :func:`_dop853_step`): :func:`_damping_modes` diagonalises the
damping, :func:`_phis` / :func:`_phi_table` give the phi functions at the nodes, and
:func:`_if_state` / :func:`_if_stage` map between the RK variables and the true state. The
error estimate is mapped back to ``(q, qd)``, so the tolerances keep their meaning.

``dyn`` a :class:`~dfl.simulate.bundles.Dynamics`, ``it`` an
:class:`~dfl.simulate.bundles.Integrator`, ``IF`` None or an
:class:`~dfl.simulate.bundles.ExponentialIntegrator` (see :mod:`dfl.simulate.kernels`).
One of the simulation kernels' modules: use it through :mod:`dfl.simulate.kernels`, whose
import drops this module's numba cache when a file it inlines changed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .._numba_cache import configure as _configure_numba_cache
from .._numba_cache import njit_allocating, njit_borrowed
from ._dop853_tableau import _A, _B, _C, _E3, _E5, _NST
from .bundles import (
    WORK_ERROR_3,
    WORK_ERROR_5,
    WORK_F_NEW,
    WORK_STAGE_INPUT,
    WORK_STAGE_STATE,
    WORK_V_NEW,
    WORK_V_START,
    WORK_X_NEW,
)
from .plant_rhs import _rhs

_configure_numba_cache()   # before the @njit(cache=True) decorators below (compiled.py ran it too)

__all__: list[str] = []


@njit_borrowed
def _phis(lam, tau):
    """``(exp(x), (exp(x) - 1)/lam, (exp(x) - 1 - x)/lam^2)`` with ``x = lam tau``.

    Series for ``|x| < 1e-3`` (relative error < 1e-13); otherwise direct formulas, whose
    cancellation error (about ``1e-16 / x^2`` relative in the third) stays below 1e-10
    relative and only multiplies a small correction.
    """
    x = lam * tau
    if abs(x) < 1e-3:
        return (1.0 + x * (1.0 + x * (0.5 + x / 6.0)),
                tau * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0))),
                tau * tau * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x / 120.0))))
    em1 = math.expm1(x)
    # expm1(x) + 1 is exp(x) to 3e-16 relative for x > -1, but loses digits as exp(x) -> 0
    # (all of them from x < -37 on, where it is exactly 0)
    e = em1 + 1.0 if x > -1.0 else math.exp(x)
    return e, em1 / lam, (em1 - x) / (lam * lam)


@numba.njit(cache=True, inline="always")
def _phi_row(lam, tau, tb):
    """``tb (4, n) <- (exp(lam tau), psi1, psi2, exp(-lam tau))``: one node's row of the phi table."""
    for i in range(lam.shape[0]):
        e, p1, p2 = _phis(lam[i], tau)
        tb[0, i] = e
        tb[1, i] = p1
        tb[2, i] = p2
        tb[3, i] = 1.0 / e


@njit_borrowed
def _phi_table(lam, h, tab):
    """``tab[s] = (exp(lam tau), psi1, psi2, exp(-lam tau))`` at the 12 stage nodes ``tau = c_s h``
    and (``s = 12``) at ``tau = h``; shape (13, 4, n)."""
    for s in range(_NST + 1):
        _phi_row(lam, h if s == _NST else _C[s] * h, tab[s])


@numba.njit(cache=True, inline="always")
def _if_state(v, cz, tb, Tm, y):
    """True state ``y = (q, qd)`` from the RK variables ``v = (v_q, v_z)`` at a node.

    Exact flow of the frozen affine part: ``z = e v_z + psi1 c_z``,
    ``q = v_q + Tm (psi1 v_z + psi2 c_z)``, ``qd = Tm z`` (``c_z = cz[:n]``, ``tb`` the node's
    row of the phi table). Leaves ``z`` in ``cz[3n:4n]``.
    """
    n = Tm.shape[0]
    for i in range(n):
        cz[n + i] = tb[1, i] * v[n + i] + tb[2, i] * cz[i]
        cz[3 * n + i] = tb[0, i] * v[n + i] + tb[1, i] * cz[i]
    for i in range(n):
        a = 0.0
        b = 0.0
        for j in range(n):
            a += Tm[i, j] * cz[n + j]
            b += Tm[i, j] * cz[3 * n + j]
        y[i] = v[i] + a
        y[n + i] = b


@numba.njit(cache=True, inline="always")
def _if_stage(f, cz, lam, tb, Tm, Ti, out):
    """RK stage value ``G = exp(-L tau) R`` from the true derivative ``f`` at the node.

    ``R_z = Tinv qdd - lam z - c_z`` (``z`` in ``cz[3n:4n]``); ``G_z = exp(-lam tau) R_z``,
    ``G_q = Tm (-psi1 exp(-lam tau)) R_z``. ``out`` may alias ``f``.
    """
    n = lam.shape[0]
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += Ti[i, j] * f[n + j]
        r = a - lam[i] * cz[3 * n + i] - cz[i]
        cz[n + i] = tb[3, i] * r
        cz[2 * n + i] = -tb[1, i] * tb[3, i] * r
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += Tm[i, j] * cz[2 * n + j]
        out[i] = a
        out[n + i] = cz[n + i]


@numba.njit(cache=True, inline="always")
def _stage_input(a_row, rows, K, v, h, y):
    """``y = v + h sum_(j < rows) a_row[j] K[j]``, a stage's input state (zero coefficients
    skipped; the loop over the state innermost, vectorised)."""
    n2 = v.shape[0]
    for i in range(n2):
        y[i] = 0.0
    for j in range(rows):
        a = a_row[j]
        if a != 0.0:
            for i in range(n2):
                y[i] += a * K[j, i]
    for i in range(n2):
        y[i] = v[i] + h * y[i]


@njit_borrowed
def _dop853_step(t, h, dyn, law, IF, it):
    """One DOP853 step of size h from ``(t, x)`` with derivative ``f = f(t, x)`` (``it.x``, ``it.f``).

    ``it`` an :class:`Integrator`; the new state goes to its row ``WORK_X_NEW``, its
    derivative to ``WORK_F_NEW``. Without integrating factor (``IF`` None or not
    ``IF.enabled``) this is scipy's DOP853 step (``G = f``).

    With it, the step is an exponential (Lawson-type, affine) Runge-Kutta step built on
    the DOP853 tableau: write ``f(y) = L y + c + R(y)`` with the linear velocity damping
    ``L = [[0, I], [0, B]]``, ``B = -D(q_ref)^-1 Dm = Tm diag(lam) Tm^-1`` (frozen, see
    :func:`_damping_modes`) and ``c = f(x) - L x`` (frozen for the step, so ``R(x) = 0``).
    The affine part is integrated exactly (``exp``/phi functions in the modal
    coordinates ``z = Tm^-1 qd``); the RK pair integrates the transformed remainder
    ``v' = exp(-L tau) R(y)``, with every stage evaluated at the true state. For any
    frozen ``L`` the order of DOP853 is kept; the remainder (Coriolis, gravity and
    ``D(q)`` changes) is small and slow, so steps are longer. The new state and the
    error estimate are mapped back to ``(q, qd)``: rtol/atol keep their meaning.

    ``IF`` an :class:`ExponentialIntegrator`: ``phi_table`` (13, 4, n) the phi functions at
    the nodes for the step ``phi_key[0]`` (valid if ``phi_key[1] == 1``; rebuilt when h
    changes). ``dyn.scratch.exponential_work`` (4n,) holds ``c_z`` and scratch. Returns the
    scaled error norm (inf if the new state is not finite) and whether D(q) stayed
    positive definite.
    """
    x = it.x
    f = it.f
    K = it.stages
    rtol = it.rtol
    atol = it.atol
    n2 = x.shape[0]
    n = n2 // 2
    W = it.work
    ytmp = W[WORK_STAGE_INPUT]
    xnew = W[WORK_X_NEW]
    fnew = W[WORK_F_NEW]
    ex = W[WORK_ERROR_5]
    ys = W[WORK_STAGE_STATE]
    xv = W[WORK_V_START]
    xnv = W[WORK_V_NEW]
    cz = dyn.scratch.exponential_work
    er = W[WORK_ERROR_3]
    ok = True
    if IF is not None and IF.enabled:
        lam = IF.lam
        Ti = IF.modes_inverse
        tab = IF.phi_table
        key = IF.phi_key
        if key[1] != 1.0 or key[0] != h:
            _phi_table(lam, h, tab)
            key[0] = h
            key[1] = 1.0
        # RK variables at the start: (q, z), z = Tinv qd; c_z = Tinv qdd - lam z; K[0] = 0
        for i in range(n):
            xv[i] = x[i]
            a = 0.0
            b = 0.0
            for j in range(n):
                a += Ti[i, j] * x[n + j]
                b += Ti[i, j] * f[n + j]
            xv[n + i] = a
            cz[i] = b - lam[i] * a
        for i in range(n2):
            K[0, i] = 0.0
    else:
        for i in range(n2):
            xv[i] = x[i]
            K[0, i] = f[i]
    for s in range(1, _NST):
        tau = _C[s] * h
        _stage_input(_A[s], s, K, xv, h, ytmp)
        if IF is not None and IF.enabled:
            _if_state(ytmp, cz, IF.phi_table[s], IF.modes, ys)
            if not _rhs(t + tau, ys, dyn, law, K[s]):
                ok = False
            _if_stage(K[s], cz, IF.lam, IF.phi_table[s], IF.modes, IF.modes_inverse, K[s])
        else:
            if not _rhs(t + tau, ytmp, dyn, law, K[s]):
                ok = False
    _stage_input(_B, _NST, K, xv, h, xnv)   # the new point: the weights b in place of a row of A
    if IF is not None and IF.enabled:
        _if_state(xnv, cz, IF.phi_table[_NST], IF.modes, xnew)
    else:
        for i in range(n2):
            xnew[i] = xnv[i]
    finite = True
    for i in range(n2):
        if not np.isfinite(xnew[i]):
            finite = False
    it.counters[0] += _NST
    if not finite:
        return np.inf, ok
    if not _rhs(t + h, xnew, dyn, law, fnew):
        ok = False
    # error estimates (E3[12] = E5[12] = 0: the stage at the new point is not needed)
    for i in range(n2):
        xv[i] = 0.0
        xnv[i] = 0.0
    for j in range(_NST):
        c5 = _E5[j]
        c3 = _E3[j]
        if c5 != 0.0 or c3 != 0.0:
            for i in range(n2):
                xv[i] += c5 * K[j, i]
                xnv[i] += c3 * K[j, i]
    if IF is not None and IF.enabled:
        # the error is linear in v: map it with the linear part exp(L h) only
        Tm = IF.modes
        tb = IF.phi_table[_NST]
        for i in range(n):
            e = tb[0, i]
            p1 = tb[1, i]
            ys[i] = p1 * xv[n + i]
            ys[n + i] = e * xv[n + i]
            ytmp[i] = p1 * xnv[n + i]
            ytmp[n + i] = e * xnv[n + i]
        for i in range(n):
            a5 = 0.0
            b5 = 0.0
            a3 = 0.0
            b3 = 0.0
            for j in range(n):
                a5 += Tm[i, j] * ys[j]
                b5 += Tm[i, j] * ys[n + j]
                a3 += Tm[i, j] * ytmp[j]
                b3 += Tm[i, j] * ytmp[n + j]
            ex[i] = xv[i] + a5
            ex[n + i] = b5
            er[i] = xnv[i] + a3
            er[n + i] = b3
        for i in range(n2):
            xv[i] = ex[i]
            xnv[i] = er[i]
    err5 = 0.0
    err3 = 0.0
    for i in range(n2):
        sc = atol + max(abs(x[i]), abs(xnew[i])) * rtol
        e5 = xv[i] / sc
        e3 = xnv[i] / sc
        err5 += e5 * e5
        err3 += e3 * e3
    if not (np.isfinite(err5) and np.isfinite(err3)):
        return np.inf, ok
    if err5 == 0.0 and err3 == 0.0:
        return 0.0, ok
    denom = err5 + 0.01 * err3
    return abs(h) * err5 / np.sqrt(denom * n2), ok


@njit_allocating
def _damping_modes(Lc, Dm, IF):
    """Modal decomposition of the velocity damping ``B = -D^-1 Dm`` into ``IF.lam``, ``IF.modes``
    (``Tm``) and ``IF.modes_inverse`` (``Tinv``) of an :class:`ExponentialIntegrator`.

    ``IF.q_ref`` is not touched, the phi table is invalidated (``phi_key[1] = 0``).
    ``Lc``: lower Cholesky factor of ``D`` (lower triangle, as left by :func:`_plant_factor`
    in ``Scratch.inertia``). With ``A = L^-1 diag(sqrt(Dm))`` and ``A A^T = Y diag(mu) Y^T``:
    ``B = -Tm diag(mu) Tm^-1``, ``Tm = L^-T Y``, ``Tm^-1 = Y^T L^T``, ``lam = -mu <= 0``.
    """
    n = Dm.shape[0]
    work = np.empty((n, n))
    lam = IF.lam
    Tm = IF.modes
    Ti = IF.modes_inverse
    # work <- L^-1 diag(sqrt(Dm)), column by column (forward substitution)
    for c in range(n):
        for i in range(n):
            s = np.sqrt(Dm[c]) if i == c else 0.0
            for k in range(i):
                s -= Lc[i, k] * work[k, c]
            work[i, c] = s / Lc[i, i]
    Cm = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(n):
                s += work[i, k] * work[j, k]
            Cm[i, j] = s
    IF.phi_key[1] = 0.0
    mu, Y = np.linalg.eigh(Cm)
    for i in range(n):
        lam[i] = -mu[i] if mu[i] > 0.0 else 0.0
    # Tm = L^-T Y (back substitution with L^T), Tinv = Y^T L^T
    for c in range(n):
        for i in range(n - 1, -1, -1):
            s = Y[i, c]
            for k in range(i + 1, n):
                s -= Lc[k, i] * Tm[k, c]
            Tm[i, c] = s / Lc[i, i]
    for i in range(n):
        for j in range(n):
            s = 0.0
            for k in range(j + 1):
                s += Y[k, i] * Lc[j, k]
            Ti[i, j] = s
