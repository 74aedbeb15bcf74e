"""The grasp planner: fingertip space, hierarchy, Algorithm 1 and realisation, with restarts.

:class:`~fingertip_grasp_ros.core.planner_config.PlannerConfig` holds every tunable of every
stage (one source of truth: the ROS node derives its parameters from it). :class:`GraspPlanner`
keeps the reachability manifold and one pybullet hand for its life, and caches the per-cloud
work (:mod:`~fingertip_grasp_ros.core.planner_preparation`) for the last cloud, so planning
many times on one cloud is cheap.

A *round* is one run of Algorithm 1 followed by the realisation of its best hypothesis; a failed
round restarts Algorithm 1 (paper Sec. IV-D) until ``max_rounds`` or ``time_budget`` runs out.
A failure is a :class:`~fingertip_grasp_ros.core.planner_results.PlanResult` with a reason,
never an exception.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.grasp.disturbance import hull_mass
from fingertip_grasp_ros.core.grasp.realization_config import RealizationConfig
from fingertip_grasp_ros.core.grasp.realize import Realizer
from fingertip_grasp_ros.core.grasp.shape_hypotheses import ShapeHypothesis
from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.core.hand.trajectory import (
    PREGRASP_DISTANCE, ExecutionConfig, hand_trajectory, palm_path)
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.reachability import load_or_build_manifold
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_failure import failure_reason, unseen_side
from fingertip_grasp_ros.core.planner_preparation import (
    PreparationSettings, PreparedCloud, cloud_digest, prepare_cloud, preparation_key, timed)
from fingertip_grasp_ros.core.planner_results import PREPARATION_STAGES, Grasp, PlanResult
from fingertip_grasp_ros.core.second_core import warm
from fingertip_grasp_ros.core.space.search import GraspObjective, SearchConfig, multilevel_search
from fingertip_grasp_ros.core.stopping import PlanningStopped, StopCheck

__all__ = ['GraspPlanner', 'PlannerConfig', 'Grasp', 'PlanResult', 'PREPARATION_STAGES',
           'PreparedCloud', 'cloud_digest', 'ObjectTarget', 'ApproachConstraint']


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
        if self.config.parallel_stages == 'parallel':
            warm('fingertip_grasp_ros.core.geometry.surface', 'open3d')  # once a process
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
    def prepare(self, cloud: PointCloud, progress=None, target: ObjectTarget | None = None
                ) -> tuple[PreparedCloud, bool]:
        """Scene, fingertip space, hierarchy and collision surface of ``cloud``
        (:func:`~fingertip_grasp_ros.core.planner_preparation.prepare_cloud`), cached for the
        last cloud under a key of the cloud and every setting the work reads (so a changed
        :attr:`config` is never served stale work); and whether they were just computed
        (False: from the cache). ``progress(stage, 0, nan)``, when given, is called as each
        stage starts; ``target`` names the object (see :meth:`plan`).

        Raises
        ------
        ValueError
            When the object is too large for the hand, or no surface can be made of it.
        """
        prepared, fresh = self._prepare(cloud, cloud_digest(cloud), progress, target)
        prepared.surface  # noqa: B018  (made on the second core: its error is raised here)
        return prepared, fresh

    def _prepare(self, cloud: PointCloud, digest: str, progress, target=None
                 ) -> tuple[PreparedCloud, bool]:
        settings = PreparationSettings.of(self.config, target)
        key = preparation_key(digest, settings)
        if self._prepared is not None and self._prepared.key == key:
            return self._prepared, False
        if self._prepared is not None and self._prepared.surface_job is not None:
            self._prepared.surface_job.cancel()  # not needed if not started
        announce = None if progress is None else (lambda stage: progress(stage, 0, float('nan')))
        self._prepared = prepare_cloud(cloud, settings, key, announce)
        return self._prepared, True

    def plan(self, cloud: PointCloud, rng: np.random.Generator | None = None,
             cancel: threading.Event | None = None, deadline: float | None = None,
             progress=None, seed: int | None = None, target: ObjectTarget | None = None,
             approach: ApproachConstraint | None = None) -> PlanResult:
        """Plan up to ``grasp_count`` grasps on ``cloud``.

        Parameters
        ----------
        cloud : PointCloud
            The object, in its sensor's or any frame; normals are estimated when missing.
        rng : numpy.random.Generator, optional
            The plan's randomness (a fresh generator when neither it nor ``seed`` is given).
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
        seed : int, optional
            A non-negative seed instead of ``rng``: the generator is drawn from it and the
            cloud's digest, so one seed on one cloud gives one plan.
        target : ObjectTarget, optional
            The object to grasp: a point, point indices or an image region
            (:mod:`~fingertip_grasp_ros.core.perception.target`); without one the scene's
            ``target`` rule chooses. A target that names no object gives no grasp, with a
            reason that starts 'no object' and names the nearest object's distance.
        approach : ApproachConstraint, optional
            An allowed approach cone and palm box (the cloud's frame), applied in the search
            and in realisation's candidate hands
            (:mod:`~fingertip_grasp_ros.core.hand.approach`); every grasp answered is inside
            it, and a plan that finds none names it in its reason.

        Returns
        -------
        PlanResult

        Raises
        ------
        ValueError
            When both ``rng`` and ``seed`` are given, or ``seed`` is negative.
        """
        digest = cloud_digest(cloud)
        if seed is not None:
            if rng is not None:
                raise ValueError('give plan() an rng or a seed, not both')
            rng = seeded_generator(seed, digest)
        rng = np.random.default_rng() if rng is None else rng
        config = self.config
        self.load_manifold()  # before the clock: a first build is offline work, not planning
        started = time.perf_counter()
        budget_end = time.monotonic() + config.time_budget
        result = PlanResult(False, '', frame_id=cloud.frame_id)
        try:
            prepared, fresh = self._prepare(cloud, digest, progress, target)
        except ValueError as error:
            return _cannot_use(result, error, started)
        result.times.update({k: (v if fresh else 0.0) for k, v in prepared.times.items()})
        result.scene = scene = prepared.scene
        # what the clean-up found, not the cleaned frame: answers are kept (a node keeps its
        # last ones), and a 640x480 frame is 9 MiB
        result.depth = None if prepared.depth is None else replace(prepared.depth, cloud=None)
        if scene.target is None:
            result.reason = (f'no object: {scene.target_note}' if scene.target_note else
                             f'no object above the support plane ({scene.describe()})')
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

        stop = StopCheck(deadline, cancel)
        objective = GraspObjective(hierarchy, self.manifold, config.stage(SearchConfig),
                                   prepared.obstacle_points, scene.plane, config.table_margin,
                                   stop, approach, config.preshape_opening)
        completion = prepared.completion
        result.completion = completion.method
        alternatives = [ShapeHypothesis.of(h.cloud.points, h.cloud.normals, h.kind,
                                           config.object_mass)
                        for h in completion.hypotheses[1:]]
        mass = config.object_mass or hull_mass(prepared.cloud.points)

        def realizer():  # at the first realisation: the surface may still be in the making
            try:
                self._load_collision_object(prepared, result.times, progress)
            except ValueError as error:  # no surface: only this is the cloud's fault
                raise _NoSurface(error) from error
            return Realizer(self.hand, self.manifold, prepared.surface_normals,
                            hierarchy.space.centroid, config.friction, objective.torque_scale,
                            config.cone_edges, config.stage(RealizationConfig), alternatives,
                            stop, mass, approach,
                            # complete scans have no margin: their plans do not move
                            None if completion.method == 'none'
                            else ~prepared.cloud.observed_mask)
        try:
            found = self._run_rounds(result, prepared, objective, realizer, rng, stop,
                                     budget_end, mass, progress)
            if not found and prepared.surface_job is not None:
                try:
                    prepared.surface  # noqa: B018  (a surface that cannot be made says so)
                except ValueError as error:
                    raise _NoSurface(error) from error
        except _NoSurface as error:  # the collision surface, made on the second core
            return _cannot_use(PlanResult(False, '', frame_id=cloud.frame_id),
                               error.__cause__, started)
        job = prepared.surface_job
        if fresh and job is not None and job.done() and job.pid != os.getpid():
            result.times['surface_worker'] = job.seconds
        result.evaluations = objective.evaluations
        # within the margin first, then more observed contacts (less reliance on the
        # completion), then the better balanced under the hand's own torques, then Psi
        ranked = sorted(found, key=lambda k: (bool(found[k][2]),
                                              -found[k][0].observed_contacts,
                                              round(found[k][0].unbalanced, 1),
                                              -found[k][0].psi))[:config.grasp_count]
        result.grasps = [_execution_ready(found[key][0], config.stage(ExecutionConfig),
                                          _up(prepared, cloud)) for key in ranked]
        result.success = bool(ranked)
        if result.success:
            result.reason = ''
            result.trace = found[ranked[0]][1]
        elif not result.reason:
            result.unseen_side, result.next_viewpoint = unseen_side(prepared)
            result.reason = failure_reason(result, time.perf_counter() - started)
            if approach is not None and approach.active:
                result.reason += f'; every grasp had to be within {approach.describe()}'
        if not result.success and scene.warnings:
            result.reason += ''.join(f'; warning: {w}' for w in scene.warnings)
        result.times['total'] = time.perf_counter() - started
        return result

    def _load_collision_object(self, prepared: PreparedCloud, times: dict, progress) -> None:
        """Give pybullet the prepared collision surface (and the support plane), unless it
        holds it already; ``times['collision_object']`` is 0 then, and otherwise includes
        the wait for the second core's surface.

        Raises
        ------
        ValueError
            When no surface could be made of the object.
        """
        if progress is not None:
            progress('collision_object', 0, float('nan'))
        times['collision_object'] = 0.0
        if self._loaded_surface is not None and self._loaded_surface is prepared.surface_job:
            return
        with timed(times, 'collision_object'):
            # pybullet does not free a removed concave mesh's memory: a fresh client per new
            # surface keeps a long-running node's memory flat.
            surface = prepared.surface
            self.close()
            self.hand.load_object(surface)
            plane = prepared.scene.plane
            if plane is not None:
                self.hand.load_support_plane(plane.normal, plane.offset,
                                             self.config.table_margin)
            self._loaded_surface = prepared.surface_job

    def _run_rounds(self, result: PlanResult, prepared: PreparedCloud,
                    objective: GraspObjective, make_realizer, rng: np.random.Generator,
                    stop: StopCheck, budget_end: float, mass: float, progress) -> dict:
        """Run rounds until ``grasp_count`` distinct grasps, ``max_rounds``, the time budget
        or a stop; each failed round's reason, the rounds and the stage times go to
        ``result``; ``make_realizer()`` gives the Realizer at the first realisation. Returns
        ``{sorted cells: (Grasp, trace, margin)}``; a grasp under the margin (``margin`` not
        '') counts towards ``grasp_count`` only ``margin_rounds`` rounds after the first."""
        config = self.config
        realizer = None
        observed = prepared.cloud.observed_mask
        result.times['search'] = result.times['realization'] = 0.0
        found, tried, under_since = {}, set(), None

        def starting(stage):  # rounds completed so far: this one is not
            if progress is not None:
                best = max((grasp.quality for grasp, *_ in found.values()),
                           default=float('nan'))
                progress(stage, result.rounds - 1, best)
        while True:
            if result.rounds >= config.max_rounds or time.monotonic() > budget_end:
                break
            try:
                stop.check()
                result.rounds += 1
                with timed(result.times, 'search', starting):
                    outcome = self.search(objective, rng, exclude=tried)
                if outcome.cells not in tried and outcome.evaluation.below_support == 0 \
                        and outcome.evaluation.outside_approach == 0:
                    realizer = realizer or make_realizer()
                    with timed(result.times, 'realization', starting):
                        targets, normals = objective.contacts(0, outcome.cells)
                        realised = realizer.realize(targets, normals, outcome.evaluation.sample)
            except PlanningStopped as stopped:  # what this round found is dropped
                result.stopped = result.reason = stopped.reason
                break
            if outcome.cells in tried:
                result.round_reasons.append('the search returned a hypothesis already tried')
                continue
            tried.add(outcome.cells)
            if outcome.evaluation.below_support > 0:  # refused before any realisation
                result.round_reasons.append(
                    f'the hand would reach below the table (its palm or a distal link '
                    f'{outcome.evaluation.below_support * 1000:.0f} mm too low)')
                result.trace = outcome.trace
                continue
            if outcome.evaluation.outside_approach > 0:  # refused before any realisation
                result.round_reasons.append(
                    f'the best hypothesis needs a hand outside {objective.approach.describe()}')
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
                found[key] = (Grasp(
                    joint_names=JOINT_NAMES, joint_positions=realised.joint_positions,
                    preshape_positions=realised.preshape_positions,
                    position=realised.position, quat_xyzw=realised.quat_xyzw,
                    contacts=realised.contacts, contact_normals=realised.contact_normals,
                    target_contacts=np.array(targets), quality=realised.quality,
                    residual=outcome.evaluation.residual, psi=outcome.evaluation.psi,
                    contact_error=realised.contact_error, frame_id=result.frame_id,
                    contact_observed=observed[prepared.surface_normals.nearest(
                        realised.contacts)],
                    unbalanced=realised.unbalanced, load_residual=realised.load_residual,
                    mass=mass), outcome.trace, realised.margin)
                under_since = under_since or (result.rounds if realised.margin else None)
            # one under the margin (Realization.margin) is kept, and the rounds go on a while
            counted = under_since and result.rounds - under_since >= config.margin_rounds
            if sum(counted or not margin for _, _, margin in found.values()) \
                    >= config.grasp_count:
                break
        return found


def _up(prepared: PreparedCloud, cloud: PointCloud):
    """Up in the cloud's frame (3,): the scene's up (the support's normal, or the one given),
    the cloud's, or None when nothing says."""
    scene = prepared.scene
    if scene.up is not None:
        return np.asarray(scene.up.direction, dtype=float)
    if scene.plane is not None:
        return np.asarray(scene.plane.normal, dtype=float)
    return None if cloud.up is None else np.asarray(cloud.up, dtype=float)


def _execution_ready(grasp: Grasp, execution: ExecutionConfig, up) -> Grasp:
    """``grasp`` with its hand trajectory and palm path; without an up the lift goes back
    the way the palm came."""
    if up is None:
        up = -Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
    return replace(grasp, trajectory=hand_trajectory(
        grasp.preshape_positions, grasp.joint_positions, execution.trajectory_squeeze),
        palm_path=palm_path(grasp.position, grasp.quat_xyzw, up, PREGRASP_DISTANCE,
                            execution.lift_distance))


class _NoSurface(Exception):
    """No collision surface could be made of the object (its ValueError is the cause)."""


def _cannot_use(result: PlanResult, error: ValueError, started: float) -> PlanResult:
    """``result`` as the answer to a cloud the planner cannot use, and why."""
    result.reason = f'cannot use the cloud: {error}'
    result.times['total'] = time.perf_counter() - started
    return result


def seeded_generator(seed: int, digest: str) -> np.random.Generator:
    """The random generator of seed ``seed`` (non-negative) on the cloud of hex ``digest``
    (:func:`~fingertip_grasp_ros.core.planner_preparation.cloud_digest`)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
    return np.random.default_rng([int(seed)] + [int(digest[i:i + 8], 16)
                                                for i in range(0, len(digest), 8)])
