"""Notes on valid studies that will probably not do what was meant (dfl.study.advice)."""

import math

import pytest

from dfl.cli import main
from dfl.study import builtin_study_path, parse_study
from dfl.study.advice import study_advisories, voltage_note

PUMA = builtin_study_path("puma560").read_text()


def _study(text):
    return parse_study(text).check()


def test_the_papers_study_gets_no_note(capsys):
    assert study_advisories(_study(PUMA)) == ()
    assert main(["validate", str(builtin_study_path("puma560"))]) == 0
    assert "note:" not in capsys.readouterr().out


def test_a_motion_faster_than_the_motors_turn_is_named_with_its_speeds(tmp_path, capsys):
    """0.7 rad in 0.5 s: the quintic's peak speed 1.875 * 0.7 / 0.5 = 2.625 rad/s (at mid-move) is beyond
    joint 2's no-load speed V_max r / kb; the joints within theirs are not named."""
    s = _study(PUMA.replace("move_time_s = 1.0", "move_time_s = 0.5", 1).replace("check_limits = true", ""))
    (note,) = study_advisories(s)
    m = s.plant().motors
    limit = m.V_max * m.r / m.kb
    peak = 1.875 * 0.7 / 0.5
    over = [j for j in range(6) if peak > limit[j]]
    assert over and len(over) < 6
    for j in range(6):
        assert (f"joint {j + 1} {peak:.3g} rad/s (no-load speed {limit[j]:.3g} rad/s, at t = 0.25 s)" in note) == (
            j in over), note
    assert "no controller can track it" in note
    path = tmp_path / "fast.toml"
    path.write_text(PUMA.replace("move_time_s = 1.0", "move_time_s = 0.5", 1))
    assert main(["validate", str(path)]) == 0
    assert f"note: {note}" in capsys.readouterr().out


def test_joint_limits_beyond_a_turn_are_asked_about():
    text = PUMA.replace("    [-2.792526803190927, 2.792526803190927],\n", "    [-160, 160],\n", 1)
    assert text != PUMA
    notes = study_advisories(_study(text))
    assert notes == ("robot.joint_limits beyond one turn (2 pi = 6.283 rad): joint 1 [-160, 160] rad; if these are "
                     "degrees, give radians (degrees x pi/180)",)
    # a limit of one turn (UR arms: +-2 pi) is not asked about
    turn = text.replace("    [-160, 160],\n", f"    [{-2 * math.pi!r}, {2 * math.pi!r}],\n", 1)
    assert study_advisories(_study(turn)) == ()


def test_the_voltage_note_quotes_the_required_voltage():
    """At 0.85 s the PUMA 560's move needs 41.9 V on joint 2 (docs/compare.md); at 1 s less than V_max."""
    from dfl.compare import scaled_trajectory
    from dfl.simulate import required_voltage

    s = _study(PUMA)
    plant = s.simulation_plants()[0]
    assert voltage_note(plant, s.trajectory(), 2.0) is None
    fast = scaled_trajectory(s, 0.85)
    req = required_voltage(plant, fast, 2.0)
    note = voltage_note(plant, fast, 2.0)
    assert note == (f"following the trajectory exactly needs {req.peak_V[1]:.3g} V on joint 2 (at "
                    f"t = {req.peak_time_s[1]:.3g} s), beyond its V_max = 40 V: no controller can track this motion")
    assert req.peak_V[1] == pytest.approx(41.7, abs=0.1)


def test_simulate_names_the_voltage_a_saturating_motion_needs(tmp_path, capsys):
    path = tmp_path / "fast.toml"
    path.write_text(PUMA.replace("move_time_s = 1.0", "move_time_s = 0.5", 1).replace(
        'method = "tustin"', 'method = "backward"', 1))
    main(["simulate", "--config", str(path), "--duration", "1.0"])
    err = capsys.readouterr().err
    assert "warning: the run is" in err and "following the trajectory exactly needs" in err, err
