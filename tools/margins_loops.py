"""Margins of the 636 loops of the mutation-testing check of ``dfl.design.margins``.

Usage::

    python tools/margins_loops.py save FILE.npy          # the margins of this tree's src
    python tools/margins_loops.py compare FILE.npy       # this tree against a saved run
    python tools/margins_loops.py reference OLD NEW      # both against a long-double reference
    python tools/margins_loops.py reference OLD NEW --model   # ... of the polynomials the margins model

The loops: 336 PD loops (``analyze_loop``'s reduced loop: 4 discretizations, delays 0-3,
Ts 1e-5..0.03 s, 3 gain sets) and 300 random loops (real poles in (-1, 1), degree 1-6).
``reference`` evaluates ``L`` of each loop whose margins differ in long double (x86: 64-bit
mantissa) on theta in [0.25, pi], brackets the crossovers on a grid and bisects them, and
prints the relative error of each differing value in both runs (values whose crossover lies
below 0.25 rad are not matched and show errors near 1), then the median and the maximum of the
matched ones. ``--model`` takes as reference the polynomials the margins model: the float
coefficients without the (exact) Taylor coefficients at 1 that ``_taylor_at_one`` sets to 0 as
rounding (a double integrator multiplied out in floats has poles 1e-8 off ``z = 1``), then
rounded to long double. Where nothing is set to 0 both references are the same polynomial.
"""

from __future__ import annotations

import sys
from fractions import Fraction
from math import comb
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from dfl.design import analyze_loop, discrete_margins, discretize_pd, gains_direct, lqr_gains  # noqa: E402
from dfl.design.margins import _taylor_at_one  # noqa: E402

FIELDS = ("gain_margin", "gain_margin_upper", "gain_margin_lower", "phase_crossover_rad_s",
          "phase_margin_deg", "crossover_rad_s", "delay_margin_s")
LD = np.longdouble


def loops():
    """(key, num, den, Ts) of each loop."""
    gsets = [gains_direct(7.69, 4.98, n_joints=1), lqr_gains(n_joints=1), gains_direct(400.0, 40.0, n_joints=1)]
    for method in ["tustin", "prewarp", "backward", "filtered_tustin"]:
        for d in range(4):
            for Ts in [1e-5, 3e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2]:
                for i, g in enumerate(gsets):
                    a = analyze_loop(discretize_pd(g, Ts, method), 0, d)
                    yield ("pd", method, d, Ts, i), a.reduced_open_loop_num, a.reduced_open_loop_den, a.Ts
    rng = np.random.default_rng(12345)
    for i in range(300):
        nd = int(rng.integers(1, 7))
        nn = int(rng.integers(0, nd + 1))
        den = np.poly(rng.uniform(-1, 1, nd))
        num = rng.normal(size=nn + 1) * 10 ** rng.uniform(-2, 1)
        yield ("rand", i), num, den, 10 ** rng.uniform(-5, -1)


def values() -> np.ndarray:
    out = []
    for _, num, den, Ts in loops():
        m = discrete_margins(num, den, Ts)
        out.append([getattr(m, k) for k in FIELDS])
    return np.array(out)


def compare(a: np.ndarray, b: np.ndarray) -> None:
    keys = [k for k, *_ in loops()]
    same = (np.isnan(a) == np.isnan(b)) & (np.isinf(a) == np.isinf(b)) & (~np.isinf(a) | (a == b))
    fin = np.isfinite(a) & np.isfinite(b)
    rel = np.zeros_like(a)
    rel[fin] = np.abs(a[fin] - b[fin]) / np.maximum(np.abs(a[fin]), 1e-300)
    identical = np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=1)
    print(f"loops {len(a)}, identical {int(identical.sum())}, nan/inf pattern differs in {int((~same).sum())}, "
          f"max relative difference {rel.max():.2e}")
    for i in np.argsort(-rel.max(axis=1))[:5]:
        if rel[i].max() > 0:
            print(" ", keys[i], FIELDS[int(np.argmax(rel[i]))], f"{rel[i].max():.2e}")


def _L(num, den, th):
    th = np.asarray(th, dtype=LD)
    z = (np.cos(th) + 1j * np.sin(th)).astype(np.clongdouble)
    return np.polyval(np.asarray(num, LD), z) / np.polyval(np.asarray(den, LD), z)


def _modelled(p) -> np.ndarray:
    """The z coefficients (long double, highest power first) of ``p`` with the exact Taylor coefficients
    at 1 that ``_taylor_at_one`` sets to 0 removed (shifted back exactly in rationals): ``p`` itself
    where nothing is set to 0."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    q = [Fraction(float(x)) for x in p]
    for k in range(len(q), 1, -1):  # exact synthetic divisions by z - 1: q[i] is the coefficient of w^(n-i)
        for i in range(1, k):
            q[i] += q[i - 1]
    q = [Fraction(0) if z == 0.0 else x for x, z in zip(q, _taylor_at_one(p))][::-1]
    c = [Fraction(0)] * len(q)
    for k, qk in enumerate(q):
        for j in range(k + 1):
            c[j] += qk * comb(k, j) * (-1) ** (k - j)
    # a rational to long double as the sum of two doubles (106 bits, more than the 64 of long double)
    return np.array([LD(float(x)) + LD(float(x - Fraction(float(x)))) for x in c[::-1]], dtype=LD)


def _roots_of(f, lo: float, hi: float, n: int = 400001):
    th = np.linspace(LD(lo), LD(hi), n, dtype=LD)
    v = f(th)
    i = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
    a, b = th[i], th[i + 1]
    fa = f(a)
    for _ in range(90):
        m = (a + b) / 2
        fm = f(m)
        s = np.sign(fm) == np.sign(fa)
        a, fa, b = np.where(s, m, a), np.where(s, fm, fa), np.where(s, b, m)
    return (a + b) / 2


def reference(a: np.ndarray, b: np.ndarray, model: bool = False) -> None:
    errs: list[tuple[float, float]] = []
    names: list[tuple] = []
    items = list(loops())
    for i in np.flatnonzero(np.any((a != b) & ~(np.isnan(a) & np.isnan(b)), axis=1)):
        key, num, den, Ts = items[i]
        if model:
            num, den = _modelled(num), _modelled(den)
        ph = _roots_of(lambda t: _L(num, den, t).imag, 0.25, np.pi)
        ks = [float(-1 / v.real) for v in _L(num, den, ph) if v.real < 0]
        gc = [(float(t), float((np.degrees(np.angle(_L(num, den, t))) + 360) % 360 - 180))
              for t in _roots_of(lambda t: np.abs(_L(num, den, t)) - 1, 0.25, np.pi)]
        for j, field in enumerate(FIELDS):
            if a[i, j] == b[i, j] or not np.isfinite(a[i, j]):
                continue
            if field.startswith("gain_margin") and ks:
                r = min(ks, key=lambda k: abs(np.log(k / a[i, j])))
            elif field in ("phase_margin_deg", "crossover_rad_s") and gc:
                t, pm = min(gc, key=lambda g: abs(g[0] - a[i, 5] * Ts))
                r = pm if field == "phase_margin_deg" else t / Ts
            else:
                continue
            eo, en = abs(a[i, j] - r) / abs(r), abs(b[i, j] - r) / abs(r)
            errs.append((eo, en))
            names.append((key, field))
            if max(eo, en) > 5e-14:
                print(" ", key, field, f"error old {eo:.2e} new {en:.2e}")
    o, n = np.array(errs).T
    print(f"values compared {o.size}: old median {np.median(o):.2e}, new median {np.median(n):.2e}; "
          f"new closer in {int((n < o).sum())}, farther in {int((n > o).sum())}")
    matched = np.maximum(o, n) < 1e-6  # the rest: crossovers below 0.25 rad, not matched
    worst = int(np.argmax(np.where(matched, n - o, -np.inf)))
    print(f"matched {int(matched.sum())}: old max {o[matched].max():.2e}, new max {n[matched].max():.2e}; "
          f"largest increase {names[worst]} {o[worst]:.2e} -> {n[worst]:.2e}")


def main(argv: list[str]) -> int:
    if argv[:1] == ["save"] and len(argv) == 2:
        np.save(argv[1], values())
    elif argv[:1] == ["compare"] and len(argv) == 2:
        compare(np.load(argv[1]), values())
    elif argv[:1] == ["reference"] and len(argv) in (3, 4) and argv[3:] in ([], ["--model"]):
        reference(np.load(argv[1]), np.load(argv[2]), model=argv[3:] == ["--model"])
    else:
        print(__doc__)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
