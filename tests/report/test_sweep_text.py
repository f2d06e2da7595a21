"""dfl.report.sweep_text on hand-built sweep summaries (no sweep run): the table's cells, the findings on the
specification and the cross-check sentences, each compared whole with the text worked out from the numbers."""

import pytest

from dfl.report import sweep_text as st


def _point(gp, values, *, runs=4, status=(3, 1, 0), verdicts=None, rho=0.98766, within=0.75, meets=0.5,
           ci=(0.15, 0.85), q=None, majority="bounded"):
    return {"grid_point": gp, "values": values, "runs": runs,
            "status_counts": dict(zip(("ok", "diverged", "error"), status)),
            "verdict_counts": verdicts if verdicts is not None else {"converged": 0, "bounded": 3, "growing": 0,
                                                                     "diverged": 1},
            "majority_time_series_verdict": majority, "spectral_radius": rho,
            "fraction_within_spec": within, "fraction_meeting_spec": meets,
            "fraction_meeting_spec_95ci": list(ci),
            "max_abs_error_rad_quantiles": q}


_Q = {"0.05": 1.23e-4, "0.5": 2e-3, "0.95": 0.0456, "max": 0.1}


def test_label_names_the_swept_keys_by_their_last_part():
    assert st.label({"simulation.method": "tustin", "simulation.delay_samples": 0,
                     "simulation.mismatch.payload_kg": 0.5}) == "method=tustin, delay_samples=0, payload_kg=0.5"
    assert st.label({"design.Ts_s": 0.001, "x": [1, 2]}) == "Ts_s=0.001, x=[1, 2]"
    assert st.label({}) == "all runs"


def test_grid_rows_cells():
    summary = {"grid_points": [
        _point(0, {"simulation.method": "tustin"}, q=_Q),
        # a point without a radius, fractions, interval or quantiles (every run failed), no nonzero verdict
        _point(3, {}, runs=2, status=(0, 0, 2), verdicts={"converged": 0, "bounded": 0}, rho=None, within=None,
               meets=None, ci=(None, None), q=None)]}
    first, second = st.grid_rows(summary)
    assert first == {"grid_point": 0, "label": "method=tustin", "runs": 4, "status": "3 / 1 / 0",
                     "status_counts": {"ok": 3, "diverged": 1, "error": 0},
                     "verdicts": "bounded 3, diverged 1", "verdict_counts": {"bounded": 3, "diverged": 1},
                     "rho": "0.9877", "within": "75.0 %", "meets": "50.0 %", "ci": "15.0-85.0 %",
                     "q05": "0.123", "q50": "2", "q95": "45.6", "qmax": "100"}
    assert second == {"grid_point": 3, "label": "all runs", "runs": 2, "status": "0 / 0 / 2",
                      "status_counts": {"ok": 0, "diverged": 0, "error": 2}, "verdicts": "-", "verdict_counts": {},
                      "rho": "n/a", "within": "n/a", "meets": "n/a", "ci": "",
                      "q05": "n/a", "q50": "n/a", "q95": "n/a", "qmax": "n/a"}
    assert st.grid_rows({"grid_points": [_point(1, {}, ci=())]})[0]["ci"] == ""     # no interval stored
    for ci in ((0.2, None), (None, 0.4)):                                            # an end unknown
        assert st.grid_rows({"grid_points": [_point(1, {}, ci=ci)]})[0]["ci"] == ""
    assert st.grid_rows({"grid_points": []}) == []


def _sweep(points, spec=0.002):
    return {"spec_max_abs_error_rad": spec, "grid_points": points}


def test_spec_findings_rank_the_points_that_keep_the_specification():
    a = _point(0, {"m": "tustin"}, meets=0.95, within=1.0)
    b = _point(1, {"m": "zoh"}, meets=1.0, within=1.0)
    c = _point(2, {"m": "euler"}, meets=0.5, within=0.625, majority="growing")
    d = _point(3, {"m": "none"}, meets=None, within=None, majority="")
    e = _point(4, {"m": "prewarp"}, meets=0.949, within=0.949)
    first, second = st.spec_findings(_sweep([a, b, c, d, e], spec=0.0025))
    # highest fraction first; exactly 95 % keeps it, 94.9 % does not
    assert first == ("With probability >= 95 % (2.5 mrad and a stable verdict): m=zoh (100.0 %); "
                     "m=tustin (95.0 %).")
    assert second == ("The others: m=prewarp (94.9 % meet; 94.9 % within 2.5 mrad, verdicts mostly bounded); "
                      "m=euler (50.0 % meet; 62.5 % within 2.5 mrad, verdicts mostly growing); "
                      "m=none (n/a meet; n/a within 2.5 mrad).")
    # every point keeps it: no second sentence
    assert st.spec_findings(_sweep([b, a])) == (
        "With probability >= 95 % (2 mrad and a stable verdict): m=zoh (100.0 %); m=tustin (95.0 %).", "")
    # none keeps it
    assert st.spec_findings(_sweep([c])) == (
        "No grid point meets the specification in at least 95 % of its runs.",
        "The others: m=euler (50.0 % meet; 62.5 % within 2 mrad, verdicts mostly growing).")


def test_spec_findings_order_a_point_without_runs_last():
    # None ranks as 0: below a point meeting it in 10 % of its runs, whichever comes first in the summary
    low = _point(0, {"m": "low"}, meets=0.1, within=0.1)
    none = _point(1, {"m": "none"}, meets=None, within=None, majority="")
    _, second = st.spec_findings(_sweep([none, low]))
    assert second == ("The others: m=low (10.0 % meet; 10.0 % within 2 mrad, verdicts mostly bounded); "
                      "m=none (n/a meet; n/a within 2 mrad).")


def test_cross_check_sentences():
    cc = {"grid_points_checked": 4, "grid_points_agreeing": 3, "rule": "rho < 1 with bounded runs",
          "disagreeing": [{"values": {"simulation.method": "tustin", "simulation.delay_samples": 1},
                           "spectral_radius": 1.001234, "majority_time_series_verdict": "bounded"},
                          {"values": {}, "spectral_radius": 0.99991, "majority_time_series_verdict": "growing"}]}
    agree, disagree = st.cross_check_sentences({"drive_loop_cross_check": cc})
    assert agree == ("For 3 of 4 grid points the simulations' majority verdict (from the time series alone) "
                     "agrees with the drive-loop analysis at the hold pose (rho < 1 with bounded runs).")
    assert disagree == ("Disagreeing: method=tustin, delay_samples=1 (max |z| = 1.0012, simulated bounded); "
                        "all runs (max |z| = 0.9999, simulated growing). Within about 0.5 % of the unit circle the "
                        "growth or decay over one final second is too small for the time series to tell.")
    cc = dict(cc, grid_points_agreeing=4, disagreeing=[])
    assert st.cross_check_sentences({"drive_loop_cross_check": cc}) == (
        "For 4 of 4 grid points the simulations' majority verdict (from the time series alone) agrees with the "
        "drive-loop analysis at the hold pose (rho < 1 with bounded runs).", "")


@pytest.mark.parametrize("x, text", [(None, "n/a"), (0.0, "0.0 %"), (0.12345, "12.3 %"), (1.0, "100.0 %")])
def test_percent(x, text):
    assert st._pct(x) == text
