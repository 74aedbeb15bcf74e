"""The sampled fingertip reachability manifold (paper Sec. IV-B, Eq. 5).

Hand configurations are rejection-sampled (spread and three flexions uniform over their
ranges, distal joints coupled) and kept when feasible: no self-collision, pads at least
``min_pad_distance`` apart, and every pad able to press, i.e. its normal turned towards the
pads' centroid (cosine at least ``min_press_cosine``). Each kept sample is recorded by a
rigid-invariant code, finger order kept:

    m = (d_12, d_13, d_23) / distance_scale  ++  (|n_1 - n_2|, |n_1 - n_3|, |n_2 - n_3|)

with d_ij the pad-centre distances and n_i the pad normals; ``distance_scale`` (metres)
makes a centimetre of distance weigh like 0.1 of normal difference by default. The codes go in
a kd-tree. For a contact hypothesis C (positions and *outward object* normals, whose pairwise
differences equal the pads' since the pad normals are their negatives),
R(C) = |m_C - m_g| to the nearest sample g, whose joints initialise realisation.

The manifold is cached on disk per hand description and sampling settings (see
:func:`load_or_build_manifold`).
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.hand import (
    BarrettHand, PROXIMAL_LIMITS, SPREAD_LIMITS, coupled_joints, default_urdf_path)
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

_log = logging.getLogger(__name__)

#: Bump when the code or the sampling changes meaning, so old caches are not reused.
MANIFOLD_FORMAT = 1
_PAIRS = ((0, 1), (0, 2), (1, 2))
_PAIR_INDEX = (np.array([i for i, _ in _PAIRS]), np.array([j for _, j in _PAIRS]))


@dataclass(frozen=True)
class ReachabilityConfig:
    """Sampling settings of the manifold.

    Attributes
    ----------
    samples : int
        Feasible configurations to keep. Range [10, 10**7].
    seed : int
        Seed of the sampler, so a manifold is the same wherever it is built.
    distance_scale : float
        Metres per code unit for pad distances. Range (0, 1].
    min_pad_distance : float
        Pads closer than this (metres) cannot hold anything. Range [0, 0.1].
    min_press_cosine : float
        Each pad normal's cosine with the direction to the pads' centroid. Range [-1, 1].
    """

    samples: int = tunable(20000, 10, 10 ** 7)
    seed: int = tunable(0, 0, 2 ** 32 - 1)
    distance_scale: float = tunable(0.1, 0, 1, low_open=True, unit='m')
    min_pad_distance: float = tunable(0.01, 0, 0.1, unit='m')
    min_press_cosine: float = tunable(0.2, -1, 1)

    def __post_init__(self):
        validate_tunables(self)


def contact_codes(positions, normals, distance_scale: float) -> np.ndarray:
    """Rigid-invariant codes of contact triples.

    Parameters
    ----------
    positions : array-like, shape (..., 3, 3)
        Contact (or pad) positions, one row per finger, any frame.
    normals : array-like, shape (..., 3, 3)
        Unit normals in the same frame.
    distance_scale : float
        Metres per code unit for distances.

    Returns
    -------
    ndarray, shape (..., 6)
    """
    positions = np.asarray(positions, dtype=float)
    normals = np.asarray(normals, dtype=float)
    first, second = _PAIR_INDEX
    # one array op per quantity for all pairs: this runs for every hypothesis of a search
    gaps = positions[..., first, :] - positions[..., second, :]
    turns = normals[..., first, :] - normals[..., second, :]
    return np.concatenate([np.sqrt((gaps * gaps).sum(axis=-1)) / distance_scale,
                           np.sqrt((turns * turns).sum(axis=-1))], axis=-1)


@dataclass(frozen=True, eq=False)
class ReachabilityManifold:
    """Feasible hand configurations and their codes.

    Attributes
    ----------
    codes : ndarray, shape (K, 6)
    actuated : ndarray, shape (K, 4)
        ``(spread, flex_1, flex_2, flex_3)`` of each sample, radians.
    pad_positions : ndarray, shape (K, 3, 3)
        Pad centres in the hand frame.
    pad_normals : ndarray, shape (K, 3, 3)
        Pad normals (into the grasp) in the hand frame.
    config : ReachabilityConfig
    tried : int
        Configurations drawn to find the K feasible ones.
    """

    codes: np.ndarray
    actuated: np.ndarray
    pad_positions: np.ndarray
    pad_normals: np.ndarray
    config: ReachabilityConfig
    tried: int

    def __post_init__(self):
        object.__setattr__(self, '_tree', cKDTree(self.codes))

    def __len__(self) -> int:
        return self.codes.shape[0]

    def query(self, positions, normals):
        """R and the nearest sample for contact hypotheses.

        Parameters
        ----------
        positions : array-like, shape (..., 3, 3)
            Contact positions, finger order.
        normals : array-like, shape (..., 3, 3)
            Outward object normals at the contacts (pad normals are their negatives).

        Returns
        -------
        residual : ndarray, shape (...)
            R(C) >= 0, in code units.
        index : ndarray of int, shape (...)
            The nearest sample, an index into :attr:`actuated`.
        """
        codes = contact_codes(positions, normals, self.config.distance_scale)
        residual, index = self._tree.query(codes)
        return residual, index

    def nearest(self, positions, normals, count: int):
        """The ``count`` nearest samples of one hypothesis, nearest first.

        Parameters
        ----------
        positions, normals : array-like, shape (3, 3)
            As for :meth:`query`.
        count : int

        Returns
        -------
        residuals : ndarray, shape (count,)
        indices : ndarray of int, shape (count,)
        """
        codes = contact_codes(positions, normals, self.config.distance_scale)
        residuals, indices = self._tree.query(codes, k=min(int(count), len(self)))
        return np.atleast_1d(residuals), np.atleast_1d(indices)


def _feasible(hand: BarrettHand, config: ReachabilityConfig):
    positions, normals = hand.pad_frames()
    for i, j in _PAIRS:
        if np.linalg.norm(positions[i] - positions[j]) < config.min_pad_distance:
            return None
    towards = positions.mean(axis=0) - positions
    towards /= np.maximum(np.linalg.norm(towards, axis=1), 1e-12)[:, None]
    if np.any(np.einsum('ij,ij->i', normals, towards) < config.min_press_cosine):
        return None
    if hand.self_collisions():
        return None
    return positions, normals


def build_manifold(config: ReachabilityConfig = ReachabilityConfig(),
                   urdf_path: str | None = None) -> ReachabilityManifold:
    """Rejection-sample ``config.samples`` feasible configurations (see the module docstring)."""
    rng = np.random.default_rng(config.seed)
    actuated, positions, normals = [], [], []
    tried = 0
    with BarrettHand(urdf_path) as hand:
        while len(actuated) < config.samples:
            tried += 1
            if tried > 200 * config.samples + 1000:
                raise RuntimeError(f'only {len(actuated)} feasible configurations in {tried} '
                                   'draws: are the feasibility settings too strict?')
            spread = rng.uniform(*SPREAD_LIMITS)
            flex = rng.uniform(*PROXIMAL_LIMITS, size=3)
            hand.set_joint_positions(coupled_joints(spread, flex))
            pads = _feasible(hand, config)
            if pads is None:
                continue
            actuated.append(np.concatenate([[spread], flex]))
            positions.append(pads[0])
            normals.append(pads[1])
    positions, normals = np.array(positions), np.array(normals)
    return ReachabilityManifold(contact_codes(positions, normals, config.distance_scale),
                                np.array(actuated), positions, normals, config, tried)


def default_cache_dir() -> str:
    """``$FINGERTIP_GRASP_CACHE`` when set, else the user cache directory (platformdirs)."""
    override = os.environ.get('FINGERTIP_GRASP_CACHE')
    if override:
        return override
    import platformdirs
    return platformdirs.user_cache_dir('fingertip_grasp_ros')


def cache_key(config: ReachabilityConfig, urdf_path: str) -> str:
    """A digest of the hand description (URDF bytes), the settings and the format."""
    with open(urdf_path, 'rb') as urdf:
        digest = hashlib.sha256(urdf.read())
    digest.update(json.dumps({'format': MANIFOLD_FORMAT, **asdict(config)},
                             sort_keys=True).encode())
    return digest.hexdigest()[:20]


def load_or_build_manifold(config: ReachabilityConfig = ReachabilityConfig(),
                           urdf_path: str | None = None, cache_dir: str | None = None
                           ) -> ReachabilityManifold:
    """The manifold from the cache, built and cached when missing, stale or unreadable.

    The cache file's name holds :func:`cache_key`, so a changed URDF or setting builds a new
    one. Writing goes to a temporary file renamed into place, so two processes building at
    once each leave a whole file and readers never see half of one. A corrupted file is
    rebuilt with a warning.
    """
    urdf_path = urdf_path or default_urdf_path()
    cache_dir = cache_dir or default_cache_dir()
    key = cache_key(config, urdf_path)
    path = os.path.join(cache_dir, f'reachability-{key}.npz')
    if os.path.exists(path):
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data['key']) != key:
                    raise ValueError('cache key mismatch')
                manifold = ReachabilityManifold(data['codes'], data['actuated'],
                                                data['pad_positions'], data['pad_normals'],
                                                config, int(data['tried']))
            if len(manifold) != config.samples or manifold.codes.shape[1:] != (6,):
                raise ValueError('unexpected array shapes')
            return manifold
        except Exception as error:  # any unreadable cache is rebuilt, never fatal
            _log.warning('reachability cache %s is unreadable (%s): rebuilding it', path, error)
    manifold = build_manifold(config, urdf_path)
    os.makedirs(cache_dir, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix='.reachability-', suffix='.npz', dir=cache_dir)
    try:
        with os.fdopen(handle, 'wb') as out:
            np.savez(out, key=np.array(key), codes=manifold.codes, actuated=manifold.actuated,
                     pad_positions=manifold.pad_positions, pad_normals=manifold.pad_normals,
                     tried=np.array(manifold.tried))
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    return manifold
