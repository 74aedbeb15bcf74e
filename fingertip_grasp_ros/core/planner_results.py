"""What a plan returns: :class:`Grasp` (one realised, checked grasp) and :class:`PlanResult`."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingertip_grasp_ros.core.geometry.depth_image import CleanedDepth
from fingertip_grasp_ros.core.grasp.tracking import TrackingVerdict
from fingertip_grasp_ros.core.perception.scene import Scene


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
    trajectory : HandTrajectory or None
        The hand's joint trajectory: open to the pre-shape, close, squeeze
        (:mod:`~fingertip_grasp_ros.core.hand.trajectory`).
    palm_path : PalmPath or None
        The palm's poses, pre-grasp, grasp and lift, in ``frame_id``.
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
    trajectory: object = None
    palm_path: object = None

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
            'trajectory': None if self.trajectory is None else self.trajectory.to_dict(),
            'palm_path': None if self.palm_path is None else self.palm_path.to_dict(),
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
        What the depth clean-up measured and did; its ``cloud`` is None (the result does not
        keep the cleaned frame).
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

