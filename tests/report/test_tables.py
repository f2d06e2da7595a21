"""`dfl info`'s tables (dfl.report.tables): every cell read back from the aligned columns and checked against
the plant it describes, on the PUMA 560 (DH, labelled motors), the Kinova (continuous joints, a URDF) and a URDF
study with locked joints, Coulomb friction, every optional motor parameter and its own provenance labels."""

import json
import re

import numpy as np
import pytest

from dfl.report.tables import format_table, parameter_dict, parameter_table
from dfl.study import builtin_study_path, load_study, parse_study

_SIX = "[" + ", ".join(['"{0}"'] * 6) + "]"
# a URDF arm: joint 7 locked by the study, the fingers by default; Coulomb friction on; provenance given
# for R (all "sourced": no tag shown), km (mixed) and r (which labels the gear ratio row too)
URDF_STUDY = f"""
[robot]
urdf = "example-robot-data:panda_description/urdf/panda.urdf"
joints = ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint4", "panda_joint5", "panda_joint6"]
locked = {{ panda_joint7 = 0.5 }}
[motors]
Jm = 2.0e-4
bm = 1.0e-3
kb = 0.1
km = 0.1
R = 1.0
gear_ratio = 100.0
V_max = 48.0
coulomb_pos = 0.01
coulomb_neg = -0.01
coulomb = true
encoder_counts = 4096
I_max = 8.0
[motors.provenance]
R = {_SIX.format("sourced")}
km = ["measured", "sourced", "sourced", "sourced", "sourced", "assumed"]
r = {_SIX.format("datasheet")}
[trajectory]
check_limits = false
"""


@pytest.fixture(scope="module")
def puma():
    return load_study(builtin_study_path("puma560")).plant()


@pytest.fixture(scope="module")
def kinova():
    return load_study(builtin_study_path("kinova")).plant()


@pytest.fixture(scope="module")
def urdf_arm(tmp_path_factory):
    return parse_study(URDF_STUDY, tmp_path_factory.mktemp("urdf")).plant()


def read_table(lines, start):
    """The table whose header is ``lines[start]``: (header, rows) read at the columns its rule line marks.

    Checks the layout on the way: every column is as wide as its widest cell, columns are two spaces apart,
    and the table ends at the first line that does not have the rule's width."""
    header, rule = lines[start], lines[start + 1]
    spans = [m.span() for m in re.finditer(r"-+", rule)]
    assert re.fullmatch(r"-+(  -+)*", rule), rule
    width = len(rule)
    body = []
    for line in lines[start + 2:]:
        if len(line) != width:
            break
        body.append(line)
    assert len(header) == width

    def cells(line):
        for (a, b), (c, _) in zip(spans, spans[1:]):
            assert line[b:c] == "  ", (line, b)
        return [line[a:b].rstrip() for a, b in spans]

    head = cells(header)
    rows = [cells(line) for line in body]
    for k, (a, b) in enumerate(spans):   # no column wider than its widest cell
        assert max(len(r[k]) for r in [head, *rows]) == b - a, (head[k], b - a)
    return head, rows


def table_after(text, title):
    lines = text.splitlines()
    return read_table(lines, lines.index(title) + 1)


def g6(x):
    return f"{float(x):.6g}"


def vec6(values):
    return "[" + ", ".join(g6(v) for v in values) + "]"


def test_format_table_aligns_on_the_widest_cell():
    assert format_table(["a", "bb"], [["ccc", "d"], ["e", "ff"]]) == "a    bb\n---  --\nccc  d \ne    ff"
    assert format_table(["name", "x"], [[1, 2.5]]) == "name  x  \n----  ---\n1     2.5"
    assert format_table(["h"], []) == "h\n-"


def test_puma_table_every_section(puma):
    text = parameter_table(puma)
    arm, m = puma.arm, puma.motors
    assert text.splitlines()[0] == "PUMA 560: 6 revolute joints, gravity [0.0, 0.0, -9.81] m/s^2 (base frame)"
    assert "URDF:" not in text and "Locked joints" not in text
    head, rows = table_after(text, "Joint limits (rad)")
    assert head == ["joint", "name", "lower", "upper", "lower (deg)", "upper (deg)"]
    assert len(rows) == 6
    for j, r in enumerate(rows):
        lo, hi = arm.joint_limits[j]
        assert r == [str(j + 1), arm.joint_names[j], g6(lo), g6(hi), f"{lo * 180 / np.pi:.1f}",
                     f"{hi * 180 / np.pi:.1f}"]
    assert rows[1][4:] == ["-45.0", "225.0"]
    title = ("Kinematics: standard DH (a, d in m; alpha, offset in rad) and link data in DH frames "
             "(COM in m, inertia about COM in kg*m^2)")
    head, rows = table_after(text, title)
    assert head == ["joint", "a", "d", "alpha", "offset", "mass (kg)", "COM (m)", "principal inertia (kg*m^2)"]
    _, joints, links = arm.dh
    for j, r in enumerate(rows):
        dh, link = joints[j], links[j]
        assert r == [str(j + 1), g6(dh.a), g6(dh.d), g6(dh.alpha), g6(dh.offset), g6(link.mass), vec6(link.com),
                     vec6(link.inertia)]
    assert rows[1][1:3] == ["0.4318", "0"] and rows[1][5] == "17.4"   # the PUMA's upper arm
    head, rows = table_after(text, "Motors and gears (label per joint: sourced / derived / assumed)")
    assert head == ["parameter", "unit"] + [f"joint {j}" for j in range(1, 7)]
    by = {r[0]: r for r in rows}
    # what is shown: the parameters the motors have (no encoder, no current limit on the PUMA)
    assert [r[0].split()[0] for r in rows] == ["Jm", "bm", "|G|", "r", "km", "kb", "R", "V_max", "Tc+", "Tc-", "L",
                                               "Jm/r^2", "(bm+kb*km/R)/r^2"]
    assert by["R   armature resistance"] == ["R   armature resistance", "ohm"] + [
        f"{g6(v)} (assumed)" for v in m.R]
    # sourced values carry no tag; the others name their source per joint
    assert by["Jm  rotor inertia"][2:] == [g6(v) for v in m.Jm]
    assert by["km  torque constant"][2:] == [g6(v) + ("" if lab == "sourced" else f" ({lab})")
                                             for v, lab in zip(m.km, m.labels["km"])]
    assert by["km  torque constant"][3] == "0.228" and by["kb  back-EMF constant"][3] == "0.228 (derived)"
    # the reduction row reads the gear ratio's labels; the derived rows have none
    assert by["r   gear reduction"][2:] == [g6(v) for v in m.r]
    assert by["Jm/r^2 reflected inertia"][2:] == [g6(v) for v in m.Jm / m.r ** 2]
    damping = (m.bm + m.kb * m.km / m.R) / m.r ** 2
    assert by["(bm+kb*km/R)/r^2 joint damping"][2:] == [g6(v) for v in damping]
    assert by["(bm+kb*km/R)/r^2 joint damping"][1] == "N*m*s/rad"
    assert ("Coulomb friction is off (the paper's model has none); enable it with [motors] coulomb = true for "
            "model-mismatch studies.") in text.splitlines()
    assert text.splitlines()[-1] == ("Values marked (assumed) have no public source; they are plausible choices, "
                                     "overridable in a study file: R, V_max, kb, km.")


def test_urdf_table_locked_joints_and_own_labels(urdf_arm):
    text = parameter_table(urdf_arm)
    arm, m = urdf_arm.arm, urdf_arm.motors
    lines = text.splitlines()
    assert lines[0] == "panda: 6 revolute joints, gravity [0.0, 0.0, -9.81] m/s^2 (base frame)"
    assert lines[2] == f"URDF: {arm.urdf_path}" and arm.urdf_path.endswith("panda.urdf")
    head, rows = table_after(text, "Locked joints (not controlled: welded at this value, their links' inertia "
                                   "moved onto the listed joint's body or the base)")
    assert head == ["joint", "type", "locked at", "welded onto", "set by"]
    assert rows == [["panda_joint7", "revolute", "0.5 rad", "panda_joint6", "study (robot.locked)"],
                    ["panda_finger_joint1", "prismatic", "0 m", "panda_joint6", "default"],
                    ["panda_finger_joint2", "prismatic", "0 m", "panda_joint6", "default"]]
    assert "Kinematics:" not in text
    head, rows = table_after(text, "Link inertial parameters (pinocchio joint frames; COM in m, inertia about COM "
                                   "in kg*m^2)")
    assert head == ["link", "mass (kg)", "COM (m)", "diag inertia (kg*m^2)"]
    assert len(rows) == 6
    for j, r in enumerate(rows, start=1):
        inertia = arm.model.inertias[j]
        assert r == [str(j), g6(inertia.mass), vec6(inertia.lever), vec6(np.diag(inertia.inertia))]
    # link 6 carries the locked joint 7 and the fingers: heavier than the Panda's link 6 alone (1.67 kg)
    assert float(rows[5][1]) > 3.0
    head, rows = table_after(text, "Motors and gears (label per joint: sourced / derived / assumed)")
    by = {r[0].split()[0]: r for r in rows}
    assert list(by) == ["Jm", "bm", "|G|", "r", "km", "kb", "R", "V_max", "Tc+", "Tc-", "encoder", "L", "I_max",
                        "Jm/r^2", "(bm+kb*km/R)/r^2"]
    assert by["encoder"][1:] == ["-"] + ["4096"] * 6 and by["I_max"][1:] == ["A"] + ["8"] * 6
    assert by["R"][2:] == ["1"] * 6                                     # all "sourced": no tag
    assert by["km"][2:] == ["0.1 (measured)"] + ["0.1"] * 4 + ["0.1 (assumed)"]
    assert by["r"][2:] == ["0.01 (datasheet)"] * 6 and by["|G|"][2:] == ["100 (datasheet)"] * 6
    assert by["Tc-"][2:] == ["-0.01"] * 6
    assert by["Jm/r^2"][2:] == ["2"] * 6 and by["(bm+kb*km/R)/r^2"][2:] == ["110"] * 6   # 2e-4/1e-4, 1.1e-2/1e-4
    assert m.has_coulomb and "Coulomb friction is off" not in text
    assert lines[-2:] == ["", "Values marked (assumed) have no public source; they are plausible choices, "
                              "overridable in a study file: km."]


def test_continuous_joints(kinova):
    text = parameter_table(kinova)
    _, rows = table_after(text, "Joint limits (rad)")
    names = [r[1] for r in rows]
    assert names == [n + (" (continuous)" if c else "") for n, c in zip(kinova.arm.joint_names, kinova.arm.continuous)]
    assert sum(n.endswith(" (continuous)") for n in names) == 3
    assert rows[0][2:] == ["-inf", "inf", "-inf", "inf"]
    # the gear ratio's label (from the URDF's transmissions) also labels the reduction row
    _, rows = table_after(text, "Motors and gears (label per joint: sourced / derived / assumed)")
    by = {r[0].split()[0]: r for r in rows}
    assert by["r"][2].endswith(" (from URDF transmission)") and by["|G|"][2].endswith(" (from URDF transmission)")


def test_parameter_dict_puma(puma):
    d = parameter_dict(puma)
    json.dumps(d, allow_nan=False)
    arm, m = puma.arm, puma.motors
    assert d["name"] == "PUMA 560" and d["n_joints"] == 6 and d["gravity_m_s2"] == [0.0, 0.0, -9.81]
    assert d["joint_names"] == list(arm.joint_names) and d["continuous_joints"] == []
    assert d["joint_limits_rad"] == [list(map(float, pair)) for pair in arm.joint_limits]
    assert d["urdf"] is None and d["locked_joints"] == []
    assert [link["mass_kg"] for link in d["links_in_joint_frames"]] == pytest.approx(arm.link_masses(), abs=0)
    assert len(d["links_in_joint_frames"]) == 6
    assert d["links_in_joint_frames"][1]["com_m"] == np.asarray(arm.model.inertias[2].lever).tolist()
    assert d["links_in_joint_frames"][1]["inertia_about_com_kg_m2"] == np.asarray(arm.model.inertias[2].inertia
                                                                                  ).tolist()
    mot = d["motors"]
    assert "encoder_counts" not in mot and "I_max" not in mot
    assert mot["R"] == {"unit": "ohm", "values": list(m.R), "provenance": ["assumed"] * 6}
    assert mot["km"]["provenance"] == list(m.labels["km"])
    assert mot["r"]["provenance"] == list(m.labels["gear_ratio"]) == ["sourced"] * 6
    assert mot["reflected_damping"]["provenance"] == ["derived"] * 6
    assert mot["reflected_inertia"]["values"] == pytest.approx(m.Jm / m.r ** 2, rel=1e-15)


def test_parameter_dict_urdf_and_continuous(urdf_arm, kinova):
    d = parameter_dict(urdf_arm)
    json.dumps(d, allow_nan=False)
    assert d["urdf"] == urdf_arm.arm.urdf_path
    assert d["locked_joints"] == [
        {"name": "panda_joint7", "type": "revolute", "value": 0.5, "unit": "rad", "welded_to": "panda_joint6",
         "given_in_study": True},
        {"name": "panda_finger_joint1", "type": "prismatic", "value": 0.0, "unit": "m", "welded_to": "panda_joint6",
         "given_in_study": False},
        {"name": "panda_finger_joint2", "type": "prismatic", "value": 0.0, "unit": "m", "welded_to": "panda_joint6",
         "given_in_study": False}]
    mot = d["motors"]
    assert mot["encoder_counts"]["values"] == [4096] * 6 and mot["I_max"]["unit"] == "A"
    assert mot["gear_ratio"]["provenance"] == ["datasheet"] * 6      # from r's labels
    assert mot["Jm"]["provenance"] == ["derived"] * 6                # unlabelled
    k = parameter_dict(kinova)
    json.dumps(k, allow_nan=False)
    cont = [n for n, c in zip(kinova.arm.joint_names, kinova.arm.continuous) if c]
    assert k["continuous_joints"] == cont and len(cont) == 3
    for pair, c in zip(k["joint_limits_rad"], kinova.arm.continuous):
        assert (pair == [None, None]) if c else all(isinstance(v, float) for v in pair)
