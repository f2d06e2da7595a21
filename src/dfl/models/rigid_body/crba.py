"""The Composite-Rigid-Body Algorithm (CRBA): the joint-space inertia matrix ``M(q)``.

:func:`_crba_core` writes the full symmetric ``M`` into a block of columns of an
array (the output, or the workspace for the forward dynamics); for a tree that is
not a serial chain :func:`_zero_unrelated` first zeroes the entries of joint pairs
that are neither ancestor nor descendant of each other.
"""

from __future__ import annotations

from ..._numba_cache import njit_borrowed
from .workspace import _W_H, _W_IC, _W_M, _force_to_parent

__all__: list[str] = []


@njit_borrowed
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


@njit_borrowed
def _is_serial(parent):
    for i in range(parent.shape[0]):
        if parent[i] != i - 1:
            return False
    return True


@njit_borrowed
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

