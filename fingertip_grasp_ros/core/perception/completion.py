"""Shape completion by symmetry: the side of an object one view does not show.

Many objects a hand picks up are mirror symmetric about an upright plane (boxes, cans, mugs,
bottles; roughly the bunny too). With the support plane known (Bohg et al., "Mind the Gap -
Robotic Grasping under Incomplete Observation", ICRA 2011, and its public code
jbohg/mirror_objects; Schiebener et al.'s heuristic completion from symmetry and scene context):

1. *Candidate planes.* Upright planes (containing the table's normal) whose horizontal normal
   starts from the footprint's principal axes on the table and is turned by up to
   ``angle_range_deg`` (``angle_step_deg``), moved back from the observed points' centroid,
   away from the camera, in steps of ``offset_step`` up to the object's extent. A normal more
   than 60 degrees from the horizontal view direction is skipped: that mirror swaps left and
   right and carries nothing seen to the unseen side.
2. *Evidence.* The observed points are mirrored about each plane and checked against what the
   camera saw (:class:`VisibilityMap`, built from the whole frame, the table included): a
   mirrored point that would be visible in front of an observed surface (the object's or the
   table's, by more than ``visibility_tolerance``) is evidence against the plane, and so is one
   where the camera has no reading (its ray met nothing, or it falls outside the part of the
   view kept); one hidden behind an observed surface is allowed. A plane's score is the share
   of mirrored points that contradict the view.
   For each normal the offset is searched coarsely, then finely (a fifth of the step) around
   the best. Too near the camera, the far ends of the observed surface mirror in front of it;
   too far, the mirrored far side shows past the object's outline against the table.
3. *Choice.* The plane with the lowest score is taken, and up to ``hypotheses`` distinct ones
   within ``score_slack`` of it are kept, best first, for checking grasps against (a grasp
   must hold whichever is right).
4. *Closing it.* The bottom is added on the table within the completed footprint, and the
   lowest band of the completed outline is extended down to the table (the clearance that
   scene preparation cut off, and sides the view hid).

Completed points carry outward normals: a mirrored point takes its source's normal mirrored,
the bottom the table's normal turned down, the filled sides their source's. None of them is
oriented towards the sensor, which never saw them. Every point says whether it was observed.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import binary_closing, minimum_filter
from scipy.spatial import ConvexHull, cKDTree

from fingertip_grasp_ros.core.geometry.cloud import MIN_OBJECT_EXTENT, PointCloud, voxel_downsample
from fingertip_grasp_ros.core.geometry.columns import column_max, column_min
from fingertip_grasp_ros.core.geometry.rigid import tangent_basis
from fingertip_grasp_ros.core.perception.scene import SupportPlane
from fingertip_grasp_ros.core.tunables import choice, tunable, validate_tunables

#: Points the plane search scores each candidate on (a thinned copy of the object).
_SEARCH_POINTS = 600
#: A plane's normal must be within 60 degrees of the horizontal view direction (its cosine at
#: least this): only then does the mirror carry the seen side to the unseen one.
_MIN_FACING = 0.5
#: A bin of the visibility map without a reading, closed in by readings within this many bins
#: (about two pixels each), takes the nearest of them: the holes a depth camera leaves at
#: grazing rays beside a silhouette and in an edge's shadow are a few pixels wide, and what
#: lies behind the surface beside them stays hidden. Elsewhere the camera saw past everything.
_HOLE_BINS = 3


@dataclass(frozen=True)
class CompletionConfig:
    """Tunables of shape completion (see the module docstring).

    Attributes
    ----------
    completion : str
        'mirror' (complete by symmetry when there is a support plane) or 'none'.
    angle_range_deg, angle_step_deg : float
        How far (degrees) a plane's normal turns from each footprint axis, and in what steps.
        Ranges [0, 90] and (0, 90].
    offset_step : float
        Step (m) of the plane's move away from the camera. Range (0.001, 0.05] m.
    visibility_tolerance : float
        A mirrored point nearer the camera than the observed surface by more than this (m)
        contradicts the view. Range (0, 0.05] m.
    score_slack : float
        Planes whose share of contradicting points is within this of the best are kept as
        hypotheses too. Range [0, 1].
    hypotheses : int
        Consistent planes kept for checking grasps against. Range [1, 10].
    fill_spacing : float
        Spacing (m) of the bottom and the filled sides. Range (0.001, 0.02] m.
    """

    completion: str = choice('mirror', ('mirror', 'none'),
                             doc="'mirror': one view on a support plane is completed by "
                                 "symmetry, 'none': plan on what was seen")
    angle_range_deg: float = tunable(30.0, 0, 90, unit='deg', public=False)
    angle_step_deg: float = tunable(10.0, 0, 90, low_open=True, unit='deg', public=False)
    offset_step: float = tunable(0.005, 0.001, 0.05, low_open=True, unit='m', public=False)
    visibility_tolerance: float = tunable(0.006, 0, 0.05, low_open=True, unit='m', public=False)
    score_slack: float = tunable(0.015, 0, 1, public=False)
    hypotheses: int = tunable(3, 1, 10, public=False)
    fill_spacing: float = tunable(0.003, 0.001, 0.02, low_open=True, unit='m', public=False)

    def __post_init__(self):
        validate_tunables(self)


class VisibilityMap:
    """What one camera saw, as a depth image over viewing directions: for any point, whether
    it would have been visible in front of what was observed along its ray.

    Parameters
    ----------
    points : ndarray, shape (n, 3)
        Everything the camera saw (the whole frame, table included), any frame.
    viewpoint : ndarray, shape (3,)
        The camera's origin, same frame.
    view_axis : ndarray, shape (3,), optional
        The camera's optical axis; the direction to the points' mean by default.
    around : ndarray, shape (m, 3), optional
        Only the view's part around these points (with as much again on every side) is kept:
        the part the object's mirror images can fall in.
    """

    def __init__(self, points: np.ndarray, viewpoint: np.ndarray, view_axis=None,
                 around=None):
        self.viewpoint = np.asarray(viewpoint, dtype=float)
        rays = np.asarray(points, dtype=float) - self.viewpoint
        axis = rays.mean(axis=0) if view_axis is None else np.asarray(view_axis, float)
        axis = axis / np.linalg.norm(axis)
        right, down = tangent_basis(axis)
        self._frame = np.stack([right, down, axis])
        # The transposed basis in C order: numpy multiplies a frame's (n, 3) points by it some
        # fifteen times faster than by the view ``_frame.T`` (1.5 against 25 ms for 150 000
        # points here), to the same bits.
        self._to_local = np.ascontiguousarray(self._frame.T)
        self._window = None
        if around is not None and len(around):
            target = (np.asarray(around, float) - self.viewpoint) @ self._to_local
            target = target[target[:, 2] > 1e-6]
            target = target[:, :2] / target[:, 2:3]
            low, high = target.min(axis=0), target.max(axis=0)
            self._window = (low - (high - low), high + (high - low))
        self._bin_points(*self._seen(rays))

    def _seen(self, rays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rays (n, 3) from the viewpoint in the camera's basis (m, 3), those ahead of
        it and, with ``around``, inside its window; and their image coordinates (m, 2)."""
        local = rays @ self._to_local
        ahead = local[:, 2] > 1e-6
        image = local[:, :2] / np.where(ahead, local[:, 2], 1.0)[:, None]
        if self._window is not None:
            inside = (image >= self._window[0]) & (image <= self._window[1])
            ahead &= inside[:, 0] & inside[:, 1]
        return local[ahead], image[ahead]

    def with_points(self, points: np.ndarray) -> VisibilityMap:
        """This map as if the camera had also seen ``points`` (k, 3): the map of both made
        anew (its bins are the union's), without projecting this map's points again."""
        other = object.__new__(VisibilityMap)
        other.viewpoint, other._frame, other._window = self.viewpoint, self._frame, self._window
        other._to_local = self._to_local
        local, image = other._seen(np.asarray(points, dtype=float) - self.viewpoint)
        other._bin_points(np.vstack([self._local, local]), np.vstack([self._image, image]))
        return other

    def _bin_points(self, local: np.ndarray, image: np.ndarray) -> None:
        """The depth image of ``local`` (m, 3), the camera's basis, at its image coordinates
        ``image`` (m, 2)."""
        self._local, self._image = local, image
        ranges = np.linalg.norm(local, axis=1)
        # Bins of about two pixels: twice the points' angular spacing, estimated on a random
        # sample (whose spacing is the full set's times the root of the thinning).
        count = min(len(image), 5000)
        sample = image[np.random.default_rng(0).choice(len(image), count, replace=False)]
        spacing = (float(np.median(cKDTree(sample).query(sample, k=2)[0][:, 1]))
                   * np.sqrt(count / len(image))) if count > 1 else 1e-3
        self._bin = max(2.0 * spacing, 1e-4)
        self._low = column_min(image)
        cells = np.floor((image - self._low) / self._bin).astype(np.int64)
        self._shape = tuple(column_max(cells) + 1)
        self._depth = np.full(self._shape, np.inf)
        # each cell's nearest range (unbuffered, in place: no sort of the frame)
        np.minimum.at(self._depth.reshape(-1), cells[:, 0] * self._shape[1] + cells[:, 1],
                      ranges)
        # A hole is a bin without a reading that readings close in (a morphological closing):
        # between a silhouette and the table behind it, or inside a surface. Past an outline
        # with nothing read beyond it (a segmented view's edge) the bins stay empty, so a
        # mirror image there still contradicts the view.
        seen = np.isfinite(self._depth)
        window = np.ones((2 * _HOLE_BINS + 1,) * 2, dtype=bool)
        hole = binary_closing(seen, structure=window) & ~seen
        if np.any(hole):
            near = minimum_filter(self._depth, footprint=window, mode='constant', cval=np.inf)
            self._depth[hole] = near[hole]

    def contradicts(self, points: np.ndarray, tolerance: float) -> np.ndarray:
        """Whether each of ``points`` (k, 3) would have been seen in front of the observed
        surface along its ray by more than ``tolerance`` metres, shape (k,). In a hole of the
        view (a bin without a reading that readings close in, within :data:`_HOLE_BINS`) the
        nearest reading around stands for the surface; True where the camera read nothing
        nearer (it saw past everything there), or behind the camera."""
        local = (np.asarray(points, dtype=float) - self.viewpoint) @ self._to_local
        ahead = local[:, 2] > 1e-6
        image = local[:, :2] / np.where(ahead, local[:, 2], 1.0)[:, None]
        cells = np.floor((image - self._low) / self._bin).astype(np.int64)
        inside = ahead & np.all((cells >= 0) & (cells < self._shape), axis=1)
        seen = np.full(len(local), np.inf)
        seen[inside] = self._depth[cells[inside, 0], cells[inside, 1]]
        return np.linalg.norm(local, axis=1) < seen - tolerance


@dataclass(frozen=True, eq=False)
class MirrorHypothesis:
    """One plane of symmetry and the object it completes.

    Attributes
    ----------
    normal : ndarray, shape (3,)
        The plane's unit normal, horizontal, pointing away from the camera.
    point : ndarray, shape (3,)
        A point on the plane (m).
    score : float
        Share of mirrored points that contradict the view (0 is best).
    cloud : PointCloud
        Observed and completed points with outward normals and ``observed`` flags.
    """

    normal: np.ndarray
    point: np.ndarray
    score: float
    cloud: PointCloud
    kind: str = 'mirror'


@dataclass(frozen=True, eq=False)
class Completion:
    """The completed object, and the other hypotheses grasps are checked against.

    Attributes
    ----------
    cloud : PointCloud
        The object's points: observed (with their normals) and completed by the best
        hypothesis; ``cloud.observed`` says which.
    method : str
        'mirror' or 'none'.
    hypotheses : list of MirrorHypothesis
        The kept hypotheses, the one ``cloud`` comes from first (empty with 'none').
    note : str
        Why there is no completion, and how to have one ('' when completed).
    """

    cloud: PointCloud
    method: str
    hypotheses: list = field(default_factory=list)
    note: str = ''

    def describe(self) -> str:
        if self.method == 'none' or not self.hypotheses:
            return 'no completion' + (f': {self.note}' if self.note else '')
        completed = int(np.count_nonzero(~self.cloud.observed_mask))
        return (f'completed by {self.method}: {completed} of {len(self.cloud)} points '
                f'inferred, {len(self.hypotheses)} hypotheses kept ('
                + ', '.join(f'{h.kind} {h.score:.3f}' for h in self.hypotheses) + ')')


def complete_by_symmetry(observed: PointCloud, plane: SupportPlane, visibility: VisibilityMap,
                         config: CompletionConfig = CompletionConfig()) -> Completion:
    """Complete ``observed`` (the object's points with outward normals, one view) by mirror
    symmetry about upright planes (see the module docstring).

    Parameters
    ----------
    observed : PointCloud
        With normals; its viewpoint is the camera's.
    plane : SupportPlane
        The table the object stands on.
    visibility : VisibilityMap
        What the camera saw of the whole scene.
    config : CompletionConfig

    Returns
    -------
    Completion
        With method 'none' (the observed cloud) when ``config.completion`` is 'none' or no
        plane is consistent with the view.
    """
    if not observed.has_normals:
        raise ValueError('completion needs the observed points\' normals')
    flagged = PointCloud(observed.points, observed.normals, viewpoint=observed.viewpoint,
                         frame_id=observed.frame_id, view_axis=observed.view_axis,
                         observed=np.ones(len(observed), dtype=bool))
    if config.completion == 'none' or len(observed) < 10:
        return Completion(flagged, 'none')
    up = plane.normal
    viewpoint = observed.viewpoint if observed.viewpoint is not None else visibility.viewpoint
    u, v = tangent_basis(up)
    flat = np.column_stack([observed.points @ u, observed.points @ v])
    centre2 = flat.mean(axis=0)
    _, _, axes = np.linalg.svd(flat - centre2, full_matrices=False)
    toward_camera = np.array([(viewpoint - observed.points.mean(axis=0)) @ u,
                              (viewpoint - observed.points.mean(axis=0)) @ v])
    # An SVD axis's sign is arbitrary (it can change with the arrays' memory alignment): turn
    # each towards the camera, so the candidates come in one order and ties between equally
    # good planes go the same way on the same cloud.
    axes = axes * np.where(axes @ toward_camera < 0, -1.0, 1.0)[:, None]
    step = max(config.angle_step_deg, 1e-3)
    turns = np.radians(np.arange(-config.angle_range_deg, config.angle_range_deg + 1e-9, step))
    sample = _search_sample(observed)
    candidates = []
    for axis in axes:
        base = np.arctan2(axis[1], axis[0])
        for turn in turns:
            direction2 = np.array([np.cos(base + turn), np.sin(base + turn)])
            if direction2 @ toward_camera > 0:
                direction2 = -direction2  # the normal points away from the camera
            if -direction2 @ toward_camera < _MIN_FACING * np.linalg.norm(toward_camera):
                continue  # a plane along the view swaps left and right: it shows nothing new
            normal = direction2[0] * u + direction2[1] * v
            along = observed.points @ normal
            start = float(along.mean())
            coarse = np.arange(0.0, float(along.max() - along.min()) + 1e-9,
                               config.offset_step)
            scores = _scores(sample.points, normal, start, coarse, visibility, config)
            around = coarse[int(np.argmin(scores))]
            fine = around + np.linspace(-config.offset_step, config.offset_step, 11)
            fine = fine[fine >= 0]
            scores = _scores(sample.points, normal, start, fine, visibility, config)
            candidates += [(float(score), float(offset), normal, start + float(offset))
                           for score, offset in zip(scores, fine)]
    if not candidates:
        return Completion(flagged, 'none')
    candidates.sort(key=lambda c: c[0])
    best = candidates[0][0]
    consistent = [c for c in candidates if c[0] <= best + config.score_slack]
    kept = _distinct(consistent, config.hypotheses, config.offset_step / 2)
    hypotheses = [MirrorHypothesis(normal, level * normal, score,
                                   _completed(flagged, normal, level, plane, config))
                  for score, _, normal, level in kept]
    return Completion(hypotheses[0].cloud, 'mirror', hypotheses)


def _scores(points: np.ndarray, normal: np.ndarray, start: float, offsets: np.ndarray,
            visibility: VisibilityMap, config: CompletionConfig) -> np.ndarray:
    """The share of ``points`` whose mirror images about the planes ``normal . x = start +
    offset`` contradict the view, one per offset: every offset's images in one query."""
    heights = points @ normal - start
    images = points[None] - 2.0 * (heights[None] - offsets[:, None])[..., None] * normal
    wrong = visibility.contradicts(images.reshape(-1, 3), config.visibility_tolerance)
    return wrong.reshape(len(offsets), -1).mean(axis=1)


def _search_sample(cloud: PointCloud) -> PointCloud:
    """A thinned copy of ``cloud`` of about :data:`_SEARCH_POINTS` points for scoring."""
    extent = float(np.max(cloud.extent))
    voxel = max(extent / np.sqrt(_SEARCH_POINTS), 1e-3)
    return voxel_downsample(cloud, voxel)


def _mirror(points: np.ndarray, normal: np.ndarray, level: float) -> np.ndarray:
    """``points`` (k, 3) mirrored about the plane ``normal . x = level``."""
    return points - 2.0 * (points @ normal - level)[:, None] * normal


def _distinct(candidates, count: int, spacing: float) -> list:
    """Up to ``count`` of ``candidates`` (in order) whose planes differ: another normal, or an
    offset at least two steps away from every plane already kept with that normal."""
    kept = []
    for candidate in candidates:
        if all(abs(candidate[1] - other[1]) >= 2 * spacing - 1e-12
               or float(candidate[2] @ other[2]) < np.cos(np.radians(5.0)) for other in kept):
            kept.append(candidate)
        if len(kept) == count:
            break
    return kept


def _completed(observed: PointCloud, normal: np.ndarray, level: float, plane: SupportPlane,
               config: CompletionConfig) -> PointCloud:
    """The observed points, their mirror images behind the plane (those that land on the
    far side), the bottom on the table and the sides filled down to it."""
    # a point mirrors 2 h from itself, h its height over the plane: the images of points on
    # the near side more than half a fill spacing from the plane are new surface
    heights = observed.points @ normal - level
    new = heights < -0.5 * config.fill_spacing
    mirrored = observed.points[new] - 2.0 * heights[new, None] * normal
    sources = observed.normals[new]
    mirrored_normals = sources - 2.0 * (sources @ normal)[:, None] * normal
    points = np.vstack([observed.points, mirrored])
    normals = np.vstack([observed.normals, mirrored_normals])
    closing, closing_normals = close_on_support(points, normals, plane, config.fill_spacing)
    extra = np.vstack([mirrored, closing])
    extra_normals = np.vstack([mirrored_normals, closing_normals])
    return PointCloud(np.vstack([observed.points, extra]),
                      np.vstack([observed.normals, extra_normals]),
                      viewpoint=observed.viewpoint, frame_id=observed.frame_id,
                      view_axis=observed.view_axis,
                      observed=np.r_[np.ones(len(observed), bool), np.zeros(len(extra), bool)])


def close_on_support(points: np.ndarray, normals: np.ndarray, plane: SupportPlane,
                     spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """What closes a completed object (points (n, 3), outward normals (n, 3)) on its
    support: the bottom inside its footprint, and its lowest band extended down to the
    support; points (m, 3) and outward normals (m, 3)."""
    bottom, bottom_normals = _bottom(points, plane, spacing)
    sides, side_normals = _sides_to_table(points, normals, plane, spacing)
    return np.vstack([bottom, sides]), np.vstack([bottom_normals, side_normals])


def _bottom(points: np.ndarray, plane: SupportPlane, spacing: float):
    """Points on the table (spacing ``spacing``) inside the convex footprint of ``points``,
    with normals pointing down."""
    u, v = tangent_basis(plane.normal)
    flat = np.column_stack([points @ u, points @ v])
    try:
        hull = ConvexHull(flat)
    except Exception:  # a degenerate footprint (a line): no bottom
        return np.zeros((0, 3)), np.zeros((0, 3))
    low, high = flat.min(axis=0), flat.max(axis=0)
    grid = np.stack(np.meshgrid(np.arange(low[0], high[0], spacing),
                                np.arange(low[1], high[1], spacing)), -1).reshape(-1, 2)
    inside = np.all(grid @ hull.equations[:, :2].T + hull.equations[:, 2] <= 0, axis=1)
    grid = grid[inside]
    on_table = (grid[:, :1] * u + grid[:, 1:] * v) - plane.offset * plane.normal
    return on_table, np.tile(-plane.normal, (len(on_table), 1))


def _sides_to_table(points: np.ndarray, normals: np.ndarray, plane: SupportPlane,
                    spacing: float):
    """The lowest band of ``points`` (within 1.5 cm of their lowest) extended straight down
    to the table, keeping their (horizontal part of the) normals."""
    heights = plane.height(points)
    band = heights < heights.min() + 0.015
    if not np.any(band) or heights.min() <= spacing:
        return np.zeros((0, 3)), np.zeros((0, 3))
    band_points, band_normals = points[band], normals[band]
    if np.ptp(band_points, axis=0).max() >= MIN_OBJECT_EXTENT:
        thinned = voxel_downsample(PointCloud(band_points, band_normals), spacing)
        band_points, band_normals = thinned.points, thinned.normals
    # else a band under a centimetre (a stray low point, a sliver's foot) is too small to be
    # a cloud of its own and too small to need thinning: it is extended as it is
    horizontal = band_normals - np.outer(band_normals @ plane.normal, plane.normal)
    length = np.linalg.norm(horizontal, axis=1)
    keep = length > 0.3  # only side walls, not the underside of an overhang
    source_points, horizontal = band_points[keep], horizontal[keep] / length[keep, None]
    drops = np.arange(spacing, heights.min() + 1e-9, spacing)
    if len(drops) == 0 or len(source_points) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    filled = (source_points[None] - drops[:, None, None] * plane.normal).reshape(-1, 3)
    filled_normals = np.tile(horizontal, (len(drops), 1))
    above = plane.height(filled) >= 0
    return filled[above], filled_normals[above]
