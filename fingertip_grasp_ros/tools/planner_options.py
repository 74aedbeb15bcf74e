"""The planner's command-line options (shared by ``plan``, ``replay`` and ``evaluate``) and
the PlannerConfig they make; a bad value is refused naming its option, not the field."""
from __future__ import annotations

import argparse


def add_planner_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--friction', type=float, default=0.5, metavar='MU',
                        help='Coulomb friction coefficient (default 0.5)')
    parser.add_argument('--max-rounds', type=int, default=20, help='restarts of Algorithm 1')
    parser.add_argument('--time-budget', type=float, default=10.0, metavar='SECONDS')
    parser.add_argument('--completion', choices=('mirror', 'none'), default='mirror',
                        help='complete a single view on a table by symmetry (default) or not')


#: The command-line option of each PlannerConfig field the options set.
_OPTIONS = {'fingertip_radius': '--radius', 'friction': '--friction', 'grasp_count': '--grasps',
            'max_rounds': '--max-rounds', 'time_budget': '--time-budget'}


def planner_config(args, **overrides):
    """The PlannerConfig of the options; a bad value is refused naming its option."""
    from fingertip_grasp_ros.core.space.fingertip_space import fingertip_radius
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    try:
        return PlannerConfig(fingertip_radius=fingertip_radius(args.radius),
                             friction=args.friction, max_rounds=args.max_rounds,
                             time_budget=args.time_budget, completion=args.completion,
                             **overrides)
    except ValueError as error:
        field, _, rest = str(error).removeprefix('PlannerConfig.').partition(' ')
        if field not in _OPTIONS:
            raise
        raise ValueError(f'{_OPTIONS[field]} {rest}') from None
