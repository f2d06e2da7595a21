"""The whole design in one call: run_design, to_dict, format_design_report."""

import json
import math

import numpy as np
import pytest

from dfl.design import DesignSpec, format_design_report, format_poly, run_design


@pytest.fixture(scope="module")
def result():
    return run_design()


def test_default_is_the_paper(result):
    np.testing.assert_allclose(result.gains.Kp, 1000.0, rtol=1e-12)
    np.testing.assert_allclose(result.bandwidth_rad_s, 65.0079391, rtol=1e-8)
    assert result.sampling.Ts_s == 0.01
    assert set(result.controllers) == {"tustin", "prewarp", "backward", "filtered_tustin"}
    assert result.joint_groups == ((0, 1, 2, 3, 4, 5),)
    # every (method, delay) pair at the design Ts and at the comparison Ts
    assert len(result.stability) == 4 * 2 and len(result.comparisons) == 4 * 2
    p = result.paper_case
    assert p.method == "tustin" and p.delay_samples == 0 and p.Ts == 0.01
    assert p.reduced_jury_stable and not p.jury_stable
    assert result.analysis("tustin", 1).phase_margin_deg == pytest.approx(23.62, abs=0.01)
    assert result.analysis("tustin", 1, Ts=0.02).verdict.startswith("unstable")
    assert result.analysis("tustin", 0, joint=4) is p  # identical joints share one analysis
    assert any("3.5 % longer" in w for w in result.warnings)
    assert any("hidden mode on the unit circle at z = -1" in w for w in result.warnings)


def test_to_dict_is_plain_json(result):
    d = result.to_dict()
    text = json.dumps(d, allow_nan=False)  # no NaN/inf, no numpy types
    back = json.loads(text)
    assert back["gains"]["Kp"] == pytest.approx([1000.0] * 6)
    assert back["gains"]["Kd"] == pytest.approx([math.sqrt(2000.0)] * 6)
    assert back["bandwidth_rad_s"] == pytest.approx([65.0079391] * 6)
    assert back["sampling"]["factor_range"] == [10.0, 20.0]
    assert np.round(back["sampling"]["Ts_range_s"], 4).tolist() == [[0.0048, 0.0097]] * 6
    assert back["sampling"]["Ts_s"] == 0.01
    for m in ("tustin", "prewarp", "backward", "filtered_tustin"):
        c = back["controllers"][m]
        assert np.array(c["num"]).shape == (6, 2) and np.array(c["den"]).shape == (6, 2)
    assert np.round(back["controllers"]["tustin"]["num"][0], 2).tolist() == [9944.27, -7944.27]
    assert np.round(back["controllers"]["prewarp"]["num"][0], 2).tolist() == [9914.44, -7914.44]
    keys = {"method", "delay_samples", "char_poly", "poles", "jury_stable", "hidden_modes", "gain_margin",
            "phase_margin_deg", "delay_margin_s", "reduced_char_poly", "verdict"}
    for entry in back["stability"] + back["comparisons"]:
        assert keys <= set(entry)
    e = back["stability"][0]
    assert e["method"] == "tustin" and e["delay_samples"] == 0
    assert np.round(e["reduced_char_poly"], 4).tolist() == [1.0, -1.5028, 0.6028]
    assert all(len(z) == 2 for z in e["poles"])  # complex as [re, im]
    assert e["hidden_modes"][0]["location"] == pytest.approx([-1.0, 0.0], abs=1e-12)
    assert e["jury_stable"] is False and e["reduced_jury_stable"] is True
    assert e["verdict"] == "marginally stable (hidden mode on the unit circle at z = -1)"


def test_to_dict_uses_null_for_infinite_margins(result):
    # Ts = 0.02 s, d = 1 is unstable: no crossing gain above 1 exists, gain_margin_upper = inf
    a = result.analysis("tustin", 1, Ts=0.02)
    assert math.isinf(a.margins.gain_margin_upper)
    entry = next(e for e in result.to_dict()["comparisons"] if e["method"] == "tustin" and e["delay_samples"] == 1)
    assert entry["gain_margin_upper"] is None
    assert entry["gain_margin"] == pytest.approx(0.6106, abs=1e-4)


def test_report_text(result):
    text = format_design_report(result)
    for needle in [
        "1000", "44.7214", "65.0079", "0.00483 - 0.00967", "3.5 % longer",
        "(9944.27 z - 7944.27) / (z + 1)", "(9914.44 z - 7914.44) / (z + 1)",
        "z^2 - 1.5028 z + 0.6028", "0.7514 ± 0.1954j", "0.1956j",
        "hidden mode", "marginally stable", "unstable", "Jury table (reduced polynomial)",
        "Jury table (unreduced polynomial)", "[FAIL] P(-1) < 0", "rad/s", "[deg]", "[s]", "typo",
    ]:
        assert needle in text, needle


def test_chosen_Ts_and_per_joint_gains():
    r = run_design(DesignSpec(Kp=[1000.0, 1000.0, 400.0], Kd=[44.72, 44.72, 28.28], n_joints=3, Ts=None,
                              methods=("tustin",), delays=(0,), compare_Ts=()))
    assert r.joint_groups == ((0, 1), (2,))
    assert len(r.stability) == 2
    # longest Ts inside every joint's range is set by the fastest joint
    assert r.sampling.Ts_s == pytest.approx(2 * np.pi / (10 * r.bandwidth_rad_s.max()), rel=1e-15)
    assert r.sampling.warnings == ()
    assert r.analysis("tustin", 0, joint=2).joint == 2
    assert "joints" in format_design_report(r)


def test_other_gain_sources():
    r = run_design(DesignSpec(wn=math.sqrt(1000.0), zeta=1 / math.sqrt(2), methods=("tustin",), delays=(0,)))
    np.testing.assert_allclose(r.gains.Kd, math.sqrt(2000.0), rtol=1e-14)
    r2 = run_design(DesignSpec(q1=1e4, rho=100.0, methods=("tustin",), delays=(0,)))
    np.testing.assert_allclose(r2.gains.Kp, 10.0, rtol=1e-12)  # the paper's printed (typo) weights


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(q1=1e6, Kp=1.0, Kd=1.0), "give the gains exactly one way"),
        (dict(Kp=1.0), "Kp and Kd must be given together"),
        (dict(wn=10.0), "wn and zeta must be given together"),
        (dict(rho=0.0), "rho must be a finite number > 0"),
        (dict(q1=-1.0), "q1 must be"),
        (dict(q2=-1.0), "q2 must be"),
        (dict(Ts=0.0), "Ts must be a finite number > 0 s"),
        (dict(Ts=float("nan")), "Ts must be a finite number > 0 s"),
        (dict(compare_Ts=(-1.0,)), "compare_Ts must be a finite number > 0 s"),
        (dict(methods=("tustin", "euler")), r"methods: each must be one of \['backward'"),
        (dict(methods=()), "methods must name at least one"),
        (dict(delays=(0, -1)), "delays: each must be an integer >= 0"),
        (dict(delays=(0.5,)), "delays: each must be an integer >= 0"),
        (dict(prewarp_rad_s=400.0), r"prewarp_rad_s must satisfy prewarp_rad_s \* Ts < pi"),
        (dict(prewarp_rad_s=-1.0), "prewarp_rad_s must be a finite frequency > 0"),
        (dict(factor_range=(20, 10)), "factor_range must be"),
        (dict(n_joints=0), "n_joints must be an integer >= 1"),
        (dict(derivative_filter_tau_s=0.0), "derivative_filter_tau_s must be a finite number > 0 s"),
        (dict(bandwidth_dbdrop=1.0), "dbdrop must be"),
    ],
)
def test_spec_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DesignSpec(**kwargs)


def test_lookup_errors(result):
    with pytest.raises(ValueError, match="no analysis for method='tustin', delay_samples=3"):
        result.analysis("tustin", 3)
    with pytest.raises(ValueError, match="spec must be a DesignSpec"):
        run_design({"Ts": 0.01})
    with pytest.raises(ValueError, match="result must be a DesignResult"):
        format_design_report({})


def test_format_poly():
    assert format_poly([1.0, -1.5028, 0.6028]) == "z^2 - 1.5028 z + 0.6028"
    assert format_poly([1.0, 0.0], decimals=2) == "z"
    assert format_poly([-2.0, 0.0, 1.0], var="s") == "-2 s^2 + 1"


def test_text_helpers():
    from dfl.design.pipeline import _fz, _joints_label, _num, _poles_text, _table, format_tf

    assert format_poly([0.0, 0.0]) == "0"
    assert format_poly([0.0, 2.0, -1.0, 0.0, 0.5]) == "2 z^3 - z^2 + 0.5"  # leading zeros dropped, |c| = 1 bare
    assert format_poly([-1.0, 0.25], decimals=3) == "-z + 0.250"
    assert format_poly([1.0 + 2e-15, -1.0 - 2e-15]) == "1 z - 1"  # |c| - 1 > 1e-15: the coefficient is printed
    assert format_poly([3.14159265, 0.0], digits=3) == "3.14 z"
    assert format_tf([2.0, 1.0], [1.0, 0.5], var="q") == "(2 q + 1) / (q + 0.5)"
    assert _fz(0.5 + 1e-13j) == "0.5000" and _fz(0.5 - 0.25j, 2) == "0.50 - 0.25j" and _fz(0.1 + 0.2j) == \
        "0.1000 + 0.2000j"
    # poles: largest first, a conjugate pair once with +-, real ones plain
    assert _poles_text(np.array([0.2 + 0j, 0.5 - 0.3j, 0.5 + 0.3j, -0.9 + 0j])) == \
        "-0.9000, 0.5000 ± 0.3000j, 0.2000"
    assert _poles_text(np.array([0.5 - 0.3j])) == "0.5000"  # no partner: shown by its real part
    assert _num(None) == "inf" and _num(float("inf")) == "inf" and _num(float("nan")) == "n/a"
    assert _num(1234.5678) == "1235" and _num(2.5, ".2f") == "2.50"
    assert _table(["a", "bbb"], [[1, 2], [333, 4]]).splitlines() == ["a    bbb", "---  ---", "1    2", "333  4"]
    assert _table(["x", "y"], []) == "x  y\n-  -"
    assert _joints_label([0, 1, 2]) == "1-3" and _joints_label([0, 2]) == "1,3" and _joints_label([4]) == "5"
    assert _joints_label([2, 1]) == "3,2"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(Kd=1.0), "Kp and Kd must be given together"),
        (dict(zeta=0.7), "wn and zeta must be given together"),
        (dict(wn=10.0, zeta=0.7, q2=1.0), "give the gains exactly one way, got lqr .* and natural frequency"),
        (dict(Kp=1.0, Kd=1.0, wn=1.0, zeta=1.0), "direct .* and natural frequency"),
        (dict(methods=("tustin", "tustin")), "methods must not repeat a name"),
        (dict(delays=()), "delays must hold at least one integer"),
        (dict(delays=(True,)), "delays: each must be an integer >= 0"),
        (dict(prewarp_rad_s=True), "prewarp_rad_s must be a finite frequency > 0"),
        (dict(prewarp_rad_s=float("inf")), "prewarp_rad_s must be a finite frequency > 0"),
        (dict(prewarp_rad_s=0.0), "prewarp_rad_s must be a finite frequency > 0"),
        (dict(prewarp_rad_s="20"), "prewarp_rad_s must be a finite frequency > 0"),
        (dict(prewarp_rad_s=math.pi / 0.02), r"x 0.02 s >= pi"),  # the default compare_Ts 0.02: w Ts == pi exactly
        (dict(Ts=None, compare_Ts=(0.5,), prewarp_rad_s=2 * math.pi), r"x 0.5 s >= pi"),
        (dict(derivative_filter_tau_s=True), "derivative_filter_tau_s must be a finite number > 0 s"),
        (dict(derivative_filter_tau_s=float("nan")), "derivative_filter_tau_s must be a finite number > 0 s"),
        (dict(derivative_filter_tau_s="1e-3"), "derivative_filter_tau_s must be a finite number > 0 s"),
    ],
)
def test_spec_validation_more(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DesignSpec(**kwargs)


def test_spec_normalises_and_describes_its_gains():
    s = DesignSpec(Kp=[100.0, 200.0], Kd=(20.0, 30.0), n_joints=2, methods=["backward"], delays=[0, 2],
                   compare_Ts=[0.005], factor_range=[8, 12])
    assert s.Kp == (100.0, 200.0) and s.methods == ("backward",) and s.delays == (0, 2)
    assert s.compare_Ts == (0.005,) and s.factor_range == (8.0, 12.0)
    assert s.gain_source == "direct" and s.lqr_weights() is None
    np.testing.assert_array_equal(s.gains().Kd, [20.0, 30.0])
    w = DesignSpec(wn=10.0, zeta=0.5)
    assert w.gain_source == "natural_frequency" and w.lqr_weights() is None
    np.testing.assert_allclose(w.gains().Kp, 100.0, rtol=1e-15)
    assert DesignSpec().lqr_weights() == {"q1": 1e6, "q2": 0.0, "rho": 1.0}
    assert DesignSpec(q2=4.0).lqr_weights() == {"q1": 1e6, "q2": 4.0, "rho": 1.0}
    assert DesignSpec(q1=4e6, rho=4.0).lqr_weights() == {"q1": 4e6, "q2": 0.0, "rho": 4.0}
    # prewarp limits are checked only when prewarp is designed
    DesignSpec(methods=("tustin",), prewarp_rad_s=1e4)
    DesignSpec(Ts=None, compare_Ts=(), prewarp_rad_s=1e4, methods=("prewarp",))


# ------------------------------------------------ rare branches of the spec, the design and the report
def test_prewarp_below_one_rad_s_is_a_frequency_like_any_other():
    r = run_design(DesignSpec(prewarp_rad_s=0.5, methods=("prewarp",), delays=(0,), compare_Ts=()))
    assert r.controllers["prewarp"].params["prewarp_rad_s"] == 0.5
    # c = w / tan(w Ts / 2) -> 2/Ts as w -> 0: within (w Ts)^2/12 = 2e-6 of Tustin's 200
    assert r.controllers["prewarp"].params["bilinear_constant"] == pytest.approx(200.0, rel=3e-6)


def test_prewarp_checked_against_the_chosen_Ts():
    from dfl.design import bandwidth, choose_sampling, lqr_gains

    ts = choose_sampling(bandwidth(lqr_gains(), -3.0)).Ts_s   # the Ts run_design will choose
    w = np.pi / ts
    while w * ts < np.pi:                                     # exactly at the limit: w * Ts == pi
        w = np.nextafter(w, np.inf)
    spec = DesignSpec(Ts=None, prewarp_rad_s=float(w), methods=("prewarp",), delays=(0,), compare_Ts=())
    with pytest.raises(ValueError, match=r"prewarp_rad_s \* Ts < pi for every analysed Ts"):
        run_design(spec)
    with pytest.raises(ValueError, match=r"prewarp_rad_s \* Ts < pi for every analysed Ts: 400 rad/s"):
        run_design(DesignSpec(Ts=None, prewarp_rad_s=400.0, methods=("prewarp",), delays=(0,), compare_Ts=()))


def test_derivative_filter_tau_given_or_by_the_rule_in_the_report():
    given = run_design(DesignSpec(derivative_filter_tau_s=0.002, methods=("filtered_tustin",), delays=(0,),
                                  compare_Ts=()))
    np.testing.assert_array_equal(given.controllers["filtered_tustin"].params["derivative_filter_tau_s"], 0.002)
    text = format_design_report(given)
    assert "  filtered_tustin: derivative filter tau = 2 ms\n" in text
    rule = run_design(DesignSpec(methods=("filtered_tustin",), delays=(0,), compare_Ts=()))
    # tau = (Kd/Kp)/10 = (44.72/1000)/10 = 4.472 ms
    assert "  filtered_tustin: derivative filter tau = 4.472 ms (Kd/Kp/10)\n" in format_design_report(rule)


def test_notes_name_the_joint_group_only_when_there_are_several():
    r = run_design(DesignSpec(Kp=[1000.0, 400.0], Kd=[44.72, 28.28], n_joints=2, methods=("tustin",), delays=(0,),
                              compare_Ts=()))
    assert any(w.startswith("tustin, Ts = 0.01 s, d = 0, joint 2: marginally stable") for w in r.warnings)
    one = run_design(DesignSpec(methods=("tustin",), delays=(0,), compare_Ts=()))
    assert any(w.startswith("tustin, Ts = 0.01 s, d = 0: marginally stable") for w in one.warnings)


def test_report_rows_bandwidth_definition_and_warnings(result):
    text = format_design_report(result)
    assert "bandwidth: -3 dB;" in text
    half = format_design_report(run_design(DesignSpec(bandwidth_dbdrop=None, methods=("backward",), delays=(0,),
                                                      compare_Ts=())))
    assert "bandwidth: half-power, |T| = 1/sqrt(2);" in half
    # the full-loop row of backward, Ts = 0.01 s, d = 0: no hidden mode ("-"), DM = PM / wc in ms
    a = result.analysis("backward", 0)
    assert a.hidden_modes == ()
    dm_ms = np.radians(a.phase_margin_deg) / a.crossover_rad_s * 1e3
    row = next(line for line in text.splitlines()
               if line.split()[:3] == ["backward", "0.01", "0"] and "asymptotically" in line)
    cells = row.split()
    assert cells[:4] == ["backward", "0.01", "0", "-"] and cells[5] == "pass"   # Jury on the unreduced loop
    tustin = next(line for line in text.splitlines()
                  if line.split()[:3] == ["tustin", "0.01", "0"] and "marginally" in line)
    assert tustin.split()[3:6] == ["-1.0000", "1.0000", "FAIL"]   # the hidden mode at -1 fails it
    assert float(cells[9]) == pytest.approx(dm_ms, abs=0.005) and 13.0 < dm_ms < 13.5
    assert "\nWarnings\n  - Ts = 0.01 s is 3.5 % longer" in text
    # a design without warnings has no such section
    quiet = run_design(DesignSpec(Ts=None, methods=("backward",), delays=(0,), compare_Ts=()))
    assert quiet.warnings == () and "Warnings" not in format_design_report(quiet)
