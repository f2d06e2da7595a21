"""The Articulated-Body Algorithm (ABA): forward dynamics with joint armature in O(n).

:func:`_aba_core` needs every joint turning about its frame's ``z`` axis (the
z-aligned frames of :meth:`dfl.models.compiled.ChainParameters.kernel_args`) and the
joint rotations in workspace columns ``0:9``; its own columns are laid out below.
"""

from __future__ import annotations

from ..._numba_cache import njit_borrowed
from .workspace import _force_to_parent

__all__: list[str] = []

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


@njit_borrowed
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


@njit_borrowed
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
