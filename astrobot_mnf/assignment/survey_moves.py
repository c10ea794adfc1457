"""The moves between the exposures of a survey field, planned without folding.

Between two exposures the robots go from one configuration to the next. The
reconfiguration planner (:func:`astrobot_mnf.coordination.reconfigure.plan_direct`)
plans that move directly; this module plans each consecutive pair of a planned
survey (:class:`~.survey_run.SurveyResult`) and reports its motion time beside the
way through the fold (the first exposure's plan backwards, then the next one's) and
the lower bound (the largest joint travel of any robot at full speed). See
``docs/survey.md`` and ``docs/reconfiguration.md``.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.assignment.output import to_targets


def plan_moves(result, run_config) -> list[dict]:
    """Plan the move from each planned exposure to the next.

    Parameters
    ----------
    result : SurveyResult
        A survey field whose exposures were planned (``AssignConfig.plan``).
    run_config : RunConfig
        The planner's settings (its speed gives the motion times).

    Returns
    -------
    list of dict
        One per move: ``from``, ``to`` (1-based exposures), ``direct_motion_s``,
        ``via_fold_motion_s``, ``lower_bound_s``, ``completeness`` (of the next
        exposure's targets), ``collisions``, ``reached``/``assigned``, ``wall_s``.
        Empty when fewer than two exposures were planned.
    """
    from astrobot_mnf.coordination.reconfigure import plan_direct
    from astrobot_mnf.targets import assign_targets
    from astrobot_mnf.trajectories.timing import lower_bound_s

    loops, problem = result.loops, result.problem
    moves: list[dict] = []
    for e in range(len(loops) - 1):
        here, there = loops[e].outcome, loops[e + 1].outcome
        if here is None or there is None:
            continue
        start = np.asarray(here.paths[-1], dtype=float)
        goal = assign_targets(problem.model, to_targets(problem, result.choices[e + 1]))
        out = plan_direct(problem.model, start, goal, run_config)
        moves.append(
            {
                "from": e + 1,
                "to": e + 2,
                "direct_motion_s": float(out.motion_time_s),
                # this exposure's plan run backwards to the fold, then the next one's
                "via_fold_motion_s": float(here.motion_time_s + there.motion_time_s),
                "lower_bound_s": float(
                    lower_bound_s(start, np.asarray(out.paths[-1]), run_config.speed_deg_s)
                ),
                "completeness": float(out.completeness),
                "reached": int(out.reached[out.has_target].sum()),
                "assigned": int(out.has_target.sum()),
                "collisions": int(out.collisions),
                "wall_s": float(out.wall_s),
            }
        )
    return moves
