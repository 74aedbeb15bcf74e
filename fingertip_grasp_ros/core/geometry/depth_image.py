"""A depth frame cleaned before anything else reads it: noise measured, flying pixels dropped,
depth smoothed along the rays.

A depth camera's error lies along each pixel's ray (1-5 mm at 0.5-1 m), and where the depth
jumps (an object's silhouette against the table behind it) it returns *flying pixels*, points
between foreground and background. Both break the fingertip-unit tests, which ask a pad's
neighbourhood to be flat to about a millimetre
(:mod:`~fingertip_grasp_ros.core.space.fingertip_space`). An organised cloud (each point's
pixel known, and the sensor's position: :attr:`PointCloud.pixels`, :attr:`PointCloud.viewpoint`)
is therefore cleaned in its image, where neighbours cost nothing to find:

1. **Noise.** The range image's second difference along rows and columns,
   ``r[j-1] - 2 r[j] + r[j+1]``, is about zero on any smooth surface and has variance
   ``6 sigma^2`` under independent noise of ``sigma``; its median absolute value (times
   1.4826, over ``sqrt(6)``) estimates ``sigma`` and ignores the few triplets across an edge.
2. **Flying pixels.** A pixel is kept when at least ``flying_pixel_support`` of the other
   24 pixels of its 5 x 5 window (in proportion, when some of them have no point: a thinned
   frame) lie within a range step ``4 sigma + 6 footprint`` of its own (``footprint``: the
   width one pixel covers at that range; 6 footprints allow a surface turned 70 degrees from
   the ray over two pixels). A surface point has a dozen such neighbours; a point floating
   between two surfaces has almost none.
3. **Smoothing.** A bilateral filter on the range image (separable: rows, then columns),
   spatial width ``sigma / (residual_noise * sqrt(4 pi))`` pixels, so that averaging leaves
   about ``residual_noise`` (capped at ``max_smoothing_px``), range width ``3 sigma`` so that it
   stops at depth edges. Each point moves along its own ray only: on a plane or a gentle curve
   the weights are symmetric and the mean stays on the surface; frames already quieter than
   ``residual_noise`` are left as they are.

A cloud without pixels or viewpoint (a merged scan, a mesh, a file without them), or one
thinned so that fewer than half its points have a neighbour in the image
(:data:`MIN_FILL`), is returned unchanged, with its noise unknown.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.tunables import choice, tunable, validate_tunables

_log = logging.getLogger(__name__)

#: Half the side of the flying-pixel window (pixels): 5 x 5.
_FLYING_WINDOW = 2
#: Range steps within this many noise deviations (plus the slant allowance) are one surface.
_FLYING_NOISE_STEPS = 4.0
#: Footprints a surface may step in range over the window's reach (about 70 degrees of slant).
_FLYING_SLANT_FOOTPRINTS = 6.0
#: The bilateral filter's range width, in noise deviations: wide enough to average the noise,
#: narrow enough to stop at a depth edge.
_RANGE_KERNEL_NOISE = 3.0
#: Below this :attr:`RangeImage.fill` the cloud is no full-resolution frame: left as it is.
MIN_FILL = 0.5
#: 1.4826 turns a median absolute deviation into a standard deviation for Gaussian noise.
_MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class DepthCleanupConfig:
    """Tunables of the depth clean-up (see the module docstring).

    Attributes
    ----------
    depth_smoothing : str
        'bilateral': smooth an organised frame's range image; 'none': leave it.
    residual_noise : float
        The noise (m) smoothing aims to leave; frames quieter than this are not smoothed.
        Range (0, 0.01] m.
    max_smoothing_px : float
        Largest spatial width (pixels, one standard deviation) of the smoothing.
        Range [0.5, 10] px.
    flying_pixel_support : int
        Neighbours (of the 24 in a 5 x 5 window, in proportion to those with a point) a pixel
        needs on its own surface to be kept; 0 keeps every pixel. Range [0, 24].
    """

    depth_smoothing: str = choice(
        'bilateral', ('bilateral', 'none'),
        doc="an organised depth frame's ranges smoothed by a bilateral filter, or not (none)")
    residual_noise: float = tunable(
        0.0005, 0, 0.01, low_open=True, unit='m',
        doc='depth noise the smoothing aims to leave; quieter frames are not smoothed')
    max_smoothing_px: float = tunable(
        4.0, 0.5, 10, unit='px',
        doc='widest the depth smoothing may be (pixels, one standard deviation)')
    flying_pixel_support: int = tunable(
        7, 0, 24, doc='pixels of its 5 x 5 window a depth pixel needs on its own surface '
                      '(fewer: a flying pixel, dropped; 0: off)')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True, eq=False)
class CleanedDepth:
    """What :func:`clean_depth` did to a frame.

    Attributes
    ----------
    cloud : PointCloud or None
        The cleaned cloud (the input itself when nothing was done); None in a plan's result,
        which keeps only what the clean-up measured.
    noise : float or None
        Estimated depth noise (m, one standard deviation along the rays) before smoothing;
        None for a cloud that is not an organised frame.
    flying_pixels : int
        Points dropped as flying pixels.
    smoothing_px : float
        Spatial width (pixels) of the smoothing; 0 when the frame was not smoothed.
    """

    cloud: PointCloud | None
    noise: float | None
    flying_pixels: int = 0
    smoothing_px: float = 0.0

    def describe(self) -> str:
        if self.noise is None:
            return 'depth: not a full-resolution organised frame, used as it is'
        return (f'depth noise {self.noise * 1000:.1f} mm, {self.flying_pixels} flying pixels '
                f'dropped, ' + (f'smoothed over {self.smoothing_px:.1f} px'
                                if self.smoothing_px else 'not smoothed'))


@dataclass(frozen=True, eq=False)
class RangeImage:
    """An organised frame as ranges along rays from the sensor.

    Attributes
    ----------
    ranges : ndarray, shape (height, width)
        Distance (m) from the viewpoint; NaN where the frame has no point.
    directions : ndarray, shape (N, 3)
        Each cloud point's unit ray from the viewpoint, the cloud's frame.
    pixels : ndarray of int, shape (N, 2)
        (row, column) of each cloud point.
    footprint : float
        Angle (rad) between neighbouring pixels' rays: a pixel is ``range * footprint`` wide.
    fill : float
        Pairs of side-by-side pixels (along a row) that both have a point, per point: about 1
        for a camera's frame, far less for one thinned to a coarser spacing than its pixels.
    """

    ranges: np.ndarray
    directions: np.ndarray
    pixels: np.ndarray
    footprint: float
    fill: float

    @classmethod
    def of(cls, cloud: PointCloud) -> RangeImage | None:
        """The range image of ``cloud``; None when it has no pixels or no viewpoint."""
        if cloud.pixels is None or cloud.viewpoint is None:
            return None
        offset = cloud.points - cloud.viewpoint
        distance = np.linalg.norm(offset, axis=1)
        if np.any(distance < 1e-9):
            return None
        # float32 halves the filters' memory traffic; its 1e-7 is a tenth of a micrometre
        ranges = np.full(cloud.image_shape, np.nan, dtype=np.float32)
        rows, columns = cloud.pixels[:, 0], cloud.pixels[:, 1]
        ranges[rows, columns] = distance
        directions = offset / distance[:, None]
        # side-by-side pixels (in the flattened image, the next column of the same row)
        flat = rows.astype(np.int64) * cloud.image_shape[1] + columns
        order = np.argsort(flat, kind='stable')
        beside = (np.diff(flat[order]) == 1) & (np.diff(rows[order]) == 0)
        first, second = order[:-1][beside], order[1:][beside]
        cosines = np.einsum('ij,ij->i', directions[first], directions[second])
        footprint = float(np.median(np.arccos(np.clip(cosines, -1, 1)))) if cosines.size \
            else 0.0
        return cls(ranges, directions, cloud.pixels, footprint, cosines.size / len(cloud))

    def at_points(self, image: np.ndarray) -> np.ndarray:
        """Values of an image (height, width) at the cloud's points, shape (N,)."""
        return image[self.pixels[:, 0], self.pixels[:, 1]]


def _shifted(image: np.ndarray, rows: int, columns: int) -> np.ndarray:
    """``image`` moved so that entry (i, j) holds image[i + rows, j + columns]; NaN outside."""
    height, width = image.shape
    out = np.full_like(image, np.nan)
    out[max(-rows, 0):height - max(rows, 0), max(-columns, 0):width - max(columns, 0)] = \
        image[max(rows, 0):height + min(rows, 0), max(columns, 0):width + min(columns, 0)]
    return out


def estimate_depth_noise(ranges: np.ndarray) -> float | None:
    """Depth noise (m, one standard deviation) of a range image (height, width) with NaN holes,
    from the median absolute second difference along rows and columns; None when fewer than
    100 pixel triplets are whole."""
    differences = []
    for axis in (0, 1):
        before = np.take(ranges, np.arange(0, ranges.shape[axis] - 2), axis=axis)
        middle = np.take(ranges, np.arange(1, ranges.shape[axis] - 1), axis=axis)
        after = np.take(ranges, np.arange(2, ranges.shape[axis]), axis=axis)
        second = (before - 2 * middle + after).ravel().astype(float)
        differences.append(second[np.isfinite(second)])
    second = np.concatenate(differences)
    if second.size < 100:
        return None
    return float(_MAD_TO_SIGMA * np.median(np.abs(second)) / math.sqrt(6.0))


def flying_pixels(ranges: np.ndarray, noise: float, footprint: float, support: int
                  ) -> np.ndarray:
    """Pixels (height, width) of ``ranges`` with too few neighbours of their 5 x 5 window on
    their own surface (module docstring, step 2); False where NaN."""
    step = _FLYING_NOISE_STEPS * noise + _FLYING_SLANT_FOOTPRINTS * footprint * ranges
    near = np.zeros(ranges.shape, dtype=np.int64)
    present = np.zeros(ranges.shape, dtype=np.int64)
    for rows in range(-_FLYING_WINDOW, _FLYING_WINDOW + 1):
        for columns in range(-_FLYING_WINDOW, _FLYING_WINDOW + 1):
            if rows or columns:
                other = _shifted(ranges, rows, columns)
                near += np.abs(other - ranges) <= step
                present += np.isfinite(other)
    # of the neighbours there are: a thinned frame has fewer of them, none flying
    window = (2 * _FLYING_WINDOW + 1) ** 2 - 1
    return np.isfinite(ranges) & (near * window < support * np.maximum(present, 1))


def bilateral_ranges(ranges: np.ndarray, spatial_px: float, range_sigma: float) -> np.ndarray:
    """A separable bilateral filter of a range image (height, width) with NaN holes: along
    rows, then along columns; NaN stays NaN.

    Parameters
    ----------
    spatial_px : float
        Spatial standard deviation, pixels.
    range_sigma : float
        Range standard deviation, metres: neighbours further than a few of these in range
        (across a depth edge) hardly count.
    """
    reach = max(int(math.ceil(3 * spatial_px)), 1)
    result = ranges
    for axis in (0, 1):
        total = np.zeros_like(result)
        weights = np.zeros_like(result)
        for k in range(-reach, reach + 1):
            other = _shifted(result, k, 0) if axis == 0 else _shifted(result, 0, k)
            weight = np.exp(np.float32(-0.5 * (k / spatial_px) ** 2)
                            - np.float32(0.5 / range_sigma ** 2) * (other - result) ** 2)
            weight[~np.isfinite(weight)] = 0.0
            other[weight == 0] = 0.0
            total += weight * other
            weights += weight
        with np.errstate(invalid='ignore', divide='ignore'):
            result = np.where(weights > 0, total / weights, np.nan).astype(np.float32)
    return result


def clean_depth(cloud: PointCloud, config: DepthCleanupConfig = DepthCleanupConfig()
                ) -> CleanedDepth:
    """Measure the noise of an organised frame, drop its flying pixels and smooth its depth
    (module docstring); a cloud that is no organised frame comes back unchanged.

    Parameters
    ----------
    cloud : PointCloud
        Organised when it has ``pixels`` and a ``viewpoint``; any frame.

    Returns
    -------
    CleanedDepth
        The cloud keeps its frame, pixels and viewpoint; normals it carried are kept.
    """
    image = RangeImage.of(cloud)
    noise = None if image is None or image.fill < MIN_FILL else estimate_depth_noise(
        image.ranges)
    if noise is None:
        return CleanedDepth(cloud, None)
    ranges = image.ranges
    keep = np.ones(len(cloud), dtype=bool)
    if config.flying_pixel_support > 0:
        flying = flying_pixels(ranges, noise, image.footprint, config.flying_pixel_support)
        keep = ~image.at_points(flying)
        ranges = np.where(flying, np.nan, ranges)
    spatial = 0.0
    points = cloud.points
    if config.depth_smoothing == 'bilateral' and noise > config.residual_noise:
        spatial = min(noise / (config.residual_noise * math.sqrt(4 * math.pi)),
                      config.max_smoothing_px)
        smoothed = image.at_points(bilateral_ranges(ranges, spatial, _RANGE_KERNEL_NOISE * noise))
        smoothed = np.where(np.isfinite(smoothed), smoothed, image.at_points(image.ranges))
        points = cloud.viewpoint + smoothed[:, None] * image.directions
    if keep.all() and spatial == 0.0:
        return CleanedDepth(cloud, noise)
    cleaned = replace(cloud, points=points).subset(keep)
    _log.debug('depth noise %.2f mm: %d flying pixels dropped, smoothed over %.1f px',
               noise * 1000, int((~keep).sum()), spatial)
    return CleanedDepth(cleaned, noise, int((~keep).sum()), spatial)
