"""``astrobot-mnf layout``: generate, inspect and export focal-plane layouts."""

from __future__ import annotations

import argparse
import time

from astrobot_mnf.cli.common import print_json, read_layout
from astrobot_mnf.cli.outputs import JSON_SUFFIXES, add_force_option, check_output, guarded_write
from astrobot_mnf.errors import InputError
from astrobot_mnf.kinematics import patrol_radii
from astrobot_mnf.layout import (
    GEOMETRIES,
    PITCHES,
    PRESETS,
    HexSpec,
    Layout,
    RobotGeometry,
    generate_hex,
    preset_layout,
    save_layout,
)
from astrobot_mnf.layout.checks import check_start
from astrobot_mnf.layout.io import FORMAT as LAYOUT_FORMAT
from astrobot_mnf.layout.workspace import coverage
from astrobot_mnf.validation import parse_json, read_text


def register(sub) -> None:
    """Add the ``layout`` command group."""
    p = sub.add_parser(
        "layout",
        help="generate, inspect, import and export layouts",
        description="Generate, inspect, import and export focal-plane layouts.",
    )
    lsub = p.add_subparsers(dest="layout_command", metavar="ACTION", required=True)
    _register_hex(lsub)
    _register_preset_and_info(lsub)
    _register_import(lsub)


def _register_hex(lsub) -> None:
    h = lsub.add_parser(
        "hex",
        help="generate a hexagonal grid layout",
        description="Generate a hexagonal grid of two-arm robots. Arm geometry "
        "comes from --geometry and may be overridden piece by piece.",
    )
    h.add_argument("-o", "--output", required=True, help="layout JSON file to write")
    size = h.add_mutually_exclusive_group(required=True)
    size.add_argument("--rings", type=int, help="rings of robots around the centre site")
    size.add_argument("--diameter", type=float, help="keep sites within diameter/2 (mm)")
    h.add_argument(
        "--geometry",
        choices=sorted(GEOMETRIES),
        default="sdss-v",
        help="arm geometry to start from (default: sdss-v)",
    )
    h.add_argument("--pitch", type=float, help="lattice pitch, mm (default: the geometry's)")
    h.add_argument("--rotation", type=float, default=0.0, help="lattice rotation, deg")
    h.add_argument("--alpha-len", type=float, help="alpha arm length, mm")
    h.add_argument("--beta-len", type=float, help="elbow-to-fiber distance, mm")
    h.add_argument(
        "--beta-collision",
        type=float,
        nargs=3,
        metavar=("START", "END", "RADIUS"),
        help="beta capsule: start/end along the arm from the elbow and radius, mm",
    )
    h.add_argument(
        "--alpha-collision",
        type=float,
        nargs=3,
        metavar=("START", "END", "RADIUS"),
        help="alpha capsule (default: none)",
    )
    h.add_argument(
        "--fiducial-every", type=int, default=0, help="fiducial on a K-pitch sub-lattice (0: none)"
    )
    h.add_argument(
        "--fiducial-site",
        type=int,
        nargs=2,
        action="append",
        default=[],
        metavar=("Q", "R"),
        help="fiducial at axial site (q, r); repeatable",
    )
    h.add_argument(
        "--outer-fiducials",
        type=int,
        default=0,
        help="fiducial on every K-th site of the ring outside the grid (0: none)",
    )
    h.add_argument(
        "--clip-radius",
        type=float,
        help="drop sites beyond this radius (mm); also the field radius",
    )
    h.add_argument(
        "--sector",
        type=float,
        nargs=2,
        metavar=("START", "END"),
        help="keep sites with polar angle in [START, END) deg",
    )
    h.add_argument("--name", default="", help="layout name stored in the file")
    add_force_option(h)
    h.set_defaults(func=_hex)


def _register_preset_and_info(lsub) -> None:
    pr = lsub.add_parser(
        "preset",
        help="write a bundled preset (e.g. desi-5000) to a file",
        description="Generate one of the preset layouts: " + ", ".join(PRESETS),
    )
    pr.add_argument("name", choices=sorted(PRESETS))
    pr.add_argument("-o", "--output", required=True, help="layout JSON file to write")
    add_force_option(pr)
    pr.set_defaults(func=_preset)

    i = lsub.add_parser(
        "info",
        help="summarise a layout (counts, pitch, arms, coverage)",
        description="Validate a layout and print its summary.",
    )
    i.add_argument("layout", help="layout JSON file, or the name of a bundled layout")
    i.add_argument("--json", action="store_true", help="print one JSON object")
    i.add_argument(
        "--no-coverage",
        action="store_true",
        help="skip the coverage computation (faster on huge layouts)",
    )
    i.set_defaults(func=_info)


def _check_output(args: argparse.Namespace) -> None:
    # an existing file is replaced only if it is a layout (or with --force)
    check_output(args.output, "-o", JSON_SUFFIXES, force=args.force, replaceable=_is_layout_file)


def _is_layout_file(path) -> bool:
    # the bounded reader: an existing -o that is a pipe or a huge file is no layout
    try:
        return parse_json(read_text(path), str(path)).get("format") == LAYOUT_FORMAT
    except (InputError, AttributeError):
        return False


def _hex(args: argparse.Namespace) -> int:
    _check_output(args)
    base = GEOMETRIES[args.geometry]
    geom = RobotGeometry(
        alpha_len=args.alpha_len if args.alpha_len is not None else base.alpha_len,
        beta_len=args.beta_len if args.beta_len is not None else base.beta_len,
        beta_collision=tuple(args.beta_collision) if args.beta_collision else base.beta_collision,
        alpha_collision=tuple(args.alpha_collision)
        if args.alpha_collision
        else base.alpha_collision,
        alpha_limits=base.alpha_limits,
        beta_limits=base.beta_limits,
        fold=base.fold,
        fiducial_radius=base.fiducial_radius,
    )
    spec = HexSpec(
        geometry=geom,
        pitch=args.pitch if args.pitch is not None else PITCHES[args.geometry],
        rings=args.rings,
        diameter=args.diameter,
        rotation=args.rotation,
        fiducial_every=args.fiducial_every,
        fiducial_sites=tuple(tuple(s) for s in args.fiducial_site),
        outer_fiducials=args.outer_fiducials,
        clip_radius=args.clip_radius,
        sector=tuple(args.sector) if args.sector else None,
    )
    # without --name, a name from the grid's parameters: hex-sdss-v-r5, hex-moons-d300
    size = f"r{args.rings}" if args.rings is not None else f"d{args.diameter:g}"
    name = args.name or f"hex-{args.geometry}-{size}"
    t0 = time.perf_counter()
    layout = generate_hex(spec, name=name)
    _write(layout, args.output, time.perf_counter() - t0)
    return 0


def _preset(args: argparse.Namespace) -> int:
    _check_output(args)
    t0 = time.perf_counter()
    layout = preset_layout(args.name)
    _write(layout, args.output, time.perf_counter() - t0)
    return 0


def _write(layout: Layout, path: str, seconds: float) -> None:
    guarded_write(path, lambda: save_layout(layout, path))
    print(
        f"wrote {path}: {layout.n_robots} robots, {_obstacle_words(layout)} "
        f"(generated in {seconds:.2f} s)"
    )


def _obstacle_words(layout: Layout) -> str:
    kinds = layout.obstacle_kinds
    detail = ", ".join(f"{n} {k}" for k, n in kinds.items())
    return f"{len(layout.obstacles)} obstacles" + (f" ({detail})" if len(kinds) > 1 else "")


def layout_summary(layout: Layout, with_coverage: bool = True) -> dict:
    """The summary ``layout info`` prints, as a JSON-ready dictionary."""
    arr = layout.arrays
    rmin, rmax = patrol_radii(arr)

    def span(values):
        lo, hi = float(values.min()), float(values.max())
        return lo if lo == hi else [lo, hi]

    out = {
        "name": layout.name,
        "robots": layout.n_robots,
        "robots_offline": int(arr.offline.sum()),
        "robots_with_regions": int(layout.joint_regions.has.sum()),
        "obstacles": len(layout.obstacles),
        "obstacle_kinds": layout.obstacle_kinds,
        "pitch_mm": layout.estimated_pitch(),
        "field_radius_mm": layout.field_radius,
        "alpha_len_mm": span(arr.alpha_len),
        "beta_len_mm": span(arr.beta_len),
        "patrol_inner_mm": span(rmin),
        "patrol_outer_mm": span(rmax),
        "beta_collision_radius_mm": span(arr.beta_capsule[:, 2]),
        "alpha_collision": bool(arr.has_alpha_capsule.any()),
    }
    if with_coverage:
        out.update(coverage(layout).to_dict())
    return out


def _info(args: argparse.Namespace) -> int:
    layout = read_layout(args.layout)
    check_start(layout, source=args.layout)  # folded robots that collide: not a valid layout
    summary = layout_summary(layout, with_coverage=not args.no_coverage)
    if args.json:
        print_json(summary)
        return 0
    print(f"layout {layout.name or args.layout}: valid")
    for key, value in summary.items():
        if key == "coverage":
            value = ", ".join(f"{k} robots {_share(v)}" for k, v in value.items())
        elif value is None and key in _COVERAGE_MEANS:  # every robot offline
            value = "n/a"
        elif isinstance(value, float):
            value = f"{value:.4g}"
        print(f"  {key:26s} {value}")
    return 0


#: Coverage entries that are means over the online robots (None when all are offline).
_COVERAGE_MEANS = (
    "mean_multiplicity",
    "patrol_area_mean_mm2",
    "overlap_neighbours_mean",
    "overlap_fraction_mean",
)


def _share(value) -> str:
    return "n/a" if value is None else f"{value:.1%}"


# -- layout import ------------------------------------------------------------
def _register_import(lsub) -> None:
    """``layout import sdss-v|csv``: build a layout from an instrument's own tables."""
    imp = lsub.add_parser(
        "import",
        help="build a layout from an instrument's tables (sdss-v, csv)",
        description="Build a layout from an instrument's own tables; see docs/instruments.md.",
    )
    isub = imp.add_subparsers(dest="import_kind", metavar="KIND", required=True)
    sv = isub.add_parser(
        "sdss-v",
        help="the SDSS-V wok from sdss-kaiju's positionerTable/wokCoords/fiducialCoords",
        description="Import the SDSS-V focal plane from the tables in sdss-kaiju's "
        "python/kaiju/etc/ (BSD 3-Clause). Robot ids are positioner ids; angles are the "
        "instrument's own (alpha = 0 along each hole's i axis).",
    )
    sv.add_argument("--positioners", required=True, help="positionerTable.csv")
    sv.add_argument("--wok", required=True, help="wokCoords.csv")
    sv.add_argument("--fiducials", help="fiducialCoords.csv (default: no fiducials)")
    sv.add_argument("--site", help="wok to take when the tables hold several (site or wokID)")
    sv.add_argument(
        "--beta-limits",
        type=float,
        nargs=2,
        default=(0.0, 180.0),
        metavar=("MIN", "MAX"),
        help="beta range, deg (default: 0 180, kaiju's right-handed branch)",
    )
    sv.add_argument(
        "--collision-buffer", type=float, default=2.0, help="beta capsule radius, mm (default 2)"
    )
    sv.add_argument(
        "--fiducial-radius", type=float, default=3.0, help="fiducial radius, mm (default 3)"
    )
    sv.add_argument("--no-gfa", action="store_true", help="leave out kaiju's six GFA obstacles")
    sv.add_argument(
        "--no-fiducial-watch",
        action="store_true",
        help="leave out kaiju's forbidden joint region of the robots beside a fiducial",
    )
    sv.add_argument("--name", default="sdss-v-wok", help="layout name (default: sdss-v-wok)")
    sv.add_argument("-o", "--output", required=True, help="layout JSON file to write")
    add_force_option(sv)
    sv.set_defaults(func=_import_sdss_v)

    cv = isub.add_parser(
        "csv",
        help="any two-arm instrument: one CSV row per robot, fiducials in a second CSV",
        description="Import robots from a CSV (id, x, y, alpha_len, beta_len and optional "
        "orientation, limits, fold, capsules, offline, fiber_NAME_x/y columns; see "
        "docs/instruments.md) and fiducials from a second CSV (id, x, y, radius).",
    )
    cv.add_argument("robots", help="robots CSV")
    cv.add_argument("--fiducials", help="fiducials CSV")
    cv.add_argument(
        "--beta-collision",
        type=float,
        nargs=3,
        metavar=("START", "END", "RADIUS"),
        help="beta capsule for rows without beta_collision_* cells, mm",
    )
    cv.add_argument("--fiducial-radius", type=float, help="radius for fiducial rows without one")
    cv.add_argument("--field-radius", type=float, help="circular field boundary, mm")
    cv.add_argument("--name", default="", help="layout name")
    cv.add_argument("--description", default="", help="layout description")
    cv.add_argument("-o", "--output", required=True, help="layout JSON file to write")
    add_force_option(cv)
    cv.set_defaults(func=_import_csv)


def _import_sdss_v(args: argparse.Namespace) -> int:
    from astrobot_mnf.layout.importers import import_sdss_v

    inputs = (args.positioners, args.wok, args.fiducials)
    check_output(
        args.output, "-o", JSON_SUFFIXES, inputs, force=args.force, replaceable=_is_layout_file
    )
    t0 = time.perf_counter()
    layout = import_sdss_v(
        args.positioners,
        args.wok,
        args.fiducials,
        site=args.site,
        beta_limits=tuple(args.beta_limits),
        collision_buffer=_positive("--collision-buffer", args.collision_buffer),
        fiducial_radius=_positive("--fiducial-radius", args.fiducial_radius),
        gfa=not args.no_gfa,
        fiducial_watch=not args.no_fiducial_watch,
        name=args.name,
    )
    _write(layout, args.output, time.perf_counter() - t0)
    return 0


def _import_csv(args: argparse.Namespace) -> int:
    from astrobot_mnf.layout.importers import import_csv

    inputs = (args.robots, args.fiducials)
    check_output(
        args.output, "-o", JSON_SUFFIXES, inputs, force=args.force, replaceable=_is_layout_file
    )
    t0 = time.perf_counter()
    layout = import_csv(
        args.robots,
        args.fiducials,
        beta_collision=tuple(args.beta_collision) if args.beta_collision else None,
        fiducial_radius=args.fiducial_radius,
        field_radius=args.field_radius,
        name=args.name,
        description=args.description,
    )
    _write(layout, args.output, time.perf_counter() - t0)
    return 0


def _positive(option: str, value: float) -> float:
    if not value > 0 or value == float("inf"):
        raise InputError(f"{option}: must be a finite number > 0, got {value!r}")
    return value
