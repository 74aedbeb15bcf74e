"""The planner's configuration: every tunable of every stage, with its default, unit and range."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from fingertip_grasp_ros.core.geometry.depth_image import DepthCleanupConfig
from fingertip_grasp_ros.core.grasp.realize import RealizationConfig
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig
from fingertip_grasp_ros.core.perception.completion import CompletionConfig
from fingertip_grasp_ros.core.perception.scene import SceneConfig
from fingertip_grasp_ros.core.space.fingertip_space import (
    BARRETT_FINGERTIP_RADII, FingertipSpaceConfig)
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig
from fingertip_grasp_ros.core.space.search import SearchConfig
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


@dataclass(frozen=True)
class PlannerConfig:
    """Every tunable of the planner, with its default, unit and valid range.

    The stage configurations (:class:`SceneConfig`, :class:`FingertipSpaceConfig`,
    :class:`HierarchyConfig`, :class:`SearchConfig`, :class:`RealizationConfig`,
    :class:`ReachabilityConfig`) take the fields of the same name; see them for what each
    means. Planner-level fields:

    Attributes
    ----------
    fingertip_radius : float
        Pad radius r (m); r1 = 0.0115, r2 = 0.026 for the Barrett. Range (0.002, 0.1] m.
    table_margin : float
        Every link of the hand, at pre-shape, closing and closed, stays this far (m) above the
        support plane. Range [0, 0.05] m.
    completion : str
        'mirror': on a single view with a support plane, complete the hidden side by symmetry
        (:mod:`~fingertip_grasp_ros.core.perception.completion`); 'none': plan on what was seen.
    max_rounds : int
        Rounds (Algorithm 1 + realisation) before giving up. Range [1, 10000].
    time_budget : float
        Seconds before giving up (checked between rounds). Range (0, 3600] s.
    grasp_count : int
        k: distinct grasps to collect, ranked by Psi; planning stops at the first when 1.
        Range [1, 100].
    obstacle_voxel : float
        Spacing of the object points used for the palm clearance (m): coarse is enough, the
        exact collision check in realisation has the last word. Range [0.001, 0.05] m.
    surface_spacing : float
        Spacing of the cloud points the collision surface is pivoted over (m): coarser makes
        fewer triangles but loses the border of partial views. Range [0.001, 0.05] m.
    surface_decimation : float
        Quadric error bound (m^4) the pivoted collision surface is simplified to
        (:func:`~fingertip_grasp_ros.core.geometry.surface.reconstruct_surface`): fewer triangles make
        pybullet's closest-point queries, and so realisation, cheaper; 0 keeps every pivoted
        triangle. Range [0, 1e-8].
    """

    fingertip_radius: float = tunable(BARRETT_FINGERTIP_RADII['r1'], 0.002, 0.1,
                                      low_open=True, unit='m')
    target: str = SceneConfig.__dataclass_fields__['target']
    workspace_min: tuple = SceneConfig.__dataclass_fields__['workspace_min']
    workspace_max: tuple = SceneConfig.__dataclass_fields__['workspace_max']
    table_margin: float = tunable(0.005, 0, 0.05, unit='m')
    depth_smoothing: str = DepthCleanupConfig.__dataclass_fields__['depth_smoothing']
    residual_noise: float = DepthCleanupConfig.__dataclass_fields__['residual_noise']
    max_smoothing_px: float = DepthCleanupConfig.__dataclass_fields__['max_smoothing_px']
    flying_pixel_support: int = DepthCleanupConfig.__dataclass_fields__['flying_pixel_support']
    completion: str = CompletionConfig.__dataclass_fields__['completion']
    plane_threshold: float = SceneConfig.__dataclass_fields__['plane_threshold']
    object_clearance: float = SceneConfig.__dataclass_fields__['object_clearance']
    cluster_distance: float = SceneConfig.__dataclass_fields__['cluster_distance']
    obstacle_radius: float = SceneConfig.__dataclass_fields__['obstacle_radius']
    friction: float = SearchConfig.__dataclass_fields__['friction']
    cone_edges: int = SearchConfig.__dataclass_fields__['cone_edges']
    search_cone_edges: int = SearchConfig.__dataclass_fields__['search_cone_edges']
    max_iterations: int = SearchConfig.__dataclass_fields__['max_iterations']
    temperature: float = SearchConfig.__dataclass_fields__['temperature']
    reachability_weight: float = SearchConfig.__dataclass_fields__['reachability_weight']
    clearance_weight: float = SearchConfig.__dataclass_fields__['clearance_weight']
    clearance_candidates: int = SearchConfig.__dataclass_fields__['clearance_candidates']
    normal_weight: float = SearchConfig.__dataclass_fields__['normal_weight']
    max_extension_candidates: int = SearchConfig.__dataclass_fields__[
        'max_extension_candidates']
    levels: int = HierarchyConfig.__dataclass_fields__['levels']
    top_cells: int = HierarchyConfig.__dataclass_fields__['top_cells']
    alpha: float = HierarchyConfig.__dataclass_fields__['alpha']
    max_normal_deviation_deg: float = FingertipSpaceConfig.__dataclass_fields__[
        'max_normal_deviation_deg']
    max_planarity: float = FingertipSpaceConfig.__dataclass_fields__['max_planarity']
    descent_iterations: int = RealizationConfig.__dataclass_fields__['descent_iterations']
    preshape_opening: float = RealizationConfig.__dataclass_fields__['preshape_opening']
    close_step: float = RealizationConfig.__dataclass_fields__['close_step']
    max_residual: float = RealizationConfig.__dataclass_fields__['max_residual']
    squeeze: float = RealizationConfig.__dataclass_fields__['squeeze']
    squeeze_share: float = RealizationConfig.__dataclass_fields__['squeeze_share']
    thickness_width: float = RealizationConfig.__dataclass_fields__['thickness_width']
    closing_reserve: float = RealizationConfig.__dataclass_fields__['closing_reserve']
    candidate_samples: int = RealizationConfig.__dataclass_fields__['candidate_samples']
    min_quality: float = RealizationConfig.__dataclass_fields__['min_quality']
    body_clearance: float = RealizationConfig.__dataclass_fields__['body_clearance']
    attempts: int = RealizationConfig.__dataclass_fields__['attempts']
    perturbation_radius: float = RealizationConfig.__dataclass_fields__['perturbation_radius']
    perturbation_samples: int = RealizationConfig.__dataclass_fields__['perturbation_samples']
    corrections: int = RealizationConfig.__dataclass_fields__['corrections']
    edge_margin: float = RealizationConfig.__dataclass_fields__['edge_margin']
    edge_angle_deg: float = RealizationConfig.__dataclass_fields__['edge_angle_deg']
    spread_window: float = RealizationConfig.__dataclass_fields__['spread_window']
    max_unbalanced: float = RealizationConfig.__dataclass_fields__['max_unbalanced']
    disturbance_friction: float = RealizationConfig.__dataclass_fields__['disturbance_friction']
    disturbance_torque_factor: float = RealizationConfig.__dataclass_fields__[
        'disturbance_torque_factor']
    disturbance_load: float = RealizationConfig.__dataclass_fields__['disturbance_load']
    disturbance_tolerance: float = RealizationConfig.__dataclass_fields__[
        'disturbance_tolerance']
    object_mass: float = RealizationConfig.__dataclass_fields__['object_mass']
    back_off: float = RealizationConfig.__dataclass_fields__['back_off']
    back_off_step: float = RealizationConfig.__dataclass_fields__['back_off_step']
    reachability_samples: int = tunable(20000, 10, 10 ** 7)
    tip_angle_deg: float = ReachabilityConfig.__dataclass_fields__['tip_angle_deg']
    tip_reach: float = ReachabilityConfig.__dataclass_fields__['tip_reach']
    max_rounds: int = tunable(20, 1, 10000)
    time_budget: float = tunable(10.0, 0, 3600, low_open=True, unit='s')
    grasp_count: int = tunable(1, 1, 100)
    obstacle_voxel: float = tunable(0.01, 0.001, 0.05, unit='m')
    surface_spacing: float = tunable(0.003, 0.001, 0.05, unit='m')
    surface_decimation: float = tunable(1e-11, 0, 1e-8, unit='m^4')

    def __post_init__(self):
        validate_tunables(self)

    def stage(self, cls):
        """The configuration of one stage, from the fields of the same name."""
        names = {item.name for item in fields(cls)}
        return cls(**{name: value for name, value in asdict(self).items() if name in names})

    def reachability_config(self) -> ReachabilityConfig:
        return ReachabilityConfig(samples=self.reachability_samples,
                                  tip_angle_deg=self.tip_angle_deg, tip_reach=self.tip_reach)
