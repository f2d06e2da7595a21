"""A verdict for every run: converged, bounded, saturating, growing or diverged.

A table of maximum errors does not say whether a loop works: a run that chatters
at the voltage limit, or whose oscillation grows sample by sample, can still end
with a small error at the moment the simulation stops. :func:`classify_run` names
what a run does from its own time series (and, when given, from the drive-loop
analysis's spectral radius at the hold pose); :func:`classify_failure` does the
same for a run that raised :class:`~dfl.simulate.results.SimulationDiverged`.

The verdicts, in order of precedence
------------------------------------
``diverged``
    The simulation stopped (state non-finite or beyond the engine's bounds, or
    the integrator failed), or its results are not finite.
``saturating``
    More than :data:`SATURATED_FRACTION_LIMIT` of the controller samples of
    some joint saturated over the final window (the last second of the run): a
    limit cycle at the voltage limit, or a motion the drive cannot follow.
``growing``
    The oscillation of the applied voltage grows over the final window by at
    least :data:`GROWTH_LIMIT` (fitted exponential envelope of the voltage's
    second differences, which removes the slowly varying part that holds the
    arm against gravity and follows the trajectory; the growth must be sustained:
    the second half of the window's envelope still grows, by more than twice its
    slope's standard error), or
    the drive-loop analysis
    says the loop is unstable (spectral radius > 1) while the run is not yet
    saturating: an unstable mode grows from round-off whether or not a short run
    shows it.
``converged``
    None of the above, and every joint's error varies by at most
    ``tolerance_rad`` (default :data:`DEFAULT_TOLERANCE_RAD`) peak to peak over
    the second half of the final window: the run has settled (possibly on a
    constant offset, e.g. under a payload the controller does not know).
``bounded``
    None of the above, but the error has not settled: it still varies by more
    than ``tolerance_rad`` at the end of the run (a trajectory still moving, a
    slowly decaying transient, a persistent bounded oscillation).

Units: rad, V, s; growth factors are per controller sample (digital runs) or per
output interval (continuous runs, where ``Ts`` is the mean output spacing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .results import SimulationDiverged

__all__ = ["VERDICTS", "RunVerdict", "RunSeries", "classify_run", "classify_failure", "DEFAULT_TOLERANCE_RAD",
           "FINAL_WINDOW_S", "SATURATED_FRACTION_LIMIT", "GROWTH_LIMIT", "final_window_span_s"]

VERDICTS = ("converged", "bounded", "saturating", "growing", "diverged")

#: Length of the final window the verdict looks at, s (shorter runs: the whole run).
FINAL_WINDOW_S = 1.0
#: Peak-to-peak error (rad) over the second half of the final window below which a run
#: has settled: 1 mrad, an eighth of the paper's 8 mrad tracking specification.
DEFAULT_TOLERANCE_RAD = 1e-3
#: Fraction of the final window's samples of one joint that may saturate before the run
#: is called ``saturating``.
SATURATED_FRACTION_LIMIT = 0.05
#: Growth of the voltage oscillation's envelope over the final window (fitted) from which
#: the run is called ``growing``.
GROWTH_LIMIT = 1.5
#: Relative round-off floor of the oscillation's envelope: below ``1e-9 * max|V|`` the
#: oscillation is numerical noise and its apparent growth is not a finding.
_FLOOR_RELATIVE = 1e-9
#: Minimum number of samples in the final window for a growth fit.
_MIN_FIT_SAMPLES = 8


class RunSeries(Protocol):
    """What :func:`classify_run` reads of a run: a :class:`SimulationResult`, or any object with
    these arrays (the sweep's batched runs); shapes as in :class:`SimulationResult`."""

    @property
    def kind(self) -> str: ...

    @property
    def t(self) -> np.ndarray: ...

    @property
    def q(self) -> np.ndarray: ...

    @property
    def error(self) -> np.ndarray: ...

    @property
    def V(self) -> np.ndarray: ...

    @property
    def saturated(self) -> np.ndarray: ...

    @property
    def t_samples(self) -> np.ndarray | None: ...

    @property
    def V_applied_samples(self) -> np.ndarray | None: ...

    @property
    def saturated_samples(self) -> np.ndarray | None: ...

    @property
    def error_samples(self) -> np.ndarray | None: ...


@dataclass(frozen=True)
class RunVerdict:
    """What a run does, with the evidence.

    Attributes
    ----------
    verdict : str
        One of :data:`VERDICTS`.
    reason : str
        One sentence with the numbers behind the verdict.
    growth_factor_per_sample : float
        Fitted growth of the voltage oscillation per controller sample over the final
        window (< 1 decays, > 1 grows); ``nan`` when the oscillation is at round-off or
        the window is too short to fit.
    window_growth : float
        The same growth over the whole final window (``factor ** samples``).
    saturated_fraction_last_second : float
        Largest fraction, over the joints, of the final window's samples whose command
        saturated, in [0, 1].
    final_error_rad : float
        ``max_j |e_j|`` at the last output point, rad (``nan`` for a run that diverged
        before producing output).
    settling_variation_rad : float
        Largest peak-to-peak error over the second half of the final window, rad.
    spectral_radius : float or None
        Largest closed-loop pole magnitude of the drive-loop analysis at the hold pose,
        when it was given.
    agrees_with_drive_loop : bool or None
        Whether the time series agrees with the spectral radius (``< 1`` with a run
        that did not grow or saturate, ``> 1`` with one that did); None without it.
    window_s : float
        Length of the final window, s.
    time_series_verdict : str or None
        The verdict from the time series alone, before the spectral radius is taken into
        account (what a cross-check against the drive-loop analysis compares).
    """

    verdict: str
    reason: str
    growth_factor_per_sample: float
    window_growth: float
    saturated_fraction_last_second: float
    final_error_rad: float
    settling_variation_rad: float
    spectral_radius: float | None = None
    agrees_with_drive_loop: bool | None = None
    window_s: float = FINAL_WINDOW_S
    time_series_verdict: str | None = None

    @property
    def ok(self) -> bool:
        """True when the verdict is ``converged``."""
        return self.verdict == "converged"

    def to_dict(self) -> dict:
        """Plain data (JSON-ready: ``nan`` becomes None)."""
        def num(x):
            return None if x is None or not math.isfinite(x) else float(x)
        return {"verdict": self.verdict, "reason": self.reason,
                "growth_factor_per_sample": num(self.growth_factor_per_sample),
                "window_growth": num(self.window_growth),
                "saturated_fraction_last_second": float(self.saturated_fraction_last_second),
                "final_error_rad": num(self.final_error_rad),
                "settling_variation_rad": num(self.settling_variation_rad),
                "spectral_radius": num(self.spectral_radius),
                "agrees_with_drive_loop": self.agrees_with_drive_loop,
                "window_s": float(self.window_s), "time_series_verdict": self.time_series_verdict}


def _sample_series(result: RunSeries):
    """Times, applied voltage, saturation flags and errors at the controller's samples."""
    if result.kind == "digital" and result.t_samples is not None and len(result.t_samples):
        return (np.asarray(result.t_samples, float), np.asarray(result.V_applied_samples, float),
                np.asarray(result.saturated_samples, bool), np.asarray(result.error_samples, float))
    return (np.asarray(result.t, float), np.asarray(result.V, float), np.asarray(result.saturated, bool),
            np.asarray(result.error, float))


def _in_final_window(t: np.ndarray, window_s: float) -> np.ndarray:
    """The samples of the final window: the last ``window_s`` seconds (the whole of a shorter run)."""
    return t >= float(t[-1]) - window_s - 1e-12


def final_window_span_s(result: RunSeries, window_s: float = FINAL_WINDOW_S) -> float:
    """Length of the final window :func:`classify_run` looks at, s: from its first sample to its last.

    ``window_s`` for a run longer than the window; less for a shorter run (whose window is the
    whole run); nan for a run without output.
    """
    t = _sample_series(result)[0]
    if t.size == 0:
        return math.nan
    tw = t[_in_final_window(t, window_s)]
    return float(tw[-1] - tw[0])


def _slope_with_error(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares slope of ``y(x)`` and its standard error (0 for fewer than 3 points)."""
    xc = x - x.mean()
    sxx = float(xc @ xc)
    slope = float(xc @ (y - y.mean())) / sxx
    if x.size < 3:
        return slope, 0.0
    resid = y - y.mean() - slope * xc
    return slope, math.sqrt(float(resid @ resid) / (x.size - 2) / sxx)


def _envelope_growth(V: np.ndarray, floor: float) -> tuple[float, float, bool]:
    """Fitted per-sample growth of the envelope of ``V``'s second differences.

    Returns ``(factor, window_growth, sustained)``; ``(nan, nan, False)`` when the
    envelope is at the round-off floor or there are too few samples.
    """
    if V.shape[0] < _MIN_FIT_SAMPLES + 2:
        return math.nan, math.nan, False
    d2 = np.abs(V[2:] - 2.0 * V[1:-1] + V[:-2]).max(axis=1)        # (m,), worst joint per sample
    m = d2.shape[0]
    blocks = max(4, min(10, m // 8))
    edges = np.linspace(0, m, blocks + 1).astype(int)
    # root mean square per block: as exact as the maximum for a geometric sequence, and
    # steadier for noise (a block maximum of random signs jumps by 2x from block to block)
    # (np.add.reduce / count is np.mean without its per-call overhead: the same sum, the same bits)
    sq = d2 ** 2
    env = np.array([math.sqrt(np.add.reduce(sq[a:b]) / (b - a)) for a, b in zip(edges[:-1], edges[1:])])
    centres = 0.5 * (edges[:-1] + edges[1:] - 1)
    if env.max() <= floor:
        return math.nan, math.nan, False
    log_env = np.log(np.maximum(env, floor))
    slope = np.polyfit(centres, log_env, 1)[0]
    # Growth must be sustained: an envelope that rises and then levels off (a transient
    # settling into bounded noise, e.g. encoder quantization) is not a growing mode. The
    # second half of the window must still grow, by more than twice its slope's standard
    # error; otherwise the rate reported is the second half's (what the run does at its end).
    late_slope, late_se = _slope_with_error(centres[len(centres) // 2:], log_env[len(centres) // 2:])
    sustained = late_slope - 2.0 * late_se > 0
    if slope > 0 and not sustained:
        slope = min(slope, late_slope)
    return float(math.exp(slope)), float(math.exp(slope * (m - 1))), bool(sustained)


def classify_run(result: RunSeries, *, spectral_radius: float | None = None,
                 tolerance_rad: float | None = None, window_s: float = FINAL_WINDOW_S) -> RunVerdict:
    """Name what a finished run does (see the module docstring for the rules).

    Parameters
    ----------
    result : SimulationResult (or any :class:`RunSeries`)
        A digital run (its per-sample arrays are used) or a continuous one (its output grid).
    spectral_radius : float, optional
        Largest pole magnitude of the loop on the electrically driven arm at the hold
        pose (:func:`dfl.design.drive_loop.analyze_drive_loop`); > 1 makes a run that is
        not saturating ``growing`` even before its time series shows it.
    tolerance_rad : float, optional
        Peak-to-peak error over the second half of the final window below which the run
        has settled, rad (default :data:`DEFAULT_TOLERANCE_RAD`).
    window_s : float
        Length of the final window, s (default 1 s).

    Returns
    -------
    RunVerdict
    """
    tol = DEFAULT_TOLERANCE_RAD if tolerance_rad is None else float(tolerance_rad)
    if not tol > 0:
        raise ValueError(f"tolerance_rad must be > 0 rad, got {tolerance_rad!r}")
    if not window_s > 0:
        raise ValueError(f"window_s must be > 0 s, got {window_s!r}")
    rho = None if spectral_radius is None else float(spectral_radius)
    t, V, sat, err = _sample_series(result)
    if t.size == 0:
        return RunVerdict("diverged", "the run produced no output", math.nan, math.nan, 0.0, math.nan, math.nan,
                          rho, None if rho is None else rho > 1, window_s, "diverged")
    final_error = float(np.abs(result.error[-1]).max()) if result.error.size else math.nan
    if not (np.all(np.isfinite(V)) and np.all(np.isfinite(err)) and np.all(np.isfinite(result.q))):
        return RunVerdict("diverged", "the run's results are not finite", math.nan, math.nan, 0.0, final_error,
                          math.nan, rho, None if rho is None else rho > 1, window_s, "diverged")

    in_window = _in_final_window(t, window_s)
    Vw, satw, errw, tw = V[in_window], sat[in_window], err[in_window], t[in_window]
    sat_frac = float(satw.mean(axis=0).max()) if satw.size else 0.0
    half = tw >= tw[0] + 0.5 * (tw[-1] - tw[0]) - 1e-12
    variation = float(np.ptp(errw[half], axis=0).max()) if half.any() else math.nan
    floor = _FLOOR_RELATIVE * max(float(np.abs(V).max()), 1e-300)
    factor, growth, sustained = _envelope_growth(Vw, floor)
    span = f"the last {tw[-1] - tw[0]:.3g} s"

    if sat_frac > SATURATED_FRACTION_LIMIT:
        series = "saturating"
        reason = (f"{100 * sat_frac:.0f} % of one joint's samples saturated over {span} "
                  f"(limit cycle at the voltage limit, or a motion the drive cannot follow)")
    elif sustained and growth >= GROWTH_LIMIT:
        series = "growing"
        reason = f"the voltage oscillation grows x{factor:.4g} per sample (x{growth:.3g} over {span})"
    elif variation <= tol:
        series = "converged"
        reason = (f"settled: the error varies by {variation:.3g} rad peak to peak over the second half of "
                  f"{span} (tolerance {tol:.3g} rad), final |e| {final_error:.3g} rad")
    else:
        series = "bounded"
        reason = (f"not settled: the error still varies by {variation:.3g} rad peak to peak over the second "
                  f"half of {span} (tolerance {tol:.3g} rad), without growing or saturating")
    verdict, agrees = series, None
    if rho is not None:
        agrees = (rho > 1.0) == (series in ("growing", "saturating"))
        if rho > 1.0 and series in ("converged", "bounded"):
            verdict = "growing"
            reason = (f"the drive-loop analysis finds the loop unstable (spectral radius {rho:.4g} > 1): an "
                      f"oscillation grows x{rho:.4g} per sample, though this run does not show it yet ({reason})")
        elif not agrees:
            reason += f"; the drive-loop analysis predicts a stable loop (spectral radius {rho:.4g} < 1)"
    return RunVerdict(verdict, reason, factor, growth, sat_frac, final_error, variation, rho, agrees, window_s,
                      series)


def classify_failure(exc: SimulationDiverged, *, spectral_radius: float | None = None) -> RunVerdict:
    """The verdict of a run that raised :class:`SimulationDiverged`: always ``diverged``."""
    rho = None if spectral_radius is None else float(spectral_radius)
    partial = exc.partial_result
    final = math.nan
    if partial is not None and partial.error.size and np.all(np.isfinite(partial.error[-1])):
        final = float(np.abs(partial.error[-1]).max())
    where = f" (joint {exc.joint})" if exc.joint is not None else ""
    reason = f"the simulation diverged at t = {exc.time:.4g} s{where}: {exc.reason}"
    return RunVerdict("diverged", reason, math.nan, math.nan, 0.0, final, math.nan, rho,
                      None if rho is None else rho > 1.0, FINAL_WINDOW_S, "diverged")
