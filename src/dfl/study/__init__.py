"""Study files: one TOML file describes robot, motors, design, trajectory and simulation.

The file is read with :mod:`tomllib` and validated before anything runs: the pydantic
schema (:mod:`dfl.study.schema`) checks structure and types (unknown keys are errors
with a "did you mean" suggestion) and each section's values (signs, NaN, array lengths,
which keys go together), then :class:`Study` checks what needs the robot or several
sections (joint counts, joint limits along the trajectory, CSV contents), with messages
that name the key path, for example ``motors.R[3]: must be > 0 ohm, got -1``.

Sections (all SI; units are in the key names or in :func:`reference_markdown`):

``[study]``       name and description
``[robot]``       ``builtin = "puma560"``, or ``urdf = "arm.urdf"`` (+ ``joints``), or a ``[[robot.dh]]`` table
``[motors]``      per-joint motor and gear constants (one value for all joints or one per joint)
``[design]``      the gains (LQR ``q1``/``rho``, or ``Kp``/``Kd``, or ``wn_rad_s``/``zeta``), ``Ts_s``, methods, delays
``[trajectory]``  ``kind = "quintic" | "via_points" | "sinusoid" | "csv"`` and its parameters
``[simulation]``  duration, velocity source, encoder quantization, ``[simulation.mismatch]``

Every section but ``[robot]`` may be omitted; the defaults are the paper's
scenario (docs/method.md) and equal :class:`dfl.design.pipeline.DesignSpec`'s defaults:
LQR ``q1/rho = 1e6``, factor range 10..20, ``Ts = 0.01 s``, the paper's Tustin and
prewarped Tustin (20 rad/s) next to backward and filtered Tustin, delays 0 and 1
sample, a quintic move 0 -> 0.7 rad in 1.0 s, 2.0 s simulated (Tustin, no delay,
sampled velocity, no mismatch).

The built-in PUMA 560 is itself a study file shipped in the package
(``dfl/data/puma560.toml``); ``[robot] builtin = "puma560"`` reuses its robot
and, when ``[motors]`` is absent, its motors.

Typical use::

    study = load_study("my_arm.toml")      # raises StudyError naming the key path
    plant = study.plant()
    spec = study.design_spec()             # dfl.design.pipeline.DesignSpec
    traj = study.trajectory()              # checked against the joint limits
    opts = study.simulation_options()      # SimulationOptions (simulate kwargs)

One job per module: :mod:`~dfl.study.fields` and :mod:`~dfl.study.schema` (the schema and
each section's value checks, :mod:`~dfl.study.sweep_schema` for ``[sweep]``),
:mod:`~dfl.study.errors` (pydantic's errors as :class:`StudyError`),
:mod:`~dfl.study.checks` (the value-check primitives), :mod:`~dfl.study.builtins` and
:mod:`~dfl.study.load` (reading), :mod:`~dfl.study.build` (:class:`Study`: the checks
across sections and the library objects), :mod:`~dfl.study.options`
(:class:`SimulationOptions`), :mod:`~dfl.study.sweep_check` (validating ``[sweep]``),
:mod:`~dfl.study.template` (``dfl init``), :mod:`~dfl.study.reference` (the generated
reference).
"""

from ..models.motors import COULOMB_VELOCITY_BAND_RAD_S
from .build import Study
from .builtins import _BUILTIN_CACHE, _builtin_schema, _validate_schema, builtin_robot_list, builtin_study_path
from .checks import _all_numbers, _check_method, _finite, _per_joint, _scalar
from .errors import StudyError, _translate
from .fields import Number, PerJoint, _extra, _f
from .errors import _model_in
from .load import build_study, load_study, parse_study
from .options import SimulationOptions
from .reference import _SECTIONS, _SWEEP_SECTIONS, reference_markdown
from .schema import (BUILTIN_ROBOTS, TRAJECTORY_KINDS, VELOCITY_SOURCES, DesignSection, DHRow, MismatchSection,
                     MotorsSection, RobotSection, SimulationSection, StudyMeta, StudySchema, TrajectorySection)
from .template import template_text, write_template

__all__ = ["StudyError", "Study", "RobotSection", "MotorsSection", "DesignSection", "TrajectorySection",
           "SimulationSection", "MismatchSection", "SimulationOptions", "load_study", "parse_study",
           "builtin_study_path", "template_text", "write_template", "reference_markdown", "BUILTIN_ROBOTS",
           "TRAJECTORY_KINDS", "VELOCITY_SOURCES", "builtin_robot_list"]

# the names below are not public; they are kept importable from dfl.study for the callers that use them
_INTERNAL = (COULOMB_VELOCITY_BAND_RAD_S, _BUILTIN_CACHE, _builtin_schema, _validate_schema, _all_numbers,
             _check_method, _finite, _per_joint, _scalar, _translate, Number, PerJoint, _extra, _f, _model_in,
             build_study, _SECTIONS, _SWEEP_SECTIONS, DHRow, StudyMeta, StudySchema)
