"""Fingertip units (the paper's Eq. 2): places on the cloud where a fingertip pad can rest.

The Barrett fingertip is modelled as a flat disc of radius ``r``, the size of the distal link's
inner surface (the hand's pad frame, which realisation puts on a unit, sits near the tip, where
closing fingers touch: see ``urdf/barrett_hand.urdf``). A candidate point (the cloud
subsampled at ``r / 2``) becomes a fingertip unit when its neighbourhood N_r (the cloud points
within ``r``, on the side the pad touches) passes three tests. The paper only asks for
``Var(N_r) < delta``; our statistic is:

* **normal spread**: the mean angle between the neighbours' normals and their mean normal is
  below ``max_normal_deviation_deg`` (a pad cannot rest across a sharp edge or a thin rod);
* **planarity**: the RMS distance of the neighbours from their best plane (through their
  centroid, along the mean normal) is below ``max_planarity`` times ``r``;
* **support**: the disc is carried all round. Projected into the pad's plane, every one of
  ``support_sectors`` equal angular sectors holds a neighbour at least
  ``r - support_slack * spacing`` from the centre (``spacing`` is the working cloud's point
  spacing). A pad hanging over an edge, a hole, or the border of a partial view leaves
  sectors empty and is rejected.

Neighbours whose normal faces away from the candidate's by more than ``back_face_angle_deg``
are not part of N_r: they belong to the other side of a thin part (a plate's back face), which
this pad does not touch.
"""
from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import (
    PointCloud, estimate_normals, median_spacing, voxel_downsample)
from fingertip_grasp_ros.core.geometry.rigid import tangent_basis
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

_log = logging.getLogger(__name__)

#: The two fingertip sizes of the paper for the Barrett hand (metres): r1 is half the distal
#: pad's width (centre to the long edge), r2 half its length (centre to the short edge).
BARRETT_FINGERTIP_RADII = {'r1': 0.0115, 'r2': 0.026}


def fingertip_radius(value) -> float:
    """A fingertip radius in metres from ``'r1'``, ``'r2'`` or a number (or numeric string).

    Raises
    ------
    ValueError
        For an unknown name or a radius outside (0.002, 0.1] m.
    """
    if isinstance(value, str) and value.strip().lower() in BARRETT_FINGERTIP_RADII:
        return BARRETT_FINGERTIP_RADII[value.strip().lower()]
    try:
        radius = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'fingertip radius must be r1, r2 or metres, got {value!r}') from None
    if not 0.002 < radius <= 0.1:
        raise ValueError(f'fingertip radius {radius} m is outside (0.002, 0.1] m')
    return radius


@dataclass(frozen=True)
class FingertipSpaceConfig:
    """Tunables of the fingertip-unit filter (see the module docstring).

    Attributes
    ----------
    max_normal_deviation_deg : float
        Mean angle (degrees) allowed between N_r's normals and their mean. Range (0, 90).
    max_planarity : float
        RMS distance from N_r's plane, as a fraction of r. Range (0, 1).
    support_sectors : int
        Angular sectors of the support test. Range [4, 64].
    support_slack : float
        How many point spacings short of r a sector's farthest neighbour may be. Range [0, 4].
    back_face_angle_deg : float
        Neighbours whose normal is turned more than this from the candidate's are ignored.
    working_spacing : float
        The cloud is thinned to one point per ``working_spacing * r`` before the filter, so
        dense clouds (100 000+ points) cost no more than needed. Range (0, 0.5].
    """

    max_normal_deviation_deg: float = tunable(25.0, 0, 90, low_open=True, high_open=True,
                                              unit='deg',
                                              doc='fingertip unit filter: mean normal deviation '
                                                  'limit')
    max_planarity: float = tunable(0.10, 0, 1, low_open=True, high_open=True, unit='r',
                                   doc='fingertip unit filter: RMS distance from the plane, in r')
    support_sectors: int = tunable(12, 4, 64, public=False)
    support_slack: float = tunable(1.0, 0, 4, unit='point spacings', public=False)
    back_face_angle_deg: float = tunable(120.0, 90, 180, unit='deg', public=False)
    working_spacing: float = tunable(1.0 / 6.0, 0, 0.5, low_open=True, unit='r', public=False)

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True, eq=False)
class FingertipSpace:
    """The fingertip space Phi of one cloud and fingertip size.

    Attributes
    ----------
    positions : ndarray, shape (M, 3)
        Unit positions (cloud points, so on the surface), in ``frame_id``.
    normals : ndarray, shape (M, 3)
        Outward unit normals (the mean normal of each unit's neighbourhood).
    radius : float
        Fingertip radius r in metres.
    candidate_count : int
        Candidates tested (the cloud subsampled at r / 2).
    centroid : ndarray, shape (3,)
        The cloud's centroid: the object's assumed centre of mass.
    object_radius : float
        Largest distance from the centroid to a cloud point (metres): the object's size scale.
    frame_id : str
    observed : ndarray of bool, shape (M,)
        Whether each unit lies on surface the sensor saw (False: on completed surface).
    """

    positions: np.ndarray
    normals: np.ndarray
    radius: float
    candidate_count: int
    centroid: np.ndarray
    object_radius: float
    frame_id: str
    observed: np.ndarray | None = None

    def __post_init__(self):
        if self.observed is None:
            object.__setattr__(self, 'observed', np.ones(len(self.positions), dtype=bool))

    def __len__(self) -> int:
        return self.positions.shape[0]


def _sums(groups: np.ndarray, values: np.ndarray, count: int) -> np.ndarray:
    """Per-group sums (count, 3) of ``values`` (n, 3) by group index ``groups`` (n,)."""
    return np.column_stack([np.bincount(groups, values[:, axis], minlength=count)
                            for axis in range(3)])


def build_fingertip_space(cloud: PointCloud, radius, config: FingertipSpaceConfig =
                          FingertipSpaceConfig()) -> FingertipSpace:
    """Extract the fingertip units of ``cloud`` for a fingertip of ``radius``.

    Parameters
    ----------
    cloud : PointCloud
        Normals are estimated (radius r / 2, oriented as :func:`estimate_normals` does) when
        the cloud has none.
    radius : float or str
        Fingertip radius in metres, or ``'r1'`` / ``'r2'``.
    config : FingertipSpaceConfig

    Returns
    -------
    FingertipSpace
        Possibly with zero units (a cloud too small or too curved for the pad).
    """
    r = fingertip_radius(radius)
    centroid = cloud.centroid
    object_radius = float(np.max(np.linalg.norm(cloud.points - centroid, axis=1)))
    working = voxel_downsample(cloud, config.working_spacing * r)
    if not working.has_normals:
        working = estimate_normals(working, radius=r / 2)
    candidates = voxel_downsample(working, r / 2)
    tree = cKDTree(working.points)
    spacing = max(median_spacing(working.points, tree), config.working_spacing * r)

    neighbour_lists = tree.query_ball_point(candidates.points, r)
    counts = np.fromiter(map(len, neighbour_lists), dtype=np.int64, count=len(neighbour_lists))
    owner = np.repeat(np.arange(len(candidates)), counts)
    neighbour = np.fromiter(itertools.chain.from_iterable(neighbour_lists), dtype=np.int64,
                            count=int(counts.sum()))

    # N_r: drop neighbours on the far side of a thin part.
    facing = np.einsum('ij,ij->i', working.normals[neighbour], candidates.normals[owner])
    keep = facing > np.cos(np.radians(config.back_face_angle_deg))
    owner, neighbour = owner[keep], neighbour[keep]
    count = np.bincount(owner, minlength=len(candidates)).astype(float)
    enough = count >= 3
    safe_count = np.maximum(count, 1)

    normal_sum = _sums(owner, working.normals[neighbour], len(candidates))
    normal_length = np.linalg.norm(normal_sum, axis=1)
    mean_normal = normal_sum / np.maximum(normal_length, 1e-12)[:, None]
    cos_to_mean = np.clip(np.einsum('ij,ij->i', working.normals[neighbour],
                                    mean_normal[owner]), -1, 1)
    normal_deviation = np.degrees(np.bincount(owner, np.arccos(cos_to_mean),
                                              minlength=len(candidates)) / safe_count)

    position_sum = _sums(owner, working.points[neighbour], len(candidates))
    centre = position_sum / safe_count[:, None]
    height = np.einsum('ij,ij->i', working.points[neighbour] - centre[owner], mean_normal[owner])
    planarity = np.sqrt(np.bincount(owner, height ** 2, minlength=len(candidates)) / safe_count)

    offset = working.points[neighbour] - candidates.points[owner]
    tangential = offset - np.einsum('ij,ij->i', offset, mean_normal[owner])[:, None] \
        * mean_normal[owner]
    # Per-candidate tangent basis (u, v) in the pad plane.
    u_axis, v_axis = tangent_basis(mean_normal)
    angle = np.arctan2(np.einsum('ij,ij->i', tangential, v_axis[owner]),
                       np.einsum('ij,ij->i', tangential, u_axis[owner]))
    sectors = config.support_sectors
    sector = np.minimum(((angle + np.pi) / (2 * np.pi) * sectors).astype(np.int64), sectors - 1)
    reach = np.zeros(len(candidates) * sectors)
    np.maximum.at(reach, owner * sectors + sector, np.linalg.norm(tangential, axis=1))
    supported_reach = max(r - config.support_slack * spacing, 0.5 * r)
    supported = np.all(reach.reshape(-1, sectors) >= supported_reach, axis=1)

    is_unit = (enough & supported
               & (normal_deviation < config.max_normal_deviation_deg)
               & (planarity < config.max_planarity * r))
    _log.debug('fingertip space r=%.4f: %d of %d candidates are units (spacing %.4f m)',
               r, int(is_unit.sum()), len(candidates), spacing)
    return FingertipSpace(
        positions=candidates.points[is_unit].copy(),
        normals=mean_normal[is_unit].copy(),
        radius=r,
        candidate_count=len(candidates),
        centroid=centroid,
        object_radius=object_radius,
        frame_id=cloud.frame_id,
        observed=candidates.observed_mask[is_unit].copy(),
    )
