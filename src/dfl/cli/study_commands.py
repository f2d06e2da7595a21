"""``dfl info``, ``dfl init`` and ``dfl validate``: a robot's parameter table, a study-file template, a check."""

from __future__ import annotations

import sys

__all__: list[str] = []


# ----------------------------------------------------------------------------- info
def _add_info(sub) -> None:
    p = sub.add_parser("info", help="print a robot's parameter table (units, sources)",
                       description="Print the full parameter table of a built-in robot or of a study file's "
                                   "robot and motors, with units and source/assumed labels.")
    p.add_argument("robot", nargs="?", default="puma560", help="built-in robot name (default: puma560)")
    p.add_argument("--config", metavar="STUDY.toml", help="take the robot and motors from a study file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    p.add_argument("--list", action="store_true", help="name the built-in robots and exit")
    p.set_defaults(func=_run_info)


def _run_info(args) -> int:
    from ..report.tables import parameter_table, parameter_dict
    from ..study import BUILTIN_ROBOTS, builtin_robot_list, builtin_study_path, load_study

    if args.list:
        rows = builtin_robot_list()
        if args.json:
            import json
            print(json.dumps(rows, indent=2))
        else:
            width = max(len(r["name"]) for r in rows)
            for r in rows:
                print(f"{r['name'].ljust(width)}  {r['description']} ({r['n_joints']} joints; {r['source']})")
        return 0
    if not args.config and args.robot not in BUILTIN_ROBOTS:
        import difflib
        guess = difflib.get_close_matches(args.robot, BUILTIN_ROBOTS, n=1)
        hint = f"; did you mean {guess[0]!r}?" if guess else ""
        print(f"dfl info: error: unknown built-in robot {args.robot!r}{hint} (available: "
              f"{', '.join(BUILTIN_ROBOTS)}; see dfl info --list)", file=sys.stderr)
        return 2
    study = load_study(args.config) if args.config else load_study(builtin_study_path(args.robot))
    plant = study.plant()
    if args.json:
        import json
        print(json.dumps(parameter_dict(plant), indent=2))
    else:
        print(parameter_table(plant, table_has_coulomb=study.has_coulomb_friction))
    return 0


# ----------------------------------------------------------------------------- init
def _add_init(sub) -> None:
    p = sub.add_parser("init", help="write a commented study-file template",
                       description="Write a fully commented study file (the paper's scenario on the built-in "
                                   "PUMA 560, with every other option shown in comments) to start your own "
                                   "study; with --urdf, a study for that URDF arm (its joints and limits, "
                                   "a motor table of labelled placeholders). Never overwrites an existing "
                                   "file unless --force.")
    p.add_argument("path", nargs="?", default="study.toml", metavar="PATH",
                   help="file to write (its name ends in .toml), or an existing folder for PATH/study.toml "
                        "(default: study.toml)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.add_argument("--urdf", metavar="FILE", help="write a study for this URDF arm instead of the template")
    p.add_argument("--joints", nargs="+", metavar="NAME",
                   help="with --urdf: the joints to control, base first (default: the longest chain of "
                        "revolute/continuous joints from the root); the others are locked")
    p.add_argument("--sweep", action="store_true",
                   help="add a commented [sweep] section (robustness Monte Carlo for `dfl sweep`)")
    p.set_defaults(func=_run_init)


def _run_init(args) -> int:
    from pathlib import Path

    from ..study import write_template
    from ..study.template import template_target

    text = None
    if args.joints and not args.urdf:
        print("dfl init: error: --joints is only used with --urdf", file=sys.stderr)
        return 2
    target = template_target(args.path)         # ValueError (exit code 2) before any work
    if args.urdf:
        from ..models.urdf import EXAMPLE_ROBOT_DATA_PREFIX, UrdfError, read_urdf, resolve_urdf_path
        from ..urdf_study import relative_urdf_path, urdf_study_text
        try:
            tree = read_urdf(resolve_urdf_path(args.urdf))
            value = (args.urdf if args.urdf.startswith(EXAMPLE_ROBOT_DATA_PREFIX)
                     else relative_urdf_path(Path(args.urdf), target))
            text = urdf_study_text(tree, value, args.joints)
        except UrdfError as exc:
            key = "--joints" if exc.field == "joints" else "--urdf"
            print(f"dfl init: error: {key}: {exc}", file=sys.stderr)
            return 2
    if args.sweep:
        from ..study import template_text
        from ..sweep.spec import sweep_section_text
        text = (template_text() if text is None else text) + sweep_section_text()
    try:
        path = write_template(target, force=args.force, text=text)
    except OSError as exc:  # exists (without --force), missing folder, no permission
        print(f"dfl init: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}; edit it, then run: dfl validate {path}")
    return 0


# ----------------------------------------------------------------------------- validate
def _add_validate(sub) -> None:
    p = sub.add_parser("validate", help="check a study file without running anything",
                       description="Load and check a study file (every section, the joint limits along the "
                                   "trajectory, a trajectory CSV) without designing or simulating; print a short "
                                   "summary and notes on what the study will probably not do as meant (a motion "
                                   "that needs more than V_max, joint limits beyond a turn), or the error naming "
                                   "the key path (exit code 2).")
    p.add_argument("config", metavar="STUDY.toml", help="the study file")
    p.set_defaults(func=_run_validate)


def _run_validate(args) -> int:
    from ..study import load_study

    from ..study.advice import study_advisories

    study = load_study(args.config).check()  # StudyError (a ValueError) -> exit code 2 in main()
    print(f"{args.config}: valid")
    print(study.summary())
    for note in study_advisories(study):
        print(f"note: {note}")
    return 0
