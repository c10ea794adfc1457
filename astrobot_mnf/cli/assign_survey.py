"""``astrobot-mnf assign`` for survey fields: calibration minimums, exposures, RA/Dec.

The options and the report of :func:`astrobot_mnf.assignment.survey_run.assign_survey`;
``assign`` takes this path when the catalog has a target type, a priority or
visits, or a minimum or several exposures are asked for (``docs/survey.md``).
"""

from __future__ import annotations

from pathlib import Path

from astrobot_mnf.errors import InputError


def add_survey_options(p) -> None:
    """``--min-sky`` ... ``--exposures``, ``--best-effort``, ``--center``, ``--position-angle``."""
    g = p.add_argument_group("survey fields")
    g.add_argument(
        "--exposures", type=int, default=1, help="configurations of the field (default 1)"
    )
    for name, what in (("sky", "sky"), ("standards", "standard-star")):
        g.add_argument(
            f"--min-{name}",
            type=int,
            default=0,
            metavar="N",
            help=f"least {what} targets in the field, every exposure",
        )
        g.add_argument(
            f"--min-{name}-per-region",
            type=int,
            default=0,
            metavar="N",
            help=f"least {what} targets in each region of the layout, every exposure",
        )
    g.add_argument(
        "--moves",
        action="store_true",
        help="also plan the moves between consecutive exposures directly (run --direct's "
        "planner) and report their motion time",
    )
    g.add_argument(
        "--best-effort",
        action="store_true",
        help="assign even when a calibration minimum cannot be met (least shortfall)",
    )
    g.add_argument(
        "--center",
        nargs=2,
        type=float,
        metavar=("RA", "DEC"),
        help="field centre (deg) of an RA/Dec catalog",
    )
    g.add_argument(
        "--position-angle",
        type=float,
        default=0.0,
        metavar="PA",
        help="deg: North PA counter-clockwise from the focal-plane +y axis (default 0)",
    )


def requirements(args):
    """The :class:`~astrobot_mnf.assignment.survey_model.Requirements` of the options."""
    from astrobot_mnf.assignment.survey_model import Requirements

    for opt in (
        "exposures",
        "min_sky",
        "min_standards",
        "min_sky_per_region",
        "min_standards_per_region",
    ):
        value, least = getattr(args, opt), 1 if opt == "exposures" else 0
        if value < least:
            raise InputError(f"--{opt.replace('_', '-')}: must be >= {least}, got {value}")
    if args.moves and args.exposures < 2:
        raise InputError(f"--moves: needs --exposures 2 or more, got {args.exposures}")
    return Requirements(
        exposures=args.exposures,
        min_sky=args.min_sky,
        min_standards=args.min_standards,
        min_sky_per_region=args.min_sky_per_region,
        min_standards_per_region=args.min_standards_per_region,
        best_effort=args.best_effort,
    )


def is_survey(catalog, req) -> bool:
    """Whether ``assign`` takes the survey path."""
    asks = req.exposures > 1 or req.min_sky or req.min_standards
    return bool(asks or req.min_sky_per_region or req.min_standards_per_region or catalog.survey)


def on_focal_plane(args, catalog, layout):
    """The catalog in mm: an RA/Dec catalog projected with ``--center``/``--position-angle``."""
    if catalog.radec is None:
        if args.center is not None:
            raise InputError("--center: the catalog is in focal-plane x, y (mm), not RA/Dec")
        return catalog
    if args.center is None:
        raise InputError(
            "the catalog is in RA/Dec: give the field centre with --center RA DEC", args.catalog
        )
    from astrobot_mnf.assignment.sky import project_catalog

    return project_catalog(catalog, layout, args.center, args.position_angle)


def check_plan_dir(args, inputs) -> None:
    """``-o DIR`` of several exposures: a directory; existing files replaced only as usual."""
    from astrobot_mnf.assignment.survey_run import exposure_name
    from astrobot_mnf.cli.outputs import (
        JSON_SUFFIXES,
        TARGET_SUFFIXES,
        check_output,
        check_output_dir,
        is_targets_file,
    )

    if args.plot:
        raise InputError("--plot: draws one exposure; not available with --exposures > 1")
    d = check_output_dir(args.output, "-o", inputs)
    if d.is_dir():
        for e in range(args.exposures):
            check_output(
                d / exposure_name(e),
                "-o",
                TARGET_SUFFIXES,
                inputs,
                args.force,
                replaceable=is_targets_file,
            )
        check_output(
            d / "summary.json", "-o", JSON_SUFFIXES, inputs, args.force, replaceable=_is_summary
        )


def _is_summary(path) -> bool:
    import json

    try:
        return "exposures_planned" in json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return False


def run_survey(args, model, catalog, req, config, run_config) -> int:
    """Solve, plan, write and report a survey field; exit 2 for unmet minimums."""
    from astrobot_mnf.assignment.output import write_targets
    from astrobot_mnf.assignment.survey import CalibrationError
    from astrobot_mnf.assignment.survey_run import assign_survey, write_plan
    from astrobot_mnf.cli.common import finite_json, print_json

    if args.plot:
        raise InputError(
            "--plot: not available for survey fields (types, priorities, visits, minimums)"
        )
    result = assign_survey(model, catalog, req, config, run_config)
    s = result.summary()
    if args.moves and len(result.loops) > 1:
        from astrobot_mnf import progress
        from astrobot_mnf.assignment.survey_moves import plan_moves
        from astrobot_mnf.coordination import RunConfig

        progress.stage("planning the moves between the exposures (direct, no fold)")
        s["moves"] = plan_moves(result, run_config or RunConfig())
    if req.exposures > 1:
        paths = write_plan(result, args.output, finite_json(s))
    else:
        write_targets(result.problem, result.choices[0], args.output)
        paths = [Path(args.output)]
    s["output"] = [str(p) for p in paths]
    if args.json:
        print_json(finite_json(s))
    else:
        _print(model.layout, s, args.output, req)
    unmet = s["unmet"]
    if unmet and not req.best_effort:
        lack = "; ".join(_lack(r, req.exposures) for r in unmet)
        raise CalibrationError(f"after planning, calibration minimums are not met: {lack}")
    return 0


def _lack(r: dict, k: int) -> str:
    from astrobot_mnf.assignment.survey_model import WHOLE_FIELD

    where = "the field" if r["region"] == WHOLE_FIELD else f"region {r['region']!r}"
    exp = f"exposure {r['exposure']}: " if k > 1 else ""
    return f"{exp}{where} lacks {r['need'] - r['have']} {r['type']} ({r['have']} of {r['need']})"


def _print(layout, s: dict, output: str, req) -> None:
    from astrobot_mnf.cli.common import number_or_na

    print(f"layout      {layout.name or '?'}: {s['robots']} robots")
    print(f"catalog     {s['catalog']} targets, {s['reachable']} reachable")
    for c in s["classes"]:
        gap, bound = number_or_na(c["gap"], ".2%"), number_or_na(c["upper_bound"], ".6g")
        print(
            f"class {c['priority']:<5} completed weight {c['weight']:g} "
            f"(bound {bound}, gap {gap}, {c['status']})"
        )
    print(f"completed   {s['completed']} targets ({s['completed_science']} science)")
    unmet = s["unmet"]
    need = f"{len(s['calibration'])} minimum(s)"
    state = f"every one of {need} met" if not unmet else f"{len(unmet)} of {need} unmet"
    print(f"calibration {state}")
    for e in s["exposures"]:
        comp = e["planned_completeness"]
        plan = (
            "not planned"
            if comp is None
            else f"planned {comp:.2%} in {e['rounds']} round(s), {e['collisions']} collisions"
        )
        print(
            f"exposure {e['exposure']:<2} {e['assigned']} assigned ({e['sky']} sky, "
            f"{e['standard']} standard), {plan}"
        )
    for m in s.get("moves", []):
        print(
            f"move {m['from']}->{m['to']}    direct {m['direct_motion_s']:.1f} s (via the fold "
            f"{m['via_fold_motion_s']:.1f} s, lower bound {m['lower_bound_s']:.1f} s), "
            f"{m['reached']}/{m['assigned']} reached, {m['collisions']} collisions"
        )
    print(f"wall time   {s['wall_s']:.2f} s")
    print(f"plan        {output}")
