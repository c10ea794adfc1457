"""Match targets to a layout's robots and report every target that cannot be used.

Problems are reported, never raised: a survey planner wants to know which of
their targets are bad and why, and still run the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.kinds import RF
from astrobot_mnf.collision.reachability import boxed_in, near_fixed
from astrobot_mnf.errors import TargetsError
from astrobot_mnf.targets.fibers import apply_fibers
from astrobot_mnf.targets.io import Targets

#: Reasons a target is rejected, in the order they are checked.
REASONS = {
    "unknown_robot": "no robot with this id in the layout",
    "duplicate": "a second target for the same robot (the first one is kept)",
    "offline_robot": "the robot is offline",
    "no_fiber": "the target names a fiber the robot does not carry",
    "unreachable": "the fiber position lies outside the robot's patrol annulus",
    "outside_limits": "no elbow branch within the joint limits reaches it",
    "forbidden_region": "the robot's target angles lie in one of its forbidden joint regions",
    "collides_obstacle": "the robot at its target touches a fixed obstacle (fiducial, GFA, ...)",
    "collides_boundary": "the robot at its target crosses the field boundary",
    "collides_robot": "the robot at its target touches another robot at its target or fold",
}


@dataclass(frozen=True)
class TargetProblem:
    """One rejected target: which robot, why, and with what."""

    robot: int
    reason: str
    detail: str = ""

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {"robot": self.robot, "reason": self.reason, "detail": self.detail}


@dataclass(frozen=True)
class Assignment:
    """Targets matched to robots.

    Attributes
    ----------
    angles : ndarray, shape (N, 2)
        Target ``(alpha, beta)`` (rad) per robot; the fold (or parked angles) for
        robots without a usable target.
    has_target : ndarray of bool, shape (N,)
        The robot has a usable target.
    problems : tuple of TargetProblem
        Every rejected target, with its reason.
    n_given : int
        Number of targets in the input.
    """

    angles: np.ndarray
    has_target: np.ndarray
    problems: tuple[TargetProblem, ...]
    n_given: int

    @property
    def n_targets(self) -> int:
        """Number of usable targets."""
        return int(self.has_target.sum())

    def rejection_summary(self, first: int = 5) -> str:
        """Rejected targets as counts per reason plus the first few robot ids."""
        return summarize_rejections(self.problems, first)

    def report(self) -> dict:
        """A JSON-ready validation report."""
        counts: dict[str, int] = {}
        for p in self.problems:
            counts[p.reason] = counts.get(p.reason, 0) + 1
        return {
            "given": self.n_given,
            "usable": self.n_targets,
            "rejected": len(self.problems),
            "by_reason": counts,
            "problems": [p.to_dict() for p in self.problems],
        }


def boxed_in_targets(model: CollisionModel, assignment: Assignment) -> list[dict]:
    """Certificates of the usable targets from which the robot provably cannot fold.

    Such a target is kept (planning reports it ``unreachable`` with the same
    certificate); ``targets check`` lists it so that it can be replaced first.
    """
    near = near_fixed(model)
    out = []
    for r in np.flatnonzero(assignment.has_target & near):
        cert = boxed_in(model, int(r), assignment.angles[r])
        if cert is not None:
            out.append({**cert.to_dict(), "detail": cert.describe()})
    return out


def assign_targets(model: CollisionModel, targets: Targets) -> Assignment:
    """Resolve targets to joint angles and check them against the layout.

    Checks, in order: unknown robot ids, duplicates, offline robots, reachability
    (x/y targets: inverse kinematics on the branch the joint limits allow),
    joint limits (angle targets), forbidden joint regions, then collisions of the whole field at its
    targets (robots without a target stand at their fold). Colliding targets are
    dropped one at a time — obstacle and boundary collisions first, then for
    each colliding robot pair the robot with the larger id — until the field is
    collision-free, so that the kept targets can all be reached at once.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    targets : Targets
        Targets as read from a file or generated.

    Returns
    -------
    Assignment
    """
    layout = model.layout
    arr = layout.arrays
    problems: list[TargetProblem] = []
    angles = arr.parked.copy()
    has = np.zeros(layout.n_robots, dtype=bool)
    seen: set[int] = set()
    rows, slots = [], []
    for k, rid in enumerate(targets.robot_ids.tolist()):
        if not layout.has_robot(rid):
            problems.append(TargetProblem(rid, "unknown_robot"))
        elif rid in seen:
            problems.append(TargetProblem(rid, "duplicate"))
        elif arr.offline[layout.index_of(rid)]:
            problems.append(TargetProblem(rid, "offline_robot"))
        else:
            seen.add(rid)
            rows.append(k)
            slots.append(layout.index_of(rid))
    rows, slots = np.array(rows, dtype=int), np.array(slots, dtype=int)
    if len(rows):
        _resolve(arr, targets, rows, slots, angles, has, problems, layout)
    _drop_forbidden(layout, angles, has, problems)
    _drop_colliding(model, angles, has, problems)
    return Assignment(angles=angles, has_target=has, problems=tuple(problems), n_given=len(targets))


def _resolve(arr, targets, rows, slots, angles, has, problems, layout):
    """Fill ``angles``/``has`` for the rows of ``targets`` that sit on robots ``slots``."""
    ang_given = targets.given_as_angles[rows]
    full_xy = np.array(arr.base, copy=True)
    full_xy[slots] = np.where(ang_given[:, None], arr.base[slots], targets.xy[rows])
    ik, ok = kin.inverse(arr, full_xy)
    d = np.linalg.norm(full_xy - arr.base, axis=1)
    rmin, rmax = kin.patrol_radii(arr)
    geometric = (d <= arr.alpha_len + arr.beta_len + 1e-9) & (
        d >= np.abs(arr.alpha_len - arr.beta_len) - 1e-9
    )
    no_fiber = apply_fibers(
        layout, arr, targets, rows, slots, full_xy, ik, ok, geometric, rmin, rmax
    )
    given = np.full_like(angles, np.nan)
    given[slots] = targets.angles[rows]
    in_lim = kin.within_limits(arr, given)
    as_angles = targets.given_as_angles  # a property over all rows: computed once, not per row
    for k, i in zip(rows.tolist(), slots.tolist(), strict=True):
        rid = int(arr.ids[i])
        if as_angles[k]:
            if not in_lim[i]:
                a, b = np.degrees(targets.angles[k])
                problems.append(
                    TargetProblem(rid, "outside_limits", f"alpha {a:.6g}, beta {b:.6g} deg")
                )
                continue
            angles[i] = targets.angles[k]
        else:
            if i in no_fiber:
                problems.append(TargetProblem(rid, "no_fiber", f"fiber {targets.fibers[k]!r}"))
                continue
            if not geometric[i]:
                problems.append(
                    TargetProblem(
                        rid,
                        "unreachable",
                        f"{d[i]:.4g} mm from the base; patrol annulus "
                        f"{rmin[i]:.4g}-{rmax[i]:.4g} mm",
                    )
                )
                continue
            if not ok[i]:
                problems.append(TargetProblem(rid, "outside_limits", "no branch within limits"))
                continue
            angles[i] = ik[i]
        has[i] = True


def _drop_forbidden(layout, angles, has, problems) -> None:
    """Targets whose angles lie in a forbidden joint region of their robot."""
    tb = layout.joint_regions
    if not len(tb):
        return
    inside = tb.inside(angles) & has[tb.robot]
    for r in np.flatnonzero(inside).tolist():
        i = int(tb.robot[r])
        if has[i]:
            has[i] = False
            a, b = np.degrees(angles[i])
            angles[i] = layout.arrays.parked[i]
            problems.append(
                TargetProblem(
                    int(layout.arrays.ids[i]),
                    "forbidden_region",
                    f"region {int(tb.number[r])} at alpha {a:.6g}, beta {b:.6g} deg",
                )
            )


def _drop_colliding(model: CollisionModel, angles, has, problems) -> None:
    ids = model.arrays.ids
    while has.any():
        c = model.clearances(angles, gradients=False)
        bad_rf = np.flatnonzero(c.rf < 0)
        bad_rf = bad_rf[has[model.rf_pairs[bad_rf, 0]]]
        if bad_rf.size:
            for p in bad_rf:
                i, f = model.rf_pairs[p]
                kind, oid = RF.other(model, p)
                if has[i]:
                    has[i] = False
                    angles[i] = model.arrays.parked[i]
                    problems.append(
                        TargetProblem(int(ids[i]), "collides_obstacle", f"{kind} {oid}")
                    )
            continue
        if c.boundary is not None and np.any((c.boundary < 0) & has):
            for i in np.flatnonzero((c.boundary < 0) & has):
                has[i] = False
                angles[i] = model.arrays.parked[i]
                problems.append(TargetProblem(int(ids[i]), "collides_boundary"))
            continue
        bad = np.flatnonzero(c.rr < 0)
        if not bad.size:
            return
        dropped = False
        for p in bad:
            i, j = model.rr_pairs[p]
            if not (has[i] or has[j]):
                continue
            # keep the lower id; a robot without a target cannot give way
            drop = j if (has[j] and (ids[j] > ids[i] or not has[i])) else i
            other = i if drop == j else j
            if has[drop]:
                has[drop] = False
                angles[drop] = model.arrays.parked[drop]
                problems.append(
                    TargetProblem(int(ids[drop]), "collides_robot", f"robot {int(ids[other])}")
                )
                dropped = True
                break  # re-evaluate: dropping one may clear other pairs
        if not dropped:
            return


def summarize_rejections(problems, first: int = 5) -> str:
    """``"468 rejected: 460 unknown_robot (robots 19, 20, 21, ...), 8 collides_robot (...)"``.

    Parameters
    ----------
    problems : iterable of TargetProblem or dict
        Rejected targets (``dict`` as in a result summary: ``robot``, ``reason``).
    first : int
        Robot ids shown per reason.

    Returns
    -------
    str
        One line; ``""`` when nothing was rejected.
    """
    by_reason: dict[str, list[int]] = {}
    for p in problems:
        rid, reason = (p["robot"], p["reason"]) if isinstance(p, dict) else (p.robot, p.reason)
        by_reason.setdefault(reason, []).append(int(rid))
    if not by_reason:
        return ""
    total = sum(len(v) for v in by_reason.values())
    parts = []
    for reason, ids in sorted(by_reason.items(), key=lambda kv: -len(kv[1])):
        shown = ", ".join(map(str, ids[:first])) + (", ..." if len(ids) > first else "")
        parts.append(f"{len(ids)} {reason} (robot{'s' if len(ids) > 1 else ''} {shown})")
    return f"{total} rejected: " + ", ".join(parts)


def check_layout_match(targets: Targets, layout, source: str | None = None, force=False):
    """Refuse a targets file made for another layout (its name or robot count).

    Files that do not say which layout they were made for (no ``layout`` name, no
    ``robots`` count) always pass.

    Parameters
    ----------
    targets : Targets
        As read from the file.
    layout : Layout
        The layout the run plans on.
    source : str, optional
        The targets file, prefixed to the message.
    force : bool
        Only warn: return the mismatch text instead of raising.

    Returns
    -------
    str
        ``""`` when the file matches, else the mismatch (with ``force``).

    Raises
    ------
    TargetsError
        On a mismatch without ``force``.
    """
    made = []
    if targets.layout_name and layout.name and targets.layout_name != layout.name:
        made.append(f"layout {targets.layout_name!r}")
    if targets.layout_robots is not None and targets.layout_robots != layout.n_robots:
        made.append(f"{targets.layout_robots} robots")
    if not made:
        return ""
    text = (
        f"made for {' with '.join(made)}, not for {layout.name or 'this layout'!r} "
        f"({layout.n_robots} robots)"
    )
    if not force:
        raise TargetsError(f"{text}; use --force to plan it anyway", source)
    return text


def require_usable(assignment: Assignment, source: str | None = None) -> None:
    """Refuse a field without a single usable target (it would report 100 %).

    Raises
    ------
    TargetsError
        Naming why every target was rejected (or that there was none).
    """
    if assignment.n_targets:
        return
    if not assignment.n_given:
        raise TargetsError("no usable target: the field holds no target", source)
    raise TargetsError(
        f"no usable target: all {assignment.n_given} "
        f"{assignment.rejection_summary().split(' ', 1)[1]}",
        source,
    )
