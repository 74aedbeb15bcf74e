"""The planner's configuration: every public tunable of every stage, in one flat config.

Each tunable is declared once, in its stage's dataclass (:func:`~fingertip_grasp_ros.core.
tunables.tunable`: default, range, unit and a one-line description). :class:`PlannerConfig`
is generated from the stages' public fields (:func:`~fingertip_grasp_ros.core.tunables.
flat_config`), and the ROS parameters, their descriptors, ``config/planner.yaml`` and the
parameter table of ``msg_docs/planner_node.md`` are generated from it: a new tunable is one
field in one stage.
"""
from __future__ import annotations

from dataclasses import dataclass

from fingertip_grasp_ros.core.geometry.depth_image import DepthCleanupConfig
from fingertip_grasp_ros.core.grasp.realization_config import RealizationConfig
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig
from fingertip_grasp_ros.core.hand.trajectory import ExecutionConfig
from fingertip_grasp_ros.core.perception.completion import CompletionConfig
from fingertip_grasp_ros.core.perception.scene import SceneConfig
from fingertip_grasp_ros.core.space.fingertip_space import (
    BARRETT_FINGERTIP_RADII, FingertipSpaceConfig)
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig
from fingertip_grasp_ros.core.space.search import SearchConfig
from fingertip_grasp_ros.core.tunables import (
    choice, flat_config, public_fields, tunable, validate_tunables)


@dataclass(frozen=True)
class PreparationConfig:
    """The planner's own tunables of the once-per-cloud work
    (:mod:`~fingertip_grasp_ros.core.planner_preparation`).

    Attributes
    ----------
    fingertip_radius : float
        Pad radius r (m); r1 = 0.0115, r2 = 0.026 for the Barrett.
    table_margin : float
        Every link of the hand, at pre-shape, closing and closed, stays this far (m) above the
        support plane; fingertip units lower than it (plus a distal link's half width) are
        dropped.
    obstacle_voxel : float
        Spacing of the object points used for the palm clearance (m): coarse is enough, the
        exact collision check in realisation has the last word.
    surface_spacing : float
        Spacing of the cloud points the collision surface is pivoted over (m): coarser makes
        fewer triangles but loses the border of partial views.
    surface_decimation : float
        Quadric error bound (m^4) the pivoted collision surface is simplified to
        (:func:`~fingertip_grasp_ros.core.geometry.surface.reconstruct_surface`): fewer
        triangles make pybullet's closest-point queries, and so realisation, cheaper; 0 keeps
        every pivoted triangle.
    parallel_stages : str
        'parallel': the collision surface is built on the machine's second core (a worker
        process, :mod:`~fingertip_grasp_ros.core.second_core`) while the fingertip space,
        the hierarchy and the first search run; 'serial': every stage in the planning
        thread. The plans are the same either way. (Not on/off: YAML, and so a ROS
        parameter given on the command line, reads those as booleans.)
    """

    fingertip_radius: float = tunable(
        BARRETT_FINGERTIP_RADII['r1'], 0.002, 0.1, low_open=True, unit='m',
        doc='fingertip pad radius r (Barrett r1 = 0.0115, r2 = 0.026)')
    table_margin: float = tunable(
        0.005, 0, 0.05, unit='m',
        doc='every link of the hand stays this far above the support plane')
    obstacle_voxel: float = tunable(
        0.01, 0.001, 0.05, unit='m', doc='spacing of the object points for the palm clearance')
    surface_spacing: float = tunable(
        0.003, 0.001, 0.05, unit='m',
        doc='spacing of the cloud points the collision surface is made of')
    surface_decimation: float = tunable(
        1e-11, 0, 1e-8, unit='m^4',
        doc='largest quadric error (area-weighted squared distance) an edge collapse of the '
            'collision surface may add (0: no simplification)')
    parallel_stages: str = choice(
        'parallel', ('parallel', 'serial'),
        doc='collision surface built in a worker process on the second core beside the '
            'fingertip space and the first search (serial: all in the planning thread; the '
            'same grasps)')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class RoundsConfig:
    """When the planner stops restarting (:meth:`~fingertip_grasp_ros.core.planner.
    GraspPlanner.plan`).

    Attributes
    ----------
    max_rounds : int
        Rounds (Algorithm 1 + realisation) before giving up.
    margin_rounds : int
        Once a grasp under the inferred-surface margin (``inferred_min_quality``) is found,
        at most this many more rounds look for one within it before the grasps under it
        count towards ``grasp_count``: a bounded price for a one-view grasp that holds.
    time_budget : float
        Seconds before giving up (checked between rounds).
    grasp_count : int
        k: distinct grasps to collect, ranked by Psi; planning stops at the first when 1.
    """

    max_rounds: int = tunable(20, 1, 10000, doc='restarts of Algorithm 1 before giving up')
    margin_rounds: int = tunable(3, 0, 10000,
                                 doc='rounds searched on for a grasp within the inferred-surface '
                                     'margin once one under it is found')
    time_budget: float = tunable(10.0, 0, 3600, low_open=True, unit='s',
                                 doc='seconds of restarts before giving up')
    grasp_count: int = tunable(1, 1, 100,
                               doc='k best distinct grasps published on grasp/candidates')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
@flat_config(PreparationConfig, DepthCleanupConfig, SceneConfig, CompletionConfig,
             FingertipSpaceConfig, HierarchyConfig, SearchConfig, RealizationConfig,
             ReachabilityConfig, RoundsConfig, ExecutionConfig)
class PlannerConfig:
    """Every public tunable of the planner, with its default, unit and valid range.

    One field for each public field of the stage configurations (:attr:`STAGES`:
    :class:`PreparationConfig`,
    :class:`~fingertip_grasp_ros.core.geometry.depth_image.DepthCleanupConfig`,
    :class:`~fingertip_grasp_ros.core.perception.scene.SceneConfig`,
    :class:`~fingertip_grasp_ros.core.perception.completion.CompletionConfig`,
    :class:`~fingertip_grasp_ros.core.space.fingertip_space.FingertipSpaceConfig`,
    :class:`~fingertip_grasp_ros.core.space.hierarchy.HierarchyConfig`,
    :class:`~fingertip_grasp_ros.core.space.search.SearchConfig`,
    :class:`~fingertip_grasp_ros.core.grasp.realize.RealizationConfig`,
    :class:`~fingertip_grasp_ros.core.hand.reachability.ReachabilityConfig` (``samples`` as
    ``reachability_samples``), :class:`RoundsConfig`,
    :class:`~fingertip_grasp_ros.core.hand.trajectory.ExecutionConfig`), of the same name, default and range;
    see them for what each means. ``stage(cls)`` builds one stage's config from these fields.
    ``PlannerConfig(fingertip_radius=0.026, grasp_count=3)`` sets any of them by keyword.
    """

    def __post_init__(self):
        validate_tunables(self)

    def reachability_config(self) -> ReachabilityConfig:
        """The reachability manifold's configuration (``stage(ReachabilityConfig)``)."""
        return self.stage(ReachabilityConfig)


#: Fields that cannot change for a planner's life: the reachability manifold is built once.
READ_ONLY = frozenset(public.name for public in public_fields(ReachabilityConfig))

