"""Issue 11: targets made for another layout, fields without a usable target, rejections."""

from __future__ import annotations

import json

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import TargetsError
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.targets import (
    Targets,
    assign_targets,
    check_layout_match,
    load_targets,
    random_targets,
    require_usable,
    save_targets,
    summarize_rejections,
)
from astrobot_mnf.targets.assign import TargetProblem
from tests.hardening_support import assert_one_line_error, cli, digest


@pytest.fixture(scope="module")
def sdss_targets(tmp_path_factory):
    """A random field of sdss-v-like (487 robots), written as the CLI writes it."""
    path = tmp_path_factory.mktemp("t") / "t_sdss.json"
    model = CollisionModel(preset_layout("sdss-v-like"))
    save_targets(random_targets(model, 0), path)
    return path


def test_file_for_another_layout_is_exit_2(capsys, sdss_targets):
    rc, out, err = cli(capsys, "demo-19", "--targets", sdss_targets)
    assert_one_line_error(rc, err, "sdss-v-like", "487 robots", "demo-19", "--force")
    assert out == ""


def test_force_plans_it_and_prints_counts_per_reason(capsys, sdss_targets):
    rc, out, err = cli(capsys, "demo-19", "--targets", sdss_targets, "--force", "--max-steps", "5")
    assert rc == 0, err
    assert "468 rejected: 468 unknown_robot (robots 19, 20, 21, 22, 23, ...)" in out
    assert "robot 24:" not in out  # no per-target list in the run summary


def test_targets_check_refuses_too_unless_forced(capsys, sdss_targets):
    rc, _, err = cli(capsys, "targets", "check", "demo-19", sdss_targets)
    assert_one_line_error(rc, err, "sdss-v-like")
    rc, out, _ = cli(capsys, "targets", "check", "demo-19", sdss_targets, "--force")
    assert rc == 0 and "468 unknown_robot" in out


def test_robot_count_alone_is_compared(tmp_path, demo_layout):
    t = Targets(np.array([0]), np.array([[1.0, 2.0]]), np.full((1, 2), np.nan), "", None, 487)
    with pytest.raises(TargetsError, match="487 robots"):
        check_layout_match(t, demo_layout)
    assert "487" in check_layout_match(t, demo_layout, force=True)
    same = Targets(t.robot_ids, t.xy, t.angles, "demo-19", None, 19)
    assert check_layout_match(same, demo_layout) == ""


def test_csv_carries_the_layout_too(tmp_path, capsys):
    model = CollisionModel(preset_layout("sdss-v-like"))
    path = tmp_path / "t.csv"
    save_targets(random_targets(model, 1, fraction=0.1), path)
    assert load_targets(path).layout_name == "sdss-v-like"
    assert load_targets(path).layout_robots == 487
    rc, _, err = cli(capsys, "demo-19", "--targets", path)
    assert_one_line_error(rc, err, "sdss-v-like")


def test_zero_usable_targets_is_exit_2_with_the_reasons(capsys, tmp_path):
    path = tmp_path / "far.json"
    far = [{"robot": 900 + k, "x": 0.0, "y": 0.0} for k in range(30)]
    path.write_text(json.dumps({"format": "astrobot-mnf-targets", "version": 1, "targets": far}))
    rc, out, err = cli(capsys, "demo-19", "--targets", path)
    assert_one_line_error(rc, err, "no usable target", "30 unknown_robot", "900")
    assert "100" not in out
    empty = tmp_path / "empty.json"
    empty.write_text('{"format": "astrobot-mnf-targets", "version": 1, "targets": []}')
    rc, _, err = cli(capsys, "demo-19", "--targets", empty)
    assert_one_line_error(rc, err, "no usable target", "holds no target")


def test_unreachable_targets_only(demo_layout):
    model = CollisionModel(demo_layout)
    t = Targets(
        np.arange(19), np.full((19, 2), 500.0), np.full((19, 2), np.nan), "demo-19", None, 19
    )
    a = assign_targets(model, t)
    with pytest.raises(TargetsError, match="all 19 rejected: 19 unreachable"):
        require_usable(a, "x.json")


def test_random_field_without_any_target_is_exit_2(capsys, tmp_path, demo_layout):
    import dataclasses

    from astrobot_mnf.layout import save_layout

    off = tuple(dataclasses.replace(r, offline=True) for r in demo_layout.robots)
    path = tmp_path / "offline.json"
    save_layout(dataclasses.replace(demo_layout, robots=off), path)
    rc, _, err = cli(capsys, "run", path)
    assert_one_line_error(rc, err, "no usable target")
    rc, _, err = cli(capsys, "targets", "random", path, "-o", tmp_path / "t.json")
    assert_one_line_error(rc, err, "no robot")


def test_summarize_rejections():
    probs = [TargetProblem(i, "unknown_robot") for i in range(19, 30)]
    probs += [TargetProblem(3, "collides_robot", "robot 2")]
    line = summarize_rejections(probs)
    assert line == (
        "12 rejected: 11 unknown_robot (robots 19, 20, 21, 22, 23, ...), 1 collides_robot (robot 3)"
    )
    assert summarize_rejections([{"robot": 4, "reason": "duplicate"}]) == (
        "1 rejected: 1 duplicate (robot 4)"
    )
    assert summarize_rejections([]) == ""


@pytest.mark.parametrize(
    "text, needle",
    [
        ('{"format": "astrobot-mnf-targets", "version": 1, "robots": 0, "targets": []}', "robots"),
        (
            '{"format": "astrobot-mnf-targets", "version": 1, "robots": true, "targets": []}',
            "robots",
        ),
        ("# robots: many\nrobot,x,y\n1,2,3\n", "robots"),
        ('[{"robot": 100000000000000000000000, "x": 1, "y": 2}]', "out of range"),
    ],
)
def test_malformed_metadata_is_one_line(capsys, tmp_path, text, needle):
    path = tmp_path / ("t.csv" if text.startswith("#") else "t.json")
    path.write_text(text)
    before = digest(path)
    rc, _, err = cli(capsys, "targets", "check", "demo-19", path)
    assert_one_line_error(rc, err, needle)
    assert digest(path) == before
