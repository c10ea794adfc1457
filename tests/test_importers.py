"""Importers: the SDSS-V wok from sdss-kaiju's tables, and the generic CSV import."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from astrobot_mnf import kinematics as kin
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout import bundled_layout_path, layout_to_dict, load_layout
from astrobot_mnf.layout.importers import import_csv, import_sdss_v
from astrobot_mnf.layout.importers.sdss_v import GFA_SEGMENTS, collision_end, gfa_obstacles
from tests.conftest import REPO, run_cli

KAIJU = REPO / "tests/data/sdss-kaiju-1.4.1"
POS, WOK, FID = (KAIJU / f for f in ("positionerTable.csv", "wokCoords.csv", "fiducialCoords.csv"))


@pytest.fixture(scope="module")
def wok():
    return import_sdss_v(POS, WOK, FID)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_bundled_preset_is_the_import(wok):
    on_disk = json.loads(bundled_layout_path("sdss-v-wok").read_text())
    assert on_disk == layout_to_dict(wok)
    assert load_layout(bundled_layout_path("sdss-v-wok")).n_robots == 500


def test_counts_ids_and_fibers(wok):
    pos = _rows(POS)
    assert sorted(r.id for r in wok.robots) == sorted(int(p["positionerID"]) for p in pos)
    kinds = {h["holeID"]: h["holeType"] for h in _rows(WOK)}
    for r in wok.robots:
        names = {f[0] for f in r.fibers}
        want = {"metrology", "boss"} | ({"apogee"} if kinds[r.hole] == "ApogeeBoss" else set())
        assert names == want, r.id
    assert np.isfinite(wok.fiber_offsets("apogee")[:, 0]).sum() == 298
    assert wok.fiber_names == ("apogee", "boss", "metrology")
    # 60 fiducials from the table plus the six GFA segments
    assert wok.obstacle_kinds == {"fiducial": 60, "gfa": 6}
    assert all(o.shape == "disc" for o in wok.obstacles if o.kind == "fiducial")
    assert collision_end(2.0) == pytest.approx(16.2 - (math.hypot(2.0, 0.3) - 0.55))


def _by_hand(prow, hrow, alpha_deg, beta_deg, fx, fy):
    """kaiju's positionerToTangent + tangentToWok, written out with plain floats."""
    a = math.radians(alpha_deg + float(prow["alphaOffset"]))
    theta = math.atan2(fy, fx)
    r = math.hypot(fx, fy)
    b = math.radians(alpha_deg + beta_deg + float(prow["betaOffset"]) + float(prow["alphaOffset"]))
    la = float(prow["alphaArmLen"])
    tx = la * math.cos(a) + r * math.cos(b + theta) + float(prow["dx"])
    ty = la * math.sin(a) + r * math.sin(b + theta) + float(prow["dy"])
    ix, iy = float(hrow["ix"]), float(hrow["iy"])
    jx, jy = float(hrow["jx"]), float(hrow["jy"])
    return float(hrow["xWok"]) + tx * ix + ty * jx, float(hrow["yWok"]) + tx * iy + ty * jy


def test_fiber_positions_agree_with_the_tables_by_hand(wok):
    pos = {int(p["positionerID"]): p for p in _rows(POS)}
    holes = {h["holeID"]: h for h in _rows(WOK)}
    rng = np.random.default_rng(5)
    arr = wok.arrays
    picks = [0, 1, 57, 250, 411, 499]
    angles = np.column_stack([rng.uniform(0, 360, arr.ids.size), rng.uniform(0, 180, arr.ids.size)])
    q = np.radians(angles)
    cols = {"metrology": ("metX", "metY"), "apogee": ("apX", "apY"), "boss": ("bossX", "bossY")}
    checked = 0
    for name, (cx, cy) in cols.items():
        ours = kin.fiber_xy(arr, q, wok.fiber_offsets(name))
        for i in picks:
            p = pos[int(arr.ids[i])]
            h = holes[p["holeID"]]
            if name == "apogee" and "Apogee" not in h["holeType"]:
                assert np.isnan(ours[i]).all()
                continue
            hand = _by_hand(p, h, *angles[i], float(p[cx]), float(p[cy]))
            assert abs(ours[i, 0] - hand[0]) < 1e-9 and abs(ours[i, 1] - hand[1]) < 1e-9
            checked += 1
    assert checked >= 15
    # the default fiber (beta_len on the axis) is the metrology fiber of this table
    assert np.allclose(kin.fiber(arr, q), kin.fiber_xy(arr, q, wok.fiber_offsets("metrology")))


def test_alpha_zero_is_the_hole_i_axis(wok):
    arr = wok.arrays
    el = kin.elbow(arr, np.zeros((arr.ids.size, 2)))
    # every hole of the shipped wok has i = (0, -1, 0)
    assert np.allclose(el - arr.base, [0.0, -7.4], atol=1e-12)


def test_inverse_with_an_offset_fiber_recovers_instrument_angles(wok):
    arr = wok.arrays
    rng = np.random.default_rng(1)
    q = np.column_stack(
        [rng.uniform(0, 2 * np.pi, arr.ids.size), rng.uniform(0.2, 2.9, arr.ids.size)]
    )
    off = wok.fiber_offsets("boss")
    xy = kin.fiber_xy(arr, q, off)
    back, ok = kin.inverse_fiber(arr, xy, off, branch=1)
    assert ok.all()
    assert np.allclose(back, q, atol=1e-9)
    with pytest.raises(ValueError):
        kin.inverse_fiber(arr, xy, np.zeros(2))


def test_gfa_obstacles_are_kaiju_segments():
    gfas = gfa_obstacles(3.0)
    assert [o.id for o in gfas] == [1000, 2000, 3000, 4000, 5000, 6000]
    for o, (p0, p1) in zip(gfas, GFA_SEGMENTS, strict=True):
        assert o.kind == "gfa" and o.shape == "segment"
        assert o.capsules == ((*p0, *p1, 3.0),)


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


def test_site_selection_and_bad_tables(tmp_path):
    pos, wok = _rows(POS), _rows(WOK)
    # two woks in one table: an error without --site, a layout with it
    two = [dict(h) for h in wok] + [dict(h, wokID="APO") for h in wok]
    two_pos = [dict(p) for p in pos] + [dict(p, wokID="APO") for p in pos]
    wpath = _write(tmp_path / "w.csv", list(wok[0]), [list(h.values()) for h in two])
    ppath = _write(tmp_path / "p.csv", list(pos[0]), [list(p.values()) for p in two_pos])
    with pytest.raises(LayoutError, match="several woks"):
        import_sdss_v(ppath, wpath)
    assert import_sdss_v(ppath, wpath, site="APO", gfa=False).n_robots == 500
    with pytest.raises(LayoutError, match="no rows for site 'LCO'"):
        import_sdss_v(ppath, wpath, site="LCO")

    def bad(edit, match):
        rows = [dict(p) for p in pos]
        edit(rows)
        path = _write(tmp_path / "bad.csv", list(rows[0]), [list(r.values()) for r in rows])
        with pytest.raises(LayoutError, match=match):
            import_sdss_v(path, WOK)

    bad(lambda r: r[3].update(holeID="R+0C99"), "not in the wok table")
    fid_hole = next(h["holeID"] for h in wok if h["holeType"] == "Fiducial")
    bad(lambda r: r[3].update(holeID=fid_hole), "Fiducial hole, not a robot")
    bad(lambda r: r[3].update(betaOffset="1.5"), "betaOffset")
    bad(lambda r: r[3].update(alphaArmLen="abc"), "line 5, column alphaArmLen: not a number")
    bad(lambda r: [x.pop("metX") for x in r], "missing column 'metX'")
    mirrored = [dict(h, jx="-1") for h in wok]
    mpath = _write(tmp_path / "m.csv", list(wok[0]), [list(h.values()) for h in mirrored])
    with pytest.raises(LayoutError, match="left-handed"):
        import_sdss_v(POS, mpath)


def test_alpha_offset_and_dxy_move_the_robot(tmp_path):
    pos = [dict(p) for p in _rows(POS)]
    pos[0].update(alphaOffset="10", dx="0.5", dy="-0.25")
    path = _write(tmp_path / "p.csv", list(pos[0]), [list(p.values()) for p in pos])
    lay = import_sdss_v(path, WOK, gfa=False)
    r = lay.robots[lay.index_of(int(pos[0]["positionerID"]))]
    h = next(h for h in _rows(WOK) if h["holeID"] == pos[0]["holeID"])
    # i = (0, -1), j = (1, 0): dx moves along -y, dy along +x
    assert r.x == pytest.approx(float(h["xWok"]) - 0.25)
    assert r.y == pytest.approx(float(h["yWok"]) - 0.5)
    assert math.degrees(r.orientation) == pytest.approx(-80.0)


ROBOTS_CSV = """# a three-robot test instrument
id,hole,x,y,orientation,alpha_len,beta_len,beta_min,beta_max,fiber_sci_x,fiber_sci_y
1,A,0,0,0,7.4,15,0,180,15,0.5
2,B,22.4,0,30,7.4,15,0,180,,
3,C,11.2,19.4,-45,7.4,15,-10,190,14.9,-0.2
"""


def test_generic_csv_import(tmp_path):
    rpath = tmp_path / "robots.csv"
    rpath.write_text(ROBOTS_CSV)
    fpath = _write(tmp_path / "fid.csv", ["id", "x", "y", "radius"], [[7, 11.2, -19.4, 1.5]])
    lay = import_csv(rpath, fpath, beta_collision=(0, 14.7, 2.0), name="toy")
    assert [r.id for r in lay.robots] == [1, 2, 3]
    assert lay.robots[0].fibers == (("sci", 15.0, 0.5),)
    assert lay.robots[1].fibers == ()
    assert math.degrees(lay.robots[2].orientation) == pytest.approx(-45)
    assert math.degrees(lay.robots[2].beta_limits[1]) == pytest.approx(190)
    assert lay.obstacles[0].param("radius") == 1.5
    # through JSON and back
    again = load_layout(_save(lay, tmp_path / "toy.json"))
    assert layout_to_dict(again) == layout_to_dict(lay)


def _save(lay, path):
    from astrobot_mnf.layout import save_layout

    save_layout(lay, path)
    return path


@pytest.mark.parametrize(
    "text, match",
    [
        ("id,x,y,alpha_len\n1,0,0,7\n", "missing column 'beta_len'"),
        ("id,x,y,alpha_len,beta_len,colour\n1,0,0,7,15,red\n", "unknown column 'colour'"),
        ("id,x,y,alpha_len,beta_len\n1,0,zero,7,15\n", "line 2, column y: not a number"),
        ("id,x,y,alpha_len,beta_len\n1.5,0,0,7,15\n", "line 2, column id: expected an integer"),
        ("id,x,y,alpha_len,beta_len,fiber_a_x\n1,0,0,7,15,3\n", "missing column fiber_a_y"),
        ("id,x,y,alpha_len,beta_len\n1,0,0,7,15\n2,1,0,7,15\n", "overlaps"),
        ("id,x,y,alpha_len,beta_len,offline\n1,0,0,7,15,maybe\n", "expected true or false"),
        ("id,x,y,alpha_len,beta_len\n", "no robot rows"),
    ],
)
def test_generic_csv_bad_input(tmp_path, text, match):
    path = tmp_path / "r.csv"
    path.write_text(text)
    with pytest.raises(LayoutError, match=match):
        import_csv(path, beta_collision=(0, 14, 2))


def test_generic_csv_needs_a_capsule(tmp_path):
    path = tmp_path / "r.csv"
    path.write_text("id,x,y,alpha_len,beta_len\n1,0,0,7,15\n")
    with pytest.raises(LayoutError, match="no beta collision capsule"):
        import_csv(path)


def _cli(capsys, *args):
    """Run the command line in-process (a subprocess costs seconds on a busy machine)."""
    from astrobot_mnf.cli.main import main

    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


def test_cli_import(tmp_path, capsys):
    out = tmp_path / "wok.json"
    code, err = _cli(
        capsys, "layout", "import", "sdss-v", "--positioners", POS, "--wok", WOK,
        "--fiducials", FID, "-o", out,
    )  # fmt: skip
    assert code == 0, err
    assert load_layout(out).n_robots == 500
    rpath = tmp_path / "robots.csv"
    rpath.write_text(ROBOTS_CSV)
    code, err = _cli(capsys, "layout", "import", "csv", rpath, "-o", tmp_path / "t.json")
    assert code == 2
    assert "no beta collision capsule" in err and len(err.strip().splitlines()) == 1
    code, err = _cli(
        capsys, "layout", "import", "csv", rpath, "--beta-collision", "0", "14", "2",
        "-o", tmp_path / "t.json",
    )  # fmt: skip
    assert code == 0, err
    code, err = _cli(
        capsys, "layout", "import", "sdss-v", "--positioners", WOK, "--wok", WOK,
        "-o", tmp_path / "x.json",
    )  # fmt: skip
    assert code == 2 and "positionerID" in err
    code, err = _cli(
        capsys, "layout", "import", "sdss-v", "--positioners", POS, "--wok", WOK,
        "--collision-buffer", "-1", "-o", tmp_path / "x.json",
    )  # fmt: skip
    assert code == 2 and "--collision-buffer" in err


def test_subprocess_exit_code(tmp_path):
    res = run_cli("layout", "import", "csv", tmp_path / "missing.csv", "-o", tmp_path / "t.json")
    assert res.returncode == 2 and "no such file" in res.stderr


def _doc_with_fibers(demo_layout, fibers):
    doc = layout_to_dict(demo_layout)
    doc["robots"][0]["fibers"] = fibers
    return doc


def test_fibers_key_round_trip(demo_layout, tmp_path):
    from astrobot_mnf.layout import layout_from_dict, save_layout

    lay = layout_from_dict(_doc_with_fibers(demo_layout, {"sci": [15.0, 0.4], "met": [14, 0]}))
    assert lay.robots[0].fibers == (("sci", 15.0, 0.4), ("met", 14.0, 0.0))
    assert lay.robots[1].fibers == ()
    assert np.isnan(lay.fiber_offsets("sci")[1]).all()
    save_layout(lay, tmp_path / "f.json")
    assert load_layout(tmp_path / "f.json").robots[0].fibers == lay.robots[0].fibers
    # layouts without fibers are written exactly as before (no fibers key at all)
    assert "fibers" not in json.dumps(layout_to_dict(demo_layout))


@pytest.mark.parametrize(
    "fibers, match",
    [
        ([1, 2], "fibers: expected an object"),
        ({"a": [1]}, r"fibers.a: expected \[x, y\]"),
        ({"a": [0, 0]}, "beta rotation axis"),
        ({"a": ["x", 1]}, "expected a number"),
        ({"": [1, 0]}, "must not be empty"),
        ({"a": [1, float("nan")]}, "must be finite"),
    ],
)
def test_bad_fibers_key(demo_layout, fibers, match):
    from astrobot_mnf.layout import layout_from_dict

    with pytest.raises(LayoutError, match=match):
        layout_from_dict(_doc_with_fibers(demo_layout, fibers))


def test_robot_fibers_validated(demo_layout):
    import dataclasses

    r = demo_layout.robots[0]
    with pytest.raises(LayoutError, match="duplicate fiber name"):
        dataclasses.replace(r, fibers=(("a", 1.0, 0.0), ("a", 2.0, 0.0)))
    with pytest.raises(LayoutError, match="must be a sequence"):
        dataclasses.replace(r, fibers="boss")


def test_cli_import_checks_the_output(tmp_path, capsys):
    rpath = tmp_path / "robots.json"  # an input that the output may not overwrite
    rpath.write_text(ROBOTS_CSV)
    code, err = _cli(capsys, "layout", "import", "csv", rpath, "--beta-collision", "0", "14",
                     "2", "-o", rpath)  # fmt: skip
    assert code == 2 and "input" in err
    assert rpath.read_text() == ROBOTS_CSV
    other = tmp_path / "notes.json"
    other.write_text('{"not": "a layout"}')
    code, err = _cli(capsys, "layout", "import", "sdss-v", "--positioners", POS, "--wok", WOK,
                     "-o", other)  # fmt: skip
    assert code == 2 and other.read_text() == '{"not": "a layout"}'
    code, err = _cli(capsys, "layout", "import", "sdss-v", "--positioners", POS, "--wok", WOK,
                     "-o", other, "--force")  # fmt: skip
    assert code == 0, err
