"""The integer program of a survey field: K exposures, completion, calibration minimums.

Variables, in this order: ``x[e, a]`` (binary: exposure ``e`` uses candidate
``a``, for the allowed candidates of :class:`~.problem.Problem`), ``z[t]`` (binary:
target ``t`` is completed) and ``s[e, g]`` (continuous shortfall of calibration
requirement ``g`` in exposure ``e``; fixed to 0 unless the requirements are
relaxed)::

    A x[e] <= b                                  every exposure (robots, targets,
                                                 cliques, folds: see ilp.py)
    v_t z_t - sum_e sum_{a: t(a)=t} x[e, a] <= 0 every target t (v_t visits)
    sum_{a in g} x[e, a] + s[e, g] >= N_g        every exposure e, requirement g

A requirement ``g`` is a target type (``sky``, ``standard``) and a set of robots
(the field, or one region of the layout). The objectives are per priority class
(:mod:`.survey`): ``sum_{t in class} w_t z_t``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from astrobot_mnf.assignment.ilp import _restrict, constraint_matrix
from astrobot_mnf.assignment.problem import Problem
from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import integer

#: The group name of a requirement over the whole field (not one region).
WHOLE_FIELD = "field"


@dataclass(frozen=True)
class Requirements:
    """What a survey field asks for besides the weight.

    Attributes
    ----------
    exposures : int
        Configurations of the field (>= 1).
    min_sky, min_standards : int
        Least sky and standard-star targets observed in the field, every exposure.
    min_sky_per_region, min_standards_per_region : int
        The same for each region of the layout (``Robot.region``).
    best_effort : bool
        When the minimums cannot all be met: return the assignment with the least
        total shortfall instead of refusing.
    """

    exposures: int = 1
    min_sky: int = 0
    min_standards: int = 0
    min_sky_per_region: int = 0
    min_standards_per_region: int = 0
    best_effort: bool = False

    def __post_init__(self):
        integer("exposures", self.exposures, 1)
        for name in ("min_sky", "min_standards", "min_sky_per_region", "min_standards_per_region"):
            integer(name, getattr(self, name), 0)
        if not isinstance(self.best_effort, bool):
            raise InputError(f"best_effort: must be true or false, got {self.best_effort!r}")


@dataclass(frozen=True)
class Group:
    """One calibration requirement: ``need`` targets of ``kind`` on the robots of ``where``."""

    kind: str
    where: str  # WHOLE_FIELD or a region name
    need: int
    robots: np.ndarray  # bool (N,)


def requirement_groups(problem: Problem, req: Requirements) -> list[Group]:
    """The field and per-region groups with a positive minimum.

    Raises
    ------
    InputError
        A per-region minimum on a layout whose robots have no region.
    """
    regions = problem.model.layout.regions
    n = problem.n_robots
    names = sorted({str(r) for r in regions if r})
    per_region = req.min_sky_per_region or req.min_standards_per_region
    if per_region and not names:
        raise InputError(
            "--min-sky-per-region / --min-standards-per-region: the layout's robots have no "
            "region (Robot.region); use --min-sky / --min-standards for the field"
        )
    out = []
    for kind, field, region in (
        ("sky", req.min_sky, req.min_sky_per_region),
        ("standard", req.min_standards, req.min_standards_per_region),
    ):
        if field:
            out.append(Group(kind, WHOLE_FIELD, field, np.ones(n, bool)))
        if region:
            out += [Group(kind, name, region, regions == name) for name in names]
    return out


@dataclass
class SurveyModel:
    """The assembled program (see the module docstring) over ``cols``."""

    problem: Problem
    cols: np.ndarray  # candidate index of each x column within one exposure
    k: int  # exposures
    targets: np.ndarray  # catalog row of each z column
    groups: list[Group]
    a_ub: object  # sparse (rows, n_vars)
    b_ub: np.ndarray

    @property
    def n_x(self) -> int:
        return self.k * len(self.cols)

    @property
    def n_vars(self) -> int:
        return self.n_x + len(self.targets) + self.k * len(self.groups)

    def z_slice(self) -> slice:
        return slice(self.n_x, self.n_x + len(self.targets))

    def s_slice(self) -> slice:
        return slice(self.n_x + len(self.targets), self.n_vars)

    def class_objective(self, priority: int) -> np.ndarray:
        """Weights of class ``priority`` on the ``z`` columns (to maximise)."""
        cat = self.problem.catalog
        c = np.zeros(self.n_vars)
        sel = cat.priority[self.targets] == priority
        c[self.z_slice()] = np.where(sel, cat.weight[self.targets], 0.0)
        return c

    def choices(self, x: np.ndarray) -> list[np.ndarray]:
        """Chosen candidates of each exposure."""
        m = len(self.cols)
        return [self.cols[x[e * m : (e + 1) * m] > 0.5] for e in range(self.k)]


def build_model(problem: Problem, req: Requirements, allowed: np.ndarray) -> SurveyModel:
    """The program over the candidates ``allowed`` in any exposure (boolean ``(C,)``).

    Long because it stacks four row families into one sparse matrix.
    """
    from scipy.sparse import block_diag, coo_array, csr_array, hstack, vstack

    c = problem.cands
    cols = np.flatnonzero(allowed)
    k, m = req.exposures, len(cols)
    a_one, b_one = _restrict(*constraint_matrix(problem), cols)
    targets, t_col = np.unique(c.target[cols], return_inverse=True)
    groups = requirement_groups(problem, req)
    n_t, n_s = len(targets), k * len(groups)
    n_vars = k * m + n_t + n_s
    blocks = [block_diag([a_one] * k, format="csr")] if a_one.shape[0] else []
    pad = csr_array((blocks[0].shape[0], n_t + n_s)) if blocks else None
    rows = [hstack([blocks[0], pad], format="csr")] if blocks else []
    rhs = [np.tile(b_one, k)] if blocks else []
    # completion: v_t z_t - sum x <= 0
    xr = np.tile(t_col, k)
    comp = coo_array(
        (
            np.concatenate([problem.catalog.visits[targets].astype(float), -np.ones(k * m)]),
            (
                np.concatenate([np.arange(n_t), xr]),
                np.concatenate([k * m + np.arange(n_t), np.arange(k * m)]),
            ),
        ),
        shape=(n_t, n_vars),
    )
    rows.append(comp.tocsr())
    rhs.append(np.zeros(n_t))
    if groups:
        kind = problem.catalog.type[c.target[cols]]
        robot = c.robot[cols]
        ri, ci = [], []
        for g, grp in enumerate(groups):
            members = np.flatnonzero((kind == grp.kind) & grp.robots[robot])
            for e in range(k):
                r = e * len(groups) + g
                ri += [np.full(members.size + 1, r)]
                ci += [e * m + members, [k * m + n_t + r]]
        ri_, ci_ = np.concatenate(ri), np.concatenate([np.asarray(x) for x in ci])
        req_rows = coo_array((-np.ones(len(ri_)), (ri_, ci_)), shape=(n_s, n_vars))
        rows.append(req_rows.tocsr())
        rhs.append(-np.tile([float(g.need) for g in groups], k))
    a_ub = vstack(rows, format="csr")
    return SurveyModel(problem, cols, k, targets, groups, a_ub, np.concatenate(rhs))


def averaged_model(problem: Problem, req: Requirements) -> SurveyModel:
    """One exposure standing for the mean of the K: the joint LP relaxation, K times smaller.

    The joint program (no forbidden or fixed candidates) is symmetric in its
    exposures: permuting them maps solutions to solutions of the same weight. So
    its LP relaxation has an optimum with every exposure equal (average any
    optimum over the K! permutations: the LP is convex), and its value is that of
    the LP over one exposure ``xbar`` with the completion rows
    ``(v_t / K) z_t - sum_{a: t(a)=t} xbar_a <= 0``. Same bound, a third of the
    columns on three exposures (measured on the sdss-v-wok acceptance field:
    4.6 s against 22 s for the top class, the same value to 1e-12). Use it for
    LP bounds only: its integer solutions are not assignments of K exposures.
    """

    model = build_model(problem, replace(req, exposures=1), problem.usable)
    scale = np.ones(model.n_vars)
    scale[model.z_slice()] = 1.0 / req.exposures
    model.a_ub = model.a_ub.multiply(scale[None, :]).tocsr()  # column scaling, exact
    return model
