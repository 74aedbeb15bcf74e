"""The grasp planner: fingertip space, hierarchy, Algorithm 1 and realisation, with restarts.

:class:`PlannerConfig` holds every tunable of every stage (one source of truth: the ROS node
derives its parameters from it). :class:`GraspPlanner` keeps the reachability manifold and one
pybullet hand for its life, and caches the per-cloud work (fingertip space, hierarchy,
collision surface) for the last cloud, so planning many times on one cloud is cheap.

A *round* is one run of Algorithm 1 followed by the realisation of its best hypothesis; a failed
round restarts Algorithm 1 (paper Sec. IV-D) until ``max_rounds`` or ``time_budget`` runs out.
A failure is a :class:`PlanResult` with a reason, never an exception.
"""
from __future__ import annotations

import hashlib
import threading
import time
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import (
    MAX_OBJECT_EXTENT, PointCloud, estimate_normals, voxel_downsample)
from fingertip_grasp_ros.core.geometry.depth_image import (
    CleanedDepth, DepthCleanupConfig, clean_depth)
from fingertip_grasp_ros.core.grasp.disturbance import hull_mass
from fingertip_grasp_ros.core.space.fingertip_space import (
    BARRETT_FINGERTIP_RADII, FingertipSpaceConfig, build_fingertip_space)
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.core.perception.completion import Completion, CompletionConfig
from fingertip_grasp_ros.core.perception.one_view import complete_view
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.space.hierarchy import HierarchyConfig, build_hierarchy
from fingertip_grasp_ros.core.hand.reachability import ReachabilityConfig, load_or_build_manifold
from fingertip_grasp_ros.core.grasp.realize import RealizationConfig, Realizer
from fingertip_grasp_ros.core.perception.scene import Scene, SceneConfig
from fingertip_grasp_ros.core.perception.support import prepare_supported_scene
from fingertip_grasp_ros.core.space.search import GraspObjective, SearchConfig, multilevel_search
from fingertip_grasp_ros.core.stopping import PlanningStopped, StopCheck
from fingertip_grasp_ros.core.geometry.surface import reconstruct_surface
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals
from fingertip_grasp_ros.core.grasp.tracking import TrackingVerdict
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

#: Clouds denser than this (metres) are thinned before normals, surface and clearance.
_WORKING_VOXEL = 0.002
#: Half the width of the Barrett's distal link (m): how far its edge reaches from a pad.
PAD_HALF_WIDTH = 0.0115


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


@dataclass(frozen=True)
class Grasp:
    """One realised, checked grasp, in the cloud's frame.

    Attributes
    ----------
    joint_names : tuple of str
        The URDF's joints, :data:`~fingertip_grasp_ros.core.hand.pybullet_hand.JOINT_NAMES`.
    joint_positions : ndarray, shape (8,)
        Radians, in ``joint_names`` order.
    preshape_positions : ndarray, shape (8,)
        The pre-shape the fingers closed from in planning, same order: approach with the hand
        at ``position`` in this pre-shape, then close until contact (the evaluation executes
        it so). Each finger is open by ``preshape_opening`` from the descent's flexion, or
        further where it touched the object there.
    position : ndarray, shape (3,)
        Palm frame (``palm_link``) origin, metres.
    quat_xyzw : ndarray, shape (4,)
        Palm frame orientation (x, y, z, w), unit norm.
    contacts : ndarray, shape (3, 3)
        Realised contacts (fingers 1, 2, 3) on the object.
    contact_normals : ndarray, shape (3, 3)
        Outward object normals at ``contacts``.
    target_contacts : ndarray, shape (3, 3)
        The synthesised contacts C* the realisation aimed at.
    quality : float
        Q of the realised contacts (``cone_edges`` cones).
    residual : float
        Reachability residual R of C*.
    psi : float
        Psi of C* in the search.
    contact_error : float
        Largest distance between a realised and a synthesised contact, metres.
    frame_id : str
    contact_observed : ndarray of bool, shape (3,)
        Whether each realised contact lies on surface the sensor saw (False: on surface shape
        completion inferred).
    unbalanced : float
        The wrench the hand's closing torques leave unbalanced, in object weights
        (:mod:`~fingertip_grasp_ros.core.grasp.equilibrium`).
    load_residual : float
        The largest share of a weight-sized load along +-x, +-y, +-z the grasp leaves
        unresisted (0: it resists them all).
    mass : float
        The object's mass (kg) the checks took.
    """

    joint_names: tuple
    joint_positions: np.ndarray
    preshape_positions: np.ndarray
    position: np.ndarray
    quat_xyzw: np.ndarray
    contacts: np.ndarray
    contact_normals: np.ndarray
    target_contacts: np.ndarray
    quality: float
    residual: float
    psi: float
    contact_error: float
    frame_id: str
    contact_observed: np.ndarray = field(default_factory=lambda: np.ones(3, dtype=bool))
    unbalanced: float = float('nan')
    load_residual: float = float('nan')
    mass: float = float('nan')

    @property
    def observed_contacts(self) -> int:
        """How many of the three contacts lie on observed surface."""
        return int(np.count_nonzero(self.contact_observed))

    def to_dict(self) -> dict:
        """JSON-ready: lists of floats, the quaternion order in the key's name."""
        return {
            'frame_id': self.frame_id,
            'joint_names': list(self.joint_names),
            'joint_positions': self.joint_positions.tolist(),
            'preshape_positions': self.preshape_positions.tolist(),
            'pose': {'frame_id': self.frame_id, 'position': self.position.tolist(),
                     'orientation_xyzw': self.quat_xyzw.tolist()},
            'contacts': self.contacts.tolist(),
            'contact_normals': self.contact_normals.tolist(),
            'target_contacts': self.target_contacts.tolist(),
            'quality': self.quality, 'reachability_residual': self.residual,
            'psi': self.psi, 'contact_error': self.contact_error,
            'contact_observed': [bool(v) for v in self.contact_observed],
            'unbalanced_weights': self.unbalanced, 'load_residual': self.load_residual,
            'mass': self.mass,
        }


#: The :attr:`PlanResult.times` entries of the once-per-cloud work: those of
#: :meth:`GraspPlanner.prepare`, and ``collision_object``, giving pybullet the surface.
PREPARATION_STAGES = ('depth', 'scene', 'normals', 'completion', 'fingertip_space', 'hierarchy',
                      'surface', 'collision_object')


@dataclass
class PlanResult:
    """What :meth:`GraspPlanner.plan` returns.

    Attributes
    ----------
    success : bool
    reason : str
        Why no grasp was found ('' on success).
    grasps : list of Grasp
        Best (highest Psi) first; at most ``grasp_count``.
    rounds : int
        Rounds run.
    unit_count : int
        Fingertip units of the cloud.
    times : dict of str to float
        Seconds per stage: the :data:`PREPARATION_STAGES` (0 when cached), ``search``,
        ``realization``, ``total``.
    evaluations : int
        Objective evaluations over all rounds.
    trace : list of (level, psi, quality, residual)
        Algorithm 1's trace of the round that found the best grasp (else the last round).
    round_reasons : list of str
        Why each failed round failed.
    frame_id : str
    unit_positions : ndarray, shape (M, 3)
        The cloud's fingertip units (empty when there are none).
    unit_cells : ndarray of int, shape (M,)
        Each unit's cell at the level where the search starts (for drawing them).
    scene : Scene or None
        What scene preparation found: the support plane, the objects, the target.
    depth : CleanedDepth or None
        What the depth clean-up measured and did (its ``cloud`` is the cleaned frame).
    completion : str
        How the hidden side was completed: 'mirror' or 'none'.
    stopped : str
        'timeout' or 'cancelled' when the plan was stopped before it ended ('' otherwise);
        grasps found before then are kept.
    unseen_side : ndarray, shape (3,) or None
        When one view on a table gave no grasp: the horizontal direction (unit, cloud frame)
        the object's unseen side faces, away from the camera.
    next_viewpoint : ndarray, shape (3,) or None
        Where a second camera would see that side: the camera's position turned half way
        round the object about the table's normal (cloud frame, metres).
    tracking : TrackingVerdict or None
        From a :class:`~fingertip_grasp_ros.core.planner_tracking.GraspTracker`: whether the
        grasp was re-validated from an earlier frame or planned anew, and why; None from
        :meth:`GraspPlanner.plan` alone.
    """

    success: bool
    reason: str
    grasps: list = field(default_factory=list)
    rounds: int = 0
    unit_count: int = 0
    times: dict = field(default_factory=dict)
    evaluations: int = 0
    trace: list = field(default_factory=list)
    round_reasons: list = field(default_factory=list)
    frame_id: str = ''
    unit_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    unit_cells: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    scene: Scene | None = None
    depth: CleanedDepth | None = None
    completion: str = 'none'
    stopped: str = ''
    unseen_side: np.ndarray | None = None
    next_viewpoint: np.ndarray | None = None
    tracking: TrackingVerdict | None = None

    @property
    def grasp(self) -> Grasp | None:
        """The best grasp, or None."""
        return self.grasps[0] if self.grasps else None

    @property
    def preparation_time(self) -> float:
        """Seconds spent preparing the cloud (the ``times`` of :data:`PREPARATION_STAGES`);
        0 when the planner's cache held it."""
        return sum(self.times.get(stage, 0.0) for stage in PREPARATION_STAGES)

    def to_dict(self) -> dict:
        return {
            'success': self.success, 'reason': self.reason, 'rounds': self.rounds,
            'fingertip_units': self.unit_count, 'evaluations': self.evaluations,
            'times': dict(self.times), 'frame_id': self.frame_id,
            'round_reasons': list(self.round_reasons),
            'scene': None if self.scene is None else self.scene.to_dict(),
            'completion': self.completion,
            'unseen_side': None if self.unseen_side is None else self.unseen_side.tolist(),
            'next_viewpoint': (None if self.next_viewpoint is None
                               else self.next_viewpoint.tolist()),
            'grasps': [g.to_dict() for g in self.grasps],
            'tracking': None if self.tracking is None else self.tracking.to_dict(),
        }


@dataclass(frozen=True, eq=False)
class PreparedCloud:
    """The per-cloud work the planner caches."""

    digest: str
    scene: Scene
    cloud: PointCloud | None
    hierarchy: object
    surface: object
    obstacle_points: np.ndarray
    surface_normals: SurfaceNormals | None
    times: dict
    completion: Completion | None = None
    depth: CleanedDepth | None = None


def cloud_digest(cloud: PointCloud, config: PlannerConfig) -> str:
    """Identifies a cloud and the settings its cached work depends on."""
    digest = hashlib.sha1(np.ascontiguousarray(cloud.points).tobytes())
    if cloud.has_normals:
        digest.update(np.ascontiguousarray(cloud.normals).tobytes())
    for vector in (cloud.viewpoint, cloud.up):
        digest.update(b'-' if vector is None else vector.tobytes())
    digest.update(repr((cloud.frame_id, config.fingertip_radius, config.levels,
                        config.top_cells, config.alpha, config.max_normal_deviation_deg,
                        config.max_planarity, config.obstacle_voxel,
                        config.surface_spacing, config.surface_decimation,
                        config.stage(SceneConfig), config.stage(DepthCleanupConfig))).encode())
    if cloud.pixels is not None:  # the depth clean-up reads the image
        digest.update(np.ascontiguousarray(cloud.pixels).tobytes())
    return digest.hexdigest()


class GraspPlanner:
    """Plans precision grasps for the Barrett hand on point clouds.

    Parameters
    ----------
    config : PlannerConfig
    urdf_path : str, optional
        The hand's URDF; the package's by default.
    manifold : ReachabilityManifold, optional
        Built (or loaded from the cache) on first use when not given.
    search : callable, optional
        ``search(objective, rng, exclude=tried) -> SearchResult`` run in each round; Algorithm 1
        (:func:`~fingertip_grasp_ros.core.space.search.multilevel_search`) by default. The
        evaluation passes the baselines of :mod:`~fingertip_grasp_ros.core.space.baselines` here.

    Not thread-safe: one planner per thread (each owns a pybullet client). Call :meth:`close`
    (or use it as a context manager) to free the client.
    """

    def __init__(self, config: PlannerConfig = PlannerConfig(), urdf_path: str | None = None,
                 manifold=None, search=None):
        self.config = config
        self.search = multilevel_search if search is None else search
        self.urdf_path = urdf_path
        self._manifold = manifold
        self._hand = None
        self._prepared = None
        self._loaded_surface = None

    # -- resources -------------------------------------------------------------------------
    @property
    def manifold(self):
        """The reachability manifold (loaded, or built once per machine, on first use)."""
        return self.load_manifold()

    def load_manifold(self, progress=None):
        """Load the reachability manifold from the cache, or build it (once per machine, tens
        of seconds; ``progress(done, total)`` follows the build). :meth:`plan` calls it before
        its clock starts, so the build never counts against a time budget."""
        if self._manifold is None:
            self._manifold = load_or_build_manifold(self.config.reachability_config(),
                                                    self.urdf_path, progress=progress)
        return self._manifold

    @property
    def hand(self) -> BarrettHand:
        if self._hand is None:
            self._hand = BarrettHand(self.urdf_path)
        return self._hand

    def close(self) -> None:
        """Free the pybullet client (a later plan makes a new one)."""
        if self._hand is not None:
            self._hand.close()
            self._hand = None
        self._loaded_surface = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- per cloud -------------------------------------------------------------------------
    def prepare(self, cloud: PointCloud, progress=None) -> tuple[PreparedCloud, bool]:
        """Scene, fingertip space, hierarchy and collision surface of ``cloud``, cached for
        the last cloud; and whether they were just computed (False: from the cache).
        ``progress(stage, 0, nan)``, when given, is called as each stage starts.

        Raises
        ------
        ValueError
            When the object is too large for the hand, or no surface can be made of it.
        """
        config = self.config
        digest = cloud_digest(cloud, config)
        if self._prepared is not None and self._prepared.digest == digest:
            return self._prepared, False
        times = {}

        def starting(stage):
            if progress is not None:
                progress(stage, 0, float('nan'))
        starting('depth')
        start = time.perf_counter()
        depth = clean_depth(cloud, config.stage(DepthCleanupConfig))
        cloud = depth.cloud
        times['depth'] = time.perf_counter() - start
        starting('scene')
        start = time.perf_counter()
        scene = prepare_supported_scene(cloud, config.stage(SceneConfig))
        times['scene'] = time.perf_counter() - start
        if scene.target is None:
            self._prepared = PreparedCloud(digest, scene, None, None, None, np.zeros((0, 3)),
                                           None, times, depth=depth)
            return self._prepared, True
        extent = float(np.max(scene.target.extent))
        if extent > MAX_OBJECT_EXTENT:
            raise ValueError(f'the object is {extent:.3g} m across, more than '
                             f'{MAX_OBJECT_EXTENT:g} m: not one a Barrett hand grasps (are the '
                             'units metres?)')
        starting('normals')
        start = time.perf_counter()
        working = voxel_downsample(scene.target, _WORKING_VOXEL)
        if not working.has_normals:
            working = estimate_normals(working, radius=config.fingertip_radius / 2)
        times['normals'] = time.perf_counter() - start
        starting('completion')
        start = time.perf_counter()
        completion = self._complete(cloud, working, scene)
        working = completion.cloud
        times['completion'] = time.perf_counter() - start
        starting('fingertip_space')
        start = time.perf_counter()
        space = build_fingertip_space(working, config.fingertip_radius,
                                      config.stage(FingertipSpaceConfig))
        if scene.plane is not None:
            # A pad lower than its distal link's half width (plus the margin) above the table
            # puts the link in the table, whichever way the finger turns.
            high = scene.plane.height(space.positions) >= config.table_margin + PAD_HALF_WIDTH
            space = replace(space, positions=space.positions[high],
                            normals=space.normals[high], observed=space.observed[high])
        times['fingertip_space'] = time.perf_counter() - start
        starting('hierarchy')
        start = time.perf_counter()
        hierarchy = build_hierarchy(space, config.stage(HierarchyConfig)) if len(space) else None
        times['hierarchy'] = time.perf_counter() - start
        starting('surface')
        start = time.perf_counter()
        # The hand avoids the objects next to the target too: one collision surface of both.
        collision = _with_obstacles(working, scene, config.fingertip_radius)
        surface = (reconstruct_surface(collision, config.surface_spacing,
                                       config.surface_decimation) if len(space) >= 3 else None)
        times['surface'] = time.perf_counter() - start
        obstacles = voxel_downsample(collision, config.obstacle_voxel).points
        self._prepared = PreparedCloud(digest, scene, working, hierarchy, surface, obstacles,
                                       SurfaceNormals(working.points, working.normals), times,
                                       completion, depth)
        return self._prepared, True

    def _complete(self, cloud: PointCloud, working: PointCloud, scene: Scene) -> Completion:
        """The target completed when it is one view on a support (seen or inferred) and
        ``completion`` asks for it; else as it is, saying why
        (:mod:`~fingertip_grasp_ros.core.perception.one_view`)."""
        return complete_view(cloud, working, scene, self.config.stage(CompletionConfig))

    def plan(self, cloud: PointCloud, rng: np.random.Generator | None = None,
             cancel: threading.Event | None = None, deadline: float | None = None,
             progress=None) -> PlanResult:
        """Plan up to ``grasp_count`` grasps on ``cloud``.

        Parameters
        ----------
        cloud : PointCloud
            The object, in its sensor's or any frame; normals are estimated when missing.
        rng : numpy.random.Generator, optional
        cancel : threading.Event, optional
            Set it to stop planning; the result's reason says so.
        deadline : float, optional
            ``time.monotonic()`` value after which planning stops with reason 'timeout'.
            Both are checked inside rounds too (:mod:`~fingertip_grasp_ros.core.stopping`):
            a plan stops within milliseconds of them, once its cloud is prepared.
        progress : callable, optional
            ``progress(stage, rounds, best_quality)`` as each stage starts: the
            :data:`PREPARATION_STAGES` (those of :meth:`prepare` only when the cloud is not
            cached), then ``search`` and ``realization`` in each round; ``rounds`` is the
            number of rounds completed, ``best_quality`` the Q of the best grasp realised so
            far (NaN before the first). It runs in the planning thread and must be quick.

        Returns
        -------
        PlanResult
        """
        rng = np.random.default_rng() if rng is None else rng
        config = self.config
        self.load_manifold()  # before the clock: a first build is offline work, not planning
        started = time.perf_counter()
        budget_end = time.monotonic() + config.time_budget
        result = PlanResult(False, '', frame_id=cloud.frame_id)
        try:
            prepared, fresh = self.prepare(cloud, progress)
        except ValueError as error:
            result.reason = f'cannot use the cloud: {error}'
            result.times['total'] = time.perf_counter() - started
            return result
        result.times.update({k: (v if fresh else 0.0) for k, v in prepared.times.items()})
        result.scene = scene = prepared.scene
        result.depth = prepared.depth
        if scene.target is None:
            result.reason = f'no object above the support plane ({scene.describe()})'
            result.times['total'] = time.perf_counter() - started
            return result
        hierarchy = prepared.hierarchy
        result.unit_count = 0 if hierarchy is None else len(hierarchy.space)
        if hierarchy is not None:
            result.unit_positions = hierarchy.space.positions
            result.unit_cells = hierarchy.labels[hierarchy.search_top_level]
        if result.unit_count < 3:
            result.reason = (f'no fingertip units: {result.unit_count} found at r = '
                             f'{config.fingertip_radius * 1000:.1f} mm (3 needed); the cloud '
                             'is too small, too sparse or too curved for the pad')
            result.times['total'] = time.perf_counter() - started
            return result

        if progress is not None:
            progress('collision_object', 0, float('nan'))
        start = time.perf_counter()
        if self._loaded_surface is not prepared.surface:
            # pybullet does not free a removed concave mesh's memory: a fresh client per new
            # surface keeps a long-running node's memory flat.
            self.close()
            self.hand.load_object(prepared.surface)
            if scene.plane is not None:
                self.hand.load_support_plane(scene.plane.normal, scene.plane.offset,
                                             config.table_margin)
            self._loaded_surface = prepared.surface
            result.times['collision_object'] = time.perf_counter() - start
        else:
            result.times['collision_object'] = 0.0
        search_config = config.stage(SearchConfig)
        stop = StopCheck(deadline, cancel)
        objective = GraspObjective(hierarchy, self.manifold, search_config,
                                   prepared.obstacle_points, scene.plane, config.table_margin,
                                   stop)
        completion = prepared.completion
        result.completion = completion.method
        alternatives = [SurfaceNormals(h.cloud.points, h.cloud.normals)
                        for h in completion.hypotheses[1:]]
        mass = config.object_mass or hull_mass(prepared.cloud.points)
        realizer = Realizer(self.hand, self.manifold, prepared.surface_normals,
                            hierarchy.space.centroid, config.friction, objective.torque_scale,
                            config.cone_edges, config.stage(RealizationConfig), alternatives,
                            stop, mass)
        observed = prepared.cloud.observed_mask
        result.times['search'] = result.times['realization'] = 0.0
        found, traces, tried = {}, {}, set()

        def starting(stage):  # rounds completed so far: this one is not
            if progress is not None:
                best = max((g.quality for g in found.values()), default=float('nan'))
                progress(stage, result.rounds - 1, best)
        while True:
            if result.rounds >= config.max_rounds or time.monotonic() > budget_end:
                break
            try:
                stop.check()
                result.rounds += 1
                starting('search')
                start = time.perf_counter()
                outcome = self.search(objective, rng, exclude=tried)
                result.times['search'] += time.perf_counter() - start
                if outcome.cells not in tried and outcome.evaluation.below_support == 0:
                    starting('realization')
                    start = time.perf_counter()
                    targets, normals = objective.contacts(0, outcome.cells)
                    realised = realizer.realize(targets, normals, outcome.evaluation.sample)
                    result.times['realization'] += time.perf_counter() - start
            except PlanningStopped as stopped:  # what this round found is dropped
                result.stopped = result.reason = stopped.reason
                break
            if outcome.cells in tried:
                result.round_reasons.append('the search returned a hypothesis already tried')
                continue
            tried.add(outcome.cells)
            if outcome.evaluation.below_support > 0:  # refused before any realisation
                result.round_reasons.append(
                    f'the hand would come from below the table (its palm '
                    f'{outcome.evaluation.below_support * 1000:.0f} mm too low)')
                result.trace = outcome.trace
                continue
            # A hypothesis that is not force closure is realised all the same (the paper
            # restarts, Sec. V-A check a): the realised contacts are what is judged.
            if not realised.success:
                result.round_reasons.append(realised.reason)
                result.trace = outcome.trace
                continue
            key = tuple(sorted(outcome.cells))
            if key not in found:
                found[key] = Grasp(JOINT_NAMES, realised.joint_positions,
                                   realised.preshape_positions, realised.position,
                                   realised.quat_xyzw, realised.contacts,
                                   realised.contact_normals, np.array(targets),
                                   realised.quality, outcome.evaluation.residual,
                                   outcome.evaluation.psi, realised.contact_error,
                                   cloud.frame_id, observed[prepared.surface_normals.nearest(
                                       realised.contacts)], realised.unbalanced,
                                   realised.load_residual, mass)
                traces[key] = outcome.trace
            if len(found) >= config.grasp_count:
                break
        result.evaluations = objective.evaluations
        # grasps on more observed contacts first (they do not rely on the completion), then
        # the better balanced under the hand's own torques, then Psi
        ranked = sorted(found, key=lambda k: (-found[k].observed_contacts,
                                              round(found[k].unbalanced, 1),
                                              -found[k].psi))[:config.grasp_count]
        result.grasps = [found[key] for key in ranked]
        result.success = bool(ranked)
        if result.success:
            result.reason = ''
            result.trace = traces[ranked[0]]
        elif not result.reason:
            last = result.round_reasons[-1] if result.round_reasons else 'no round ran'
            result.reason = (f'no stable grasp in {result.rounds} rounds '
                             f'({time.perf_counter() - started:.1f} s); last: {last}')
            result.unseen_side, result.next_viewpoint = _unseen_side(prepared)
            if result.unseen_side is not None:
                a, b = result.unseen_side, result.next_viewpoint
                result.reason += (
                    f'. From this view: the object\'s far side, facing ({a[0]:.2f}, '
                    f'{a[1]:.2f}, {a[2]:.2f}) in "{result.frame_id}", was not seen; a camera '
                    f'near ({b[0]:.2f}, {b[1]:.2f}, {b[2]:.2f}) would see it')
        if not result.success and scene.warnings:
            result.reason += ''.join(f'; warning: {w}' for w in scene.warnings)
        result.times['total'] = time.perf_counter() - started
        return result


def _with_obstacles(working: PointCloud, scene: Scene, radius: float) -> PointCloud:
    """``working`` (the target, with normals) and the scene's obstacle points (their normals
    estimated towards the same viewpoint), in one cloud for the collision surface."""
    if len(scene.obstacles) == 0:
        return working
    others = voxel_downsample(PointCloud(scene.obstacles, viewpoint=working.viewpoint,
                                         frame_id=working.frame_id), _WORKING_VOXEL)
    if len(others) < 3:
        return working
    others = estimate_normals(others, radius=radius / 2)
    return PointCloud(np.vstack([working.points, others.points]),
                      np.vstack([working.normals, others.normals]),
                      viewpoint=working.viewpoint, frame_id=working.frame_id)


def _unseen_side(prepared: PreparedCloud):
    """For one view of an object on a support plane: the horizontal direction its unseen
    side faces (unit, away from the camera) and where a camera would see it (the viewpoint
    turned 180 degrees about the plane's normal through the object's centre); else None,
    None."""
    plane, cloud = prepared.scene.plane, prepared.cloud
    if plane is None or cloud is None or cloud.viewpoint is None:
        return None, None
    centre = cloud.points[cloud.observed_mask].mean(axis=0)
    offset = cloud.viewpoint - centre
    upward = (offset @ plane.normal) * plane.normal
    across = offset - upward
    if np.linalg.norm(across) < 1e-6:
        return None, None  # looking straight down: no side is hidden
    return -across / np.linalg.norm(across), centre - across + upward
