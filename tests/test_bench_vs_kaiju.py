"""scripts/bench_vs_kaiju.py: kaiju <-> our angle conversions, motion numbers, clean skip.

kaiju itself is not needed: its forward kinematics is re-implemented in
``kaiju_fields.kaiju_fiber_xy`` from its C++ (``conv.cpp``). When the compiled module is
importable (``$KAIJU_PATH``), one more test checks the re-implementation against it.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf import kinematics as kin
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import HexSpec, Layout, generate_hex
from astrobot_mnf.layout.hexgrid import GEOMETRIES
from astrobot_mnf.targets import assign_targets
from tests.conftest import REPO

sys.path.insert(0, str(REPO / "scripts"))
import bench_vs_kaiju as bench  # noqa: E402
import kaiju_fields as kf  # noqa: E402

SDSS = GEOMETRIES["sdss-v"]


def _robots(orientations):
    """One sdss-v robot per orientation (rad), spread out so that none interact."""
    robots = [
        SDSS.to_robot(k, 100.0 * k, -30.0 * k, orientation=o) for k, o in enumerate(orientations)
    ]
    return Layout(robots=tuple(robots), obstacles=(), name="t")


def _kaiju_xy(layout, kaiju_deg, ihat, jhat):
    arr = layout.arrays
    return kf.kaiju_fiber_xy(
        kaiju_deg[:, 0], kaiju_deg[:, 1], arr.base, ihat, jhat, arr.alpha_len,
        np.stack([arr.beta_len, np.zeros_like(arr.beta_len)], axis=1),
    )  # fmt: skip


def test_kaiju_default_frame_alpha_zero_points_minus_y():
    # a hand-worked case of kaiju's formulas: alpha = beta = 0 stretches the arm along iHat
    xy = kf.kaiju_fiber_xy(0.0, 0.0, [1.0, 2.0], kf.KAIJU_DEFAULT_IHAT, kf.KAIJU_DEFAULT_JHAT,
                           7.4, [15.0, 0.0])  # fmt: skip
    np.testing.assert_allclose(xy, [1.0, 2.0 - 22.4], atol=1e-12)
    # alpha = 90 turns it counter-clockwise, to +x; beta = 180 folds the fiber back
    xy = kf.kaiju_fiber_xy(90.0, 180.0, [0.0, 0.0], kf.KAIJU_DEFAULT_IHAT, kf.KAIJU_DEFAULT_JHAT,
                           7.4, [15.0, 0.0])  # fmt: skip
    np.testing.assert_allclose(xy, [7.4 - 15.0, 0.0], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=5),
    st.integers(0, 2**31 - 1),
    st.booleans(),
)
def test_fiber_positions_agree(orientations, seed, default_frame):
    """kaiju's fiber and ours agree for the same robot once angles are converted."""
    layout = _robots(orientations)
    arr = layout.arrays
    n = layout.n_robots
    if default_frame:  # kaiju's usual frame, whatever our orientation
        ihat = np.tile(kf.KAIJU_DEFAULT_IHAT, (n, 1))
        jhat = np.tile(kf.KAIJU_DEFAULT_JHAT, (n, 1))
    else:  # the frame the benchmark builds
        ihat = np.array([kf.kaiju_frame(o)[0] for o in orientations])
        jhat = np.array([kf.kaiju_frame(o)[1] for o in orientations])
    rng = np.random.default_rng(seed)
    kaiju_deg = np.stack([rng.uniform(0, 360, n), rng.uniform(0, 180, n)], axis=1)
    ours = kf.kaiju_to_ours(kaiju_deg[:, 0], kaiju_deg[:, 1], ihat, arr.orientation)
    assert np.all((ours[:, 0] >= 0) & (ours[:, 0] < 2 * np.pi))
    np.testing.assert_allclose(
        kin.fiber(arr, ours), _kaiju_xy(layout, kaiju_deg, ihat, jhat), atol=1e-9
    )
    back_a, back_b = kf.ours_to_kaiju(ours, ihat, arr.orientation)
    np.testing.assert_allclose(np.stack([back_a, back_b], 1), kaiju_deg, atol=1e-9)


def test_benchmark_frame_makes_angles_identical():
    arr = _robots([0.0, 0.3, -2.0]).arrays
    ihat = np.array([kf.kaiju_frame(o)[0] for o in arr.orientation])
    kaiju_deg = np.array([[10.0, 20.0], [359.5, 180.0], [0.0, 0.0]])
    ours = kf.kaiju_to_ours(kaiju_deg[:, 0], kaiju_deg[:, 1], ihat, arr.orientation)
    np.testing.assert_allclose(np.degrees(ours), kaiju_deg, atol=1e-12)
    # default frame, orientation 0: kaiju's alpha is ours + 90 deg
    ours = kf.kaiju_to_ours(0.0, 0.0, kf.KAIJU_DEFAULT_IHAT, 0.0)
    np.testing.assert_allclose(np.degrees(ours), [270.0, 0.0], atol=1e-12)


def test_path_conversion_keeps_alpha_360():
    # kaiju clamps alpha to [0, 360]; a path reaching 360 must not jump back to 0
    path = np.array([[[359.0, 90.0]], [[360.0, 91.0]], [[360.0, 92.0]]])
    ours = kf.kaiju_path_to_ours(path, np.array([[1.0, 0.0, 0.0]]), np.zeros(1))
    np.testing.assert_allclose(np.degrees(ours[:, 0, 0]), [359.0, 360.0, 360.0])
    np.testing.assert_allclose(np.degrees(ours[:, 0, 1]), [90.0, 91.0, 92.0])


def test_targets_from_kaiju_are_usable(demo_layout):
    model = CollisionModel(demo_layout)
    fold_deg = kf.fold_kaiju(demo_layout)
    np.testing.assert_allclose(fold_deg, np.tile([0.0, 180.0], (demo_layout.n_robots, 1)))
    kaiju_deg = fold_deg.copy()
    kaiju_deg[0] = [123.0, 45.0]  # robot 0 alone leaves its fold
    targets = bench.targets_from_kaiju(demo_layout, kaiju_deg, seed=4)
    assert targets.seed == 4 and len(targets) == demo_layout.n_robots
    assert targets.given_as_angles.all()
    np.testing.assert_allclose(targets.angles[0], np.radians([123.0, 45.0]))
    a = assign_targets(model, targets)
    assert a.n_targets == demo_layout.n_robots and not a.problems


def test_motion_stats():
    # robot 0: alpha 0 -> 3 in 3 steps; robot 1: beta 5 -> 3, done after step 2; then still
    path = np.array(
        [
            [[0, 0], [0, 5]],
            [[1, 0], [0, 4]],
            [[2, 0], [0, 3]],
            [[3, 0], [0, 3]],
            [[3, 0], [0, 3]],
        ],
        dtype=float,
    )
    s = bench.motion_stats(path, dt=0.5, speed=2.0)
    assert s["motion_s"] == pytest.approx(1.5)  # 3 moving steps of 0.5 s
    assert s["lower_bound_s"] == pytest.approx(1.5)  # 3 units at 2 units/s
    assert s["ratio"] == pytest.approx(1.0)
    still = bench.motion_stats(path[:1].repeat(3, axis=0), dt=0.5, speed=2.0)
    assert still["motion_s"] == 0.0 and math.isnan(still["ratio"])


def test_c_seed_avoids_glibc_srand_zero():
    assert kf.c_seed(0) != kf.c_seed(1)
    with pytest.raises(InputError):
        kf.c_seed(-1)


def test_check_layout_rejects_what_kaiju_cannot_model(sdss_layout):
    kf.check_layout(sdss_layout)
    bounded = generate_hex(HexSpec(SDSS, 22.4, rings=1, clip_radius=30.0))
    with pytest.raises(InputError, match="boundary"):
        kf.check_layout(bounded)


def test_skips_cleanly_without_kaiju(tmp_path, capsys):
    out = tmp_path / "deep" / "r.json"
    rc = bench.main(["--kaiju-path", str(tmp_path / "none"), "--json", str(out)])
    assert rc == 0
    assert "skipped" in capsys.readouterr().out
    assert "skipped" in out.read_text()


def test_unloadable_extension_is_a_skip_not_a_crash(tmp_path, capsys):
    import importlib.machinery

    (tmp_path / f"cKaiju{importlib.machinery.EXTENSION_SUFFIXES[0]}").write_bytes(b"not an ELF")
    module, why = kf.load_kaiju(tmp_path)
    assert module is None and "cannot import" in why
    assert bench.main(["--kaiju-path", str(tmp_path)]) == 0
    assert "skipped" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["--fields", "0"], ["--seed", "-1"], ["--layouts", " , "]], ids=str
)
def test_bad_options_exit_2(argv, capsys):
    assert bench.main(argv) == 2
    assert "bench_vs_kaiju:" in capsys.readouterr().err


KAIJU, _WHY = kf.load_kaiju(os.environ.get("KAIJU_PATH", REPO / ".peers" / "kaiju"))


def skip_reason(why: str) -> str:
    """The skip message: what is missing, named inside the repository (the build script
    lives outside it; docs/performance.md says how to build kaiju)."""
    cause = why.split(";")[0].replace(f"{REPO}{os.sep}", "")
    return f"kaiju not built (see docs/performance.md, Versus kaiju): {cause}"


@pytest.mark.skipif(KAIJU is None, reason=skip_reason(_WHY))
def test_against_compiled_kaiju(demo_layout):
    """kaiju's own fiber positions and its drawn field, through our conversion."""
    settings_ = kf.KaijuSettings()
    grid = kf.build_grid(KAIJU, demo_layout, 3, settings_)
    robots = grid.robotDict
    arr = demo_layout.arrays
    kaiju_deg = kf.draw_targets(KAIJU, demo_layout, 3, settings_)
    for rid, (a, b) in zip(arr.ids.tolist(), kaiju_deg.tolist(), strict=True):
        robots[rid].setAlphaBeta(a, b)
    theirs = np.array([robots[rid].metWokXYZ[:2] for rid in arr.ids.tolist()])
    ours = bench.targets_from_kaiju(demo_layout, kaiju_deg).angles
    np.testing.assert_allclose(kin.fiber(arr, ours), theirs, atol=1e-9)
    # kaiju's decollided field passes our own target checks unchanged
    assert not assign_targets(CollisionModel(demo_layout), bench.targets_from_kaiju(
        demo_layout, kaiju_deg)).problems  # fmt: skip
    run = kf.plan_kaiju(KAIJU, demo_layout, kaiju_deg, "greedy", 3, settings_)
    assert run["path_deg"].shape[1:] == (demo_layout.n_robots, 2)
    np.testing.assert_allclose(run["path_deg"][0], kaiju_deg)
    assert run["collisions_end"] == 0
