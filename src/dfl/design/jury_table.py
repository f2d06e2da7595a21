"""The Jury stability test of a real polynomial in z (all roots strictly inside the unit circle?).

:func:`jury` builds the table in the form of Ogata, *Discrete-Time Control
Systems* (2nd ed., §4-3), for ``P(z) = a0 z^n + a1 z^(n-1) + ... + an`` with
``a0 > 0``:

    row 1 : an      a(n-1) ... a0
    row 2 : a0      a1     ... an
    row 3 : b(n-1)  ...        b0      b_k = an a(k+1) - a(n-1-k) a0
    row 4 : b0      ...        b(n-1)
    ...                               (down to the 3-element row q2 q1 q0)

and the roots are all strictly inside the unit circle iff

    |an| < a0,  P(1) > 0,  (-1)^n P(-1) > 0,  |b(n-1)| > |b0|, ..., |q2| > |q0|.

Every inequality must hold by more than ``safety`` (default 1000) times the
rounding error its two sides may carry: ``eps max|a_i|`` for ``|an| < a0``,
``eps sum|a_i|`` for ``P(+-1)``, and for the table a running first-order error
estimate carried down the rows (``err_next = 2 max|row| err + eps max|products|``;
checked against exact rational arithmetic, it matches the observed error to
within a factor 1.1 for well-separated roots). That estimate is a worst case and
only a fast screen: for clustered roots it can exceed the actual error by many
orders of magnitude (a six-fold root at 0.75: bound 8e-13, actual error 2e-20,
margin 2.9e-11). When any inequality falls within the screen's band, every
condition is decided again exactly (``_jury_exact_margins``): the table and
``P(+-1)`` are recomputed in integer arithmetic from the exact values of the
float coefficients (no rounding in the table itself), and each margin's error is
its first-order sensitivity to the rounding of the coefficients,
``eps sum_j |d margin / d a_j| |a_j|``, with the derivatives carried exactly
through the bilinear level recursion (``eps max|a_i|`` and ``eps sum|a_i|`` as
above for the first three conditions). The same ``safety`` multiple applies; the
table shown stays the float one. An inequality that holds only within rounding counts as
an equality, i.e. as a failure. Equality
is the singular case (a zero leading element in the next row): roots on the
unit circle or pairs symmetric about it (``r`` and ``1/r``) -- never
asymptotically stable, so the verdict stays honest.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from math import gcd

import numpy as np

__all__ = ["JuryResult", "jury", "JURY_SAFETY"]

#: Multiple of the estimated rounding error within which a Jury inequality
#: counts as an equality (see module docstring).
JURY_SAFETY = 1000.0


@dataclass(frozen=True, eq=False)
class JuryResult:
    """Jury stability table and verdict.

    Attributes
    ----------
    poly : ndarray, shape (n+1,)
        The polynomial tested, highest power first, sign-normalized to a0 > 0.
    table : tuple of ndarray
        The rows as Ogata prints them (row 1 = ``[an ... a0]``, row 2 =
        ``[a0 ... an]``, row 3 = ``[b(n-1) ... b0]``, ...), ``2n - 3`` rows
        for n >= 2 (one row for n <= 2).
    conditions : tuple of (str, bool)
        Each necessary-and-sufficient condition in words with its outcome.
    stable : bool
        True iff every condition holds strictly (all roots inside |z| < 1).
    singular : bool
        True when some condition holds with equality (within rounding, see
        ``safety``): roots on the unit circle or symmetric about it.
    notes : tuple of str
        Explanations of singular cases.
    """

    poly: np.ndarray
    table: tuple
    conditions: tuple
    stable: bool
    singular: bool
    notes: tuple

    def format(self, digits: int = 6) -> str:
        """The table and the conditions as plain text."""
        lines = []
        width = digits + 8
        for i, row in enumerate(self.table, start=1):
            lines.append(f"  row {i:2d}: " + " ".join(f"{v:>{width}.{digits}g}" for v in row))
        for text, ok in self.conditions:
            lines.append(f"  [{'pass' if ok else 'FAIL'}] {text}")
        for note in self.notes:
            lines.append(f"  note: {note}")
        lines.append("  verdict: " + ("all roots inside the unit circle" if self.stable
                                      else "NOT all roots strictly inside the unit circle"))
        return "\n".join(lines)


def _level_name(level: int) -> str:
    letters = "bcdefghijklmnop"
    return letters[level] if level < len(letters) else f"r{level}"


def _power_of_two_rescaled(x: np.ndarray) -> tuple[np.ndarray, int]:
    """``(x 2^e, e)``: ``max|x|`` brought into [0.5, 1) by an exact power of two when it lies
    outside [2^-400, 2^400] (``e = 0`` inside, and for ``x = 0``). The Jury conditions are
    invariant to scaling a row; the first level's products of such rows stay normal floats."""
    big = float(np.max(np.abs(x)))
    e = -int(np.frexp(big)[1]) if big > 2.0**400 or big < 2.0**-400 else 0
    return np.ldexp(x, e), e


def jury(poly, safety: float = JURY_SAFETY) -> JuryResult:
    """Jury stability test of a real polynomial (Ogata's table).

    Parameters
    ----------
    poly : array_like, shape (n+1,)
        Real coefficients, highest power of z first; n >= 1, leading
        coefficient nonzero (a negative one is flipped: same roots).
    safety : float
        An inequality must hold by more than ``safety`` times its estimated
        rounding error (1 <= safety <= 1e8; default 1000).

    Returns
    -------
    JuryResult
        ``stable`` is True iff all roots satisfy ``|z| < 1``, decided beyond
        rounding: a float screen with a worst-case error estimate, and, when it
        is inconclusive for any condition, exact margins of the given float
        coefficients against ``safety`` times their first-order sensitivity to
        the coefficients' rounding (see the module docstring).
    """
    try:
        a = np.array(poly, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"poly must be a 1-D array of real coefficients, got {poly!r}") from None
    if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)):
        raise ValueError(f"poly must be a 1-D array of >= 2 finite real coefficients (degree >= 1), got {poly!r}")
    if a[0] == 0:
        raise ValueError("poly[0] (the leading coefficient) must be nonzero")
    if isinstance(safety, bool) or not isinstance(safety, (int, float)) or not (1.0 <= safety <= 1e8):
        raise ValueError(f"safety must be a number in [1, 1e8], got {safety!r}")
    if a[0] < 0:
        a = -a
    n = a.size - 1
    eps = np.finfo(float).eps
    scale = float(np.sum(np.abs(a)))
    # Each strict condition is recorded as (text, note, margin, err): it holds iff
    # margin > safety * err, and holds with equality (singular) iff |margin| <= safety * err.
    checks: list[tuple[str, str, float, float]] = []

    # condition 1: |an| < a0
    checks.append((f"|a{n}| < a0: |{a[n]:.6g}| < {a[0]:.6g}",
                   f"singular table: |a{n}| < a0 holds with equality (roots on or symmetric about the unit circle)",
                   float(a[0] - abs(a[n])), eps * float(np.max(np.abs(a)))))
    # condition 2, 3: P(1) > 0, (-1)^n P(-1) > 0
    p1 = float(np.polyval(a, 1.0))
    pm1 = float(np.polyval(a, -1.0))
    sgn = (-1.0) ** n
    rel = "> 0 (n even)" if n % 2 == 0 else "< 0 (n odd)"
    checks.append((f"P(1) > 0: P(1) = {p1:.6g}", "P(1) = 0: root at z = 1", p1, eps * scale))
    checks.append((f"P(-1) {rel}: P(-1) = {pm1:.6g}", "P(-1) = 0: root at z = -1", sgn * pm1, eps * scale))

    # Table. Level sequence s_0..s_m starts as a_0..a_n; the next level is
    # t_k = s_m s_(k+1) - s_(m-1-k) s_0 (k = 0..m-1), Ogata's b_k, c_k, ...
    # Ogata prints each level as [s_m ... s_0] followed by [s_0 ... s_m].
    s = a.copy()
    m = n
    level = 0
    table: list[np.ndarray] = [s[::-1].copy()]
    if n > 2:
        table.append(s.copy())
    s, _ = _power_of_two_rescaled(s)
    # Running first-order estimate of the rounding error carried by the entries
    # of s (the coefficients themselves carry eps max|a|). The rows of a table
    # with roots on the circle collapse towards this noise, so each level's
    # equality test compares against it, not against the (collapsed) row.
    noise: float = eps * float(np.max(np.abs(s)))
    while m > 2:
        k = np.arange(m)
        left, right = s[m] * s[k + 1], s[m - 1 - k] * s[0]
        t = left - right
        ref = float(np.max(np.abs(left) + np.abs(right)))
        noise = 2.0 * float(np.max(np.abs(s))) * noise + eps * ref
        name = _level_name(level)
        text = f"|{name}{m - 1}| > |{name}0|"
        checks.append((f"{text}: |{t[m - 1]:.6g}| > |{t[0]:.6g}|",
                       f"singular table: {text} holds with equality (roots on or symmetric about the unit circle)",
                       float(abs(t[m - 1]) - abs(t[0])), noise))
        # The entries square at every level: keep them in the float range
        s, e = _power_of_two_rescaled(t)
        noise = float(np.ldexp(noise, e))
        m -= 1
        level += 1
        table.append(s[::-1].copy())
        if m > 2:
            table.append(s.copy())

    margins = [c[2] for c in checks]
    errs = [c[3] for c in checks]
    oks = [mg > safety * er for mg, er in zip(margins, errs)]
    eqs = [abs(mg) <= safety * er for mg, er in zip(margins, errs)]
    if any(eqs):
        # The float screen is inconclusive: its running error estimate is a worst case
        # that can exceed the actual error by many orders of magnitude (clustered
        # roots). Decide every condition again with its exact margin and a first-order
        # estimate of its sensitivity to the rounding of the coefficients.
        ex_margins, ex_errs = _jury_exact_margins(a)
        fs = Fraction(float(safety))
        oks = [mg > fs * er for mg, er in zip(ex_margins, ex_errs)]
        eqs = [abs(mg) <= fs * er for mg, er in zip(ex_margins, ex_errs)]
    conds: list[tuple[str, bool]] = [(c[0], bool(ok)) for c, ok in zip(checks, oks)]
    notes: list[str] = [c[1] for c, eq in zip(checks, eqs) if eq]
    singular = any(eqs)
    stable = all(ok for _, ok in conds)
    for row in table:
        row.setflags(write=False)
    a.setflags(write=False)
    return JuryResult(poly=a, table=tuple(table), conditions=tuple(conds), stable=bool(stable),
                      singular=bool(singular), notes=tuple(dict.fromkeys(notes)))


def _jury_exact_margins(a: np.ndarray) -> tuple[list[Fraction], list[Fraction]]:
    """Exact margins of the Jury conditions of the float coefficients ``a`` (a0 > 0) and
    their first-order rounding errors, in the order of :func:`jury`'s conditions.

    The coefficients are the exact values of the floats, scaled by one power of two
    to integers; the table is then computed in integers, without rounding, each
    level divided by the gcd of its entries (an exact positive constant: the
    conditions are invariant to scaling a level, and it keeps the integers from
    doubling in length at every level). The error of a table margin
    ``|t_(m-1)| - |t_0|`` is ``eps sum_j |d margin / d a_j| |a_j|`` (the first-order
    effect of a relative rounding eps on every coefficient), with the derivatives
    carried forward (in floats, relative to the level's magnitude) through the
    bilinear recursion
    ``dt_k = ds_m s_(k+1) + s_m ds_(k+1) - ds_(m-1-k) s_0 - s_(m-1-k) ds_0``;
    ``|x|`` at ``x = 0`` contributes ``|dx|``. ``|an| < a0`` keeps its error
    ``eps max|a_i|``, ``P(+-1)`` theirs ``eps sum|a_i|`` (exact for these linear forms).
    Each table margin and error is returned relative to ``2^F``, ``F`` the bit length
    of the level's largest entry.
    """
    eps = float(np.finfo(float).eps)
    feps = Fraction(eps)
    n = a.size - 1
    fr = [Fraction(float(v)) for v in a]
    den = max(f.denominator for f in fr)  # a power of two
    A = [int(f * den) for f in fr]  # exact integers, a positive multiple of a
    absA = [abs(v) for v in A]
    margins: list[Fraction] = [Fraction(A[0] - abs(A[n]))]
    errs: list[Fraction] = [feps * max(absA)]
    p1 = sum(A)
    pm1 = sum(v if (n - j) % 2 == 0 else -v for j, v in enumerate(A))
    margins += [Fraction(p1), Fraction((-1) ** n * pm1)]
    errs += [feps * sum(absA)] * 2
    s = list(A)
    F = max(v.bit_length() for v in absA)
    # d[i][j] = |a_j| d s_i / d a_j / 2^F (floats of moderate size)
    d = np.diag([float(Fraction(v, 1 << F)) for v in absA]).tolist()
    m = n
    while m > 2:
        t = [s[m] * s[k + 1] - s[m - 1 - k] * s[0] for k in range(m)]
        sf = [float(Fraction(v, 1 << F)) for v in s]  # |sf| <= 1
        dt = [[d[m][j] * sf[k + 1] + sf[m] * d[k + 1][j] - d[m - 1 - k][j] * sf[0] - sf[m - 1 - k] * d[0][j]
               for j in range(n + 1)] for k in range(m)]  # derivatives of t / 2^(2F)
        if not any(t):  # the level vanishes: this and every later condition is an equality
            margins += [Fraction(0)] * (m - 2)
            errs += [Fraction(0)] * (m - 2)
            break
        g = 0
        for v in t:
            g = gcd(g, v)
        t = [v // g for v in t]
        F2 = max(abs(v).bit_length() for v in t)
        # derivatives of t / g / 2^F2 = dt * 2^(2F - F2) / g
        try:
            c = float(Fraction(2) ** (2 * F - F2) / g)
        except OverflowError:
            c = float("inf")
        with np.errstate(over="ignore", invalid="ignore"):
            dt = [[v * c for v in row] for row in dt]
        hi, lo = t[m - 1], t[0]
        sens = 0.0
        for j in range(n + 1):
            if hi == 0 or lo == 0:
                sens += abs(dt[m - 1][j]) + abs(dt[0][j])
            else:
                sens += abs((1 if hi > 0 else -1) * dt[m - 1][j] - (1 if lo > 0 else -1) * dt[0][j])
        margins.append(Fraction(abs(hi) - abs(lo), 1 << F2))
        errs.append(Fraction(eps * sens) if np.isfinite(sens) else Fraction(1 << 1100))
        s, d, F = t, dt, F2
        m -= 1
    return margins, errs

