"""Reading real robots' URDF files: the kinematic tree, locked joints, transmissions.

A URDF of a real arm usually holds more than the arm: a gripper (prismatic or
revolute fingers), fixed tool and camera frames, ``<transmission>`` blocks
(ros_control), ``<gazebo>`` and ``<sensor>`` elements, sometimes a second arm, a
head or a mobile base. This module reads only what the dynamics need:

* the kinematic joints are the ``<joint>`` elements directly under ``<robot>``;
  ``<joint>`` elements inside ``<transmission>``, ``<gazebo>`` or any other
  element, and elements of other XML namespaces, are never taken for them;
* ``<transmission>`` blocks give, where present, the ``<mechanicalReduction>`` of
  a joint (used by ``dfl init --urdf`` as that joint's gear ratio);
* meshes are never loaded (``package://`` paths do not matter).

:func:`build_reduced_model` then builds the full pinocchio model and a reduced
one (``pinocchio.buildReducedModel``) in which every joint that is not listed is
welded at a chosen configuration; the listed joints, revolute or continuous,
must lie on one chain of the tree (base to tip, in that order) and each becomes
one angle. Continuous joints are built as revolute joints without position
limits (their limits are ``[-inf, inf]``).

The arms of pinocchio's ``example-robot-data`` package are addressed as
``example-robot-data:<folder>/<file>.urdf`` (see :func:`resolve_urdf_path`).
"""

from __future__ import annotations

import difflib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence, overload

import numpy as np

__all__ = ["UrdfError", "UrdfJoint", "UrdfTree", "read_urdf", "parse_urdf", "build_reduced_model",
           "resolve_urdf_path", "example_robot_data_dir", "EXAMPLE_ROBOT_DATA_PREFIX", "LockedJoint",
           "default_lock_value"]

#: Prefix of a URDF path inside the ``example-robot-data`` package.
EXAMPLE_ROBOT_DATA_PREFIX = "example-robot-data:"

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_ACTUATED = ("revolute", "continuous")


class UrdfError(ValueError):
    """An unusable URDF or joint selection. ``field`` is the ``[robot]`` key it concerns:
    ``"urdf"``, ``"joints"``, ``"locked"`` or ``"locked.<joint>"``."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(message)

    def __reduce__(self):
        # pickled by its arguments, as StudyError (the default, by ``args``, loses ``field``)
        return type(self), (self.field, str(self))


@dataclass(frozen=True)
class UrdfJoint:
    """One kinematic joint of a URDF (lengths m, angles rad).

    ``lower``/``upper`` are the ``<limit>`` values (None where absent; continuous
    joints have none that count); ``reduction`` is the ``<mechanicalReduction>``
    of a ``<transmission>`` naming this joint, None without one; ``mimic`` the
    ``<mimic joint multiplier offset>`` (value = multiplier * that joint's + offset).
    """

    name: str
    type: str
    parent: str
    child: str
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    reduction: float | None = None
    #: ``(joint, multiplier, offset)`` of a ``<mimic>`` element, None without one.
    mimic: tuple[str, float, float] | None = None


@dataclass(frozen=True)
class LockedJoint:
    """A joint welded in the reduced model: its name, URDF type, value (rad or m;
    None for floating/planar joints, welded at their neutral placement), the
    listed joint whose body now carries its links (None: the fixed base), and
    whether the value was given in the study."""

    name: str
    type: str
    value: float | None
    welded_to: str | None
    given: bool


@dataclass
class UrdfTree:
    """The kinematic part of a URDF: joints in file order, the root link, the reductions."""

    name: str
    root: ET.Element
    joints: dict[str, UrdfJoint] = field(default_factory=dict)
    root_link: str = ""

    def movable(self) -> list[str]:
        """Names of the joints that are not fixed, in file order."""
        return [n for n, j in self.joints.items() if j.type != "fixed"]

    def children(self) -> dict[str, list[str]]:
        """Link name -> names of the joints whose parent it is (file order)."""
        out: dict[str, list[str]] = {}
        for j in self.joints.values():
            out.setdefault(j.parent, []).append(j.name)
        return out

    def path_to(self, joint: str) -> list[str]:
        """Joint names from the root down to ``joint`` (inclusive)."""
        by_child = {j.child: j for j in self.joints.values()}
        out = [joint]
        link = self.joints[joint].parent
        while link in by_child:
            out.append(by_child[link].name)
            link = by_child[link].parent
        return out[::-1]

    def longest_revolute_chain(self) -> list[str]:
        """The root-to-leaf path with the most revolute/continuous joints; those joints, base first.

        Ties go to the first path in file order. Other movable joints on the path
        (a linear axis, say) are not part of it: they would be locked.
        """
        kids = self.children()
        best: list[str] = []

        def walk(link: str, acc: list[str]) -> None:
            nonlocal best
            names = kids.get(link, [])
            if not names and len(acc) > len(best):
                best = list(acc)
            for name in names:
                j = self.joints[name]
                walk(j.child, acc + [name] if j.type in _ACTUATED else acc)
        walk(self.root_link, [])
        return best

    def suggest(self, name: str) -> str:
        """``"; did you mean 'x'?"`` for the closest joint name, or ``""``."""
        guess = difflib.get_close_matches(name, list(self.joints), n=1, cutoff=0.5)
        return f"; did you mean {guess[0]!r}?" if guess else ""


def example_robot_data_dir() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` package.

    Raises
    ------
    UrdfError
        The package is not installed.
    """
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise UrdfError("urdf", "the built-in arms need the package example-robot-data "
                                "(pip install example-robot-data)") from None
    for rel in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(rel)))
        if path.is_dir():
            return path
    raise UrdfError("urdf", f"example-robot-data {dist.version} is installed but its robots folder was not "
                            f"found under {dist.locate_file('')}")


def resolve_urdf_path(path: str | Path, base_dir: str | Path = ".") -> Path:
    """The file a study's ``urdf`` value names.

    ``"example-robot-data:panda_description/urdf/panda.urdf"`` is a file of the
    installed ``example-robot-data`` package; any other value is a path relative
    to ``base_dir`` (or absolute).
    """
    text = str(path)
    if text.startswith(EXAMPLE_ROBOT_DATA_PREFIX):
        return example_robot_data_dir() / text[len(EXAMPLE_ROBOT_DATA_PREFIX):]
    return Path(base_dir) / text


@overload
def _float(value: None, what: str) -> None: ...
@overload
def _float(value: str, what: str) -> float: ...
@overload
def _float(value: str | None, what: str) -> float | None: ...
def _float(value: str | None, what: str) -> float | None:
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        raise UrdfError("urdf", f"{what} must be a number, got {value!r}") from None


def parse_urdf(text: str, where: str = "<string>") -> UrdfTree:
    """Read the kinematic joints and the transmissions' reductions of a URDF text.

    Only ``<joint>`` elements that are direct children of ``<robot>`` are joints;
    everything else (``<transmission>``, ``<gazebo>``, ``<sensor>``, other XML
    namespaces) is ignored apart from the transmissions' ``<mechanicalReduction>``.

    Raises
    ------
    UrdfError
        Not XML, no ``<robot>``, a joint without name/type/parent/child, an unknown
        joint type, or non-numeric limits.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError("urdf", f"URDF file {where} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError("urdf", f"URDF file {where}: the root element must be <robot>, got <{root.tag}>")
    tree = UrdfTree(name=root.get("name") or "", root=root)
    reductions: dict[str, float] = {}
    for tr in root.findall("transmission"):
        value = None
        for red in tr.iter("mechanicalReduction"):  # ROS 1 (<actuator>) and old (direct child) layouts
            if red.text and red.text.strip():
                value = _float(red.text.strip(), f"URDF {where}: <transmission {tr.get('name')!r}> "
                                                 "<mechanicalReduction>")
                break
        for j in tr.findall("joint"):
            jname = j.get("name")
            if jname and value is not None:
                reductions[jname] = value
    children_links = set()
    for el in root.findall("joint"):
        name, jtype = el.get("name"), el.get("type")
        parent, child = el.find("parent"), el.find("child")
        parent_link = None if parent is None else parent.get("link")
        child_link = None if child is None else child.get("link")
        if not name:
            raise UrdfError("urdf", f"URDF file {where}: a <joint> has no name")
        if jtype not in _JOINT_TYPES:
            raise UrdfError("urdf", f"URDF joint {name!r} in {where} is of type {jtype!r}; URDF joint types are "
                                    f"{', '.join(_JOINT_TYPES)}")
        if not parent_link or not child_link:
            raise UrdfError("urdf", f"URDF joint {name!r} in {where} needs <parent link> and <child link>")
        if name in tree.joints:
            raise UrdfError("urdf", f"URDF file {where} has two joints named {name!r}")
        lim = el.find("limit")
        get = (lambda k: None) if lim is None else lim.get
        what = f"URDF joint {name!r} in {where}: <limit"
        lower, upper = _float(get("lower"), f"{what} lower>"), _float(get("upper"), f"{what} upper>")
        if jtype == "continuous":
            lower = upper = None
        mimic = None
        mel = el.find("mimic")
        mimic_joint = None if mel is None else mel.get("joint")
        if mel is not None and mimic_joint:
            mimic = (mimic_joint, _float(mel.get("multiplier", "1"), f"URDF joint {name!r}: <mimic multiplier>"),
                     _float(mel.get("offset", "0"), f"URDF joint {name!r}: <mimic offset>"))
        tree.joints[name] = UrdfJoint(name, jtype, parent_link, child_link, lower, upper,
                                      _float(get("effort"), f"{what} effort>"),
                                      _float(get("velocity"), f"{what} velocity>"), reductions.get(name), mimic)
        children_links.add(child_link)
    links = [el.get("name", "") for el in root.findall("link")]
    roots = [name for name in links if name not in children_links]
    tree.root_link = roots[0] if roots else (links[0] if links else "")
    return tree


def read_urdf(path: str | Path) -> UrdfTree:
    """:func:`parse_urdf` of a file."""
    path = Path(path)
    if not path.is_file():
        raise UrdfError("urdf", f"URDF file not found: {path}")
    return parse_urdf(path.read_text(), str(path))


def default_lock_value(joint: UrdfJoint) -> float:
    """Where an unlisted 1-DoF joint is locked by default: 0 if 0 is within its limits
    (or it has none), else the middle of its limits (rad or m)."""
    lo, hi = joint.lower, joint.upper
    if lo is None or hi is None or joint.type == "continuous" or lo <= 0.0 <= hi:
        return 0.0
    return 0.5 * (lo + hi)


def build_reduced_model(tree: UrdfTree, joints: Sequence[str] | None = None,
                        locked: Mapping[str, float] | None = None, where: str = "the URDF"):
    """Build the pinocchio model of ``joints`` with every other joint welded.

    Parameters
    ----------
    tree : UrdfTree
        From :func:`read_urdf` / :func:`parse_urdf`.
    joints : sequence of str, optional
        The controlled joints, base first, each revolute or continuous, all on one
        chain of the tree. Default: every movable joint (then all of them must be
        revolute or continuous and form one chain).
    locked : mapping of str to float, optional
        Configuration of unlisted joints, rad (revolute, continuous) or m
        (prismatic). A joint not given that mimics a locked joint (``<mimic>``) follows it
        (``multiplier * value + offset``, e.g. a gripper's second finger); the
        others are locked at :func:`default_lock_value`. Floating and planar joints
        are always locked at their neutral placement.
    where : str
        How to name the file in messages.

    Returns
    -------
    model : pinocchio.Model
        One revolute joint per listed joint, in the listed order; the links of
        locked joints are welded (mass and inertia included) to their parents.
    continuous : ndarray of bool, shape (n,)
        True for joints that were continuous in the URDF (no position limits).
    locked_joints : tuple of LockedJoint
        Every welded movable joint, in file order.

    Raises
    ------
    UrdfError
        Naming the joint: unknown names (with a "did you mean"), a listed joint
        that is prismatic/floating/planar/fixed, listed joints off one chain or out
        of base-to-tip order, ``locked`` naming a listed or an unknown joint, or a
        locked value that is not a finite number or outside the joint's limits.
    """
    import pinocchio as pin

    movable = tree.movable()
    explicit = joints is not None
    if joints is None:
        joints = movable
        bad = [n for n in joints if tree.joints[n].type not in _ACTUATED]
        if bad:
            j = tree.joints[bad[0]]
            raise UrdfError("urdf", f"URDF joint {j.name!r} in {where} is of type {j.type!r}: only revolute and "
                                    "continuous joints can be controlled; list the arm's joints in "
                                    "robot.joints and the others are locked")
    joints = list(joints)
    key = "joints" if explicit else "urdf"
    if not joints:
        raise UrdfError(key, f"no joint to control: list at least one revolute joint of {where}")
    for name in joints:
        if name not in tree.joints:
            raise UrdfError(key, f"joint {name!r} is not a joint of {where}{tree.suggest(name)} "
                                 f"(revolute/continuous joints: "
                                 f"{[n for n in movable if tree.joints[n].type in _ACTUATED]})")
        j = tree.joints[name]
        if j.type not in _ACTUATED:
            raise UrdfError(key, f"joint {name!r} of {where} is of type {j.type!r}: only revolute and continuous "
                                 "joints can be controlled (an unlisted joint of any type is locked)")
    if len(set(joints)) != len(joints):
        dup = next(n for n in joints if joints.count(n) > 1)
        raise UrdfError(key, f"joint {dup!r} is listed twice")
    # one chain: every listed joint is on the path from the root to the last one
    paths = {n: tree.path_to(n) for n in joints}
    tip = max(joints, key=lambda n: len(paths[n]))
    off = [n for n in joints if n not in paths[tip]]
    hint = "" if explicit else " (these are all the movable joints of the file: list one chain in robot.joints)"
    if off:
        raise UrdfError(key, f"the listed joints do not form one chain: {off[0]!r} is not on the path from the "
                             f"base to {tip!r} ({' -> '.join(paths[tip])}){hint}")
    order = [n for n in paths[tip] if n in joints]
    if order != joints:
        raise UrdfError(key, f"list the joints in chain order from the base: {order}, got {joints}")
    locked = dict(locked or {})
    for name, value in locked.items():
        if name not in tree.joints:
            raise UrdfError("locked", f"locked joint {name!r} is not a joint of {where}{tree.suggest(name)}")
        j = tree.joints[name]
        if name in joints:
            raise UrdfError("locked", f"joint {name!r} is listed in robot.joints (controlled), so it cannot be "
                                      "locked; remove it from one of the two")
        if j.type == "fixed":
            raise UrdfError("locked", f"joint {name!r} is fixed in {where}: there is nothing to lock")
        if j.type in ("floating", "planar"):
            raise UrdfError("locked", f"joint {name!r} is {j.type}: it is locked at its neutral placement; "
                                      "remove it from robot.locked")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UrdfError(f"locked.{name}", f"must be a finite number (rad or m), got {value!r}")
        unit = "m" if j.type == "prismatic" else "rad"
        if j.lower is not None and j.upper is not None and not j.lower <= value <= j.upper:
            raise UrdfError(f"locked.{name}", f"{value:g} {unit} is outside the joint's URDF limits "
                                              f"[{j.lower:g}, {j.upper:g}] {unit}")

    # Continuous joints that are controlled become revolute (one angle); limits are set later.
    root = ET.fromstring(ET.tostring(tree.root))
    link_names = {el.get("name") for el in root.findall("link")}
    pin_name = {}  # URDF joint name -> name in the pinocchio model
    for el in root.findall("joint"):
        el_name = el.get("name", "")  # parse_urdf has checked that every joint has a name
        pin_name[el_name] = el_name
        if el_name not in joints and el_name in link_names:
            # pinocchio's buildReducedModel looks the joint's frame up by name alone and
            # refuses a joint named like a link (SO-100's "gripper"): rename the copy.
            pin_name[el_name] = f"{el_name}__locked_joint"
            el.set("name", pin_name[el_name])
        if el.get("name") in joints and el.get("type") == "continuous":
            el.set("type", "revolute")
            lim = el.find("limit")
            if lim is None:
                lim = ET.SubElement(el, "limit")
            lim.set("lower", "-3.141592653589793")
            lim.set("upper", "3.141592653589793")
            lim.set("effort", lim.get("effort", "0"))
            lim.set("velocity", lim.get("velocity", "0"))
    # Geometry is never loaded: pinocchio's model builder reads kinematics and inertia only.
    full = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    q_ref = pin.neutral(full)
    lock_ids, locked_joints = [], []
    listed_ids = {full.getJointId(n) for n in joints}
    for name in movable:
        if name in joints:
            continue
        jid = full.getJointId(pin_name[name])
        if jid >= full.njoints:
            raise UrdfError("urdf", f"pinocchio did not build joint {name!r} of {where}")
        j = tree.joints[name]
        lock_value: float | None = None
        if j.type not in ("floating", "planar"):
            lock_value = float(locked[name]) if name in locked else default_lock_value(j)
            src = j.mimic and tree.joints.get(j.mimic[0])
            if name not in locked and j.mimic and src and src.name in locked and src.name not in joints:
                lock_value = j.mimic[1] * float(locked[src.name]) + j.mimic[2]
            iq, nq = full.idx_qs[jid], full.nqs[jid]
            if nq == 1:
                q_ref[iq] = lock_value
            else:  # continuous: (cos, sin)
                q_ref[iq:iq + 2] = [math.cos(lock_value), math.sin(lock_value)]
        lock_ids.append(jid)
        parent = full.parents[jid]
        while parent != 0 and parent not in listed_ids:
            parent = full.parents[parent]
        locked_joints.append(LockedJoint(name, j.type, lock_value, full.names[parent] if parent else None,
                                         name in locked))
    model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
    names = list(model.names[1:])
    if names != joints:  # cannot happen for one chain; a guard for the state order
        raise UrdfError(key, f"the reduced model's joints {names} differ from the listed ones {joints}")
    continuous = np.array([tree.joints[n].type == "continuous" for n in joints], dtype=bool)
    return model, continuous, tuple(locked_joints)
