"""The Recursive Newton-Euler Algorithm (RNEA): inverse dynamics, bias and gravity torques.

:func:`_rnea_core` runs in body frames with classical accelerations, the base
accelerating at ``-gravity``; ``use_qd`` / ``use_qdd`` switch the velocity and
acceleration terms off for the bias and gravity kernels. Workspace columns: see
:mod:`~dfl.models.rigid_body.workspace`.
"""

from __future__ import annotations

from ..._numba_cache import njit_borrowed
from .workspace import _W_ACC, _W_F, _W_N, _W_OM, _W_OMD, _force_to_parent

__all__: list[str] = []


@njit_borrowed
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

