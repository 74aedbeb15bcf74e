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

A Barrett finger does not only touch with its pad: on a thin or sharply curved part the
distal link's front edge touches first, with the object's normal somewhere between the pad's
normal and the finger's direction. So each configuration is recorded once per *contact mode*,
every finger touching with its pad centre or with its tip (``tip_reach`` ahead of the pad
centre along the finger, the normal turned ``tip_angle_deg`` from the pad's towards the
finger's direction): eight codes a configuration, each kept when its contacts pass the same
distance and pressing tests. Contact samples are numbered mode-major, mode 0 (all pads) first,
so with ``tip_angle_deg`` 0 (pads only) a contact sample is its configuration.

The manifold is cached on disk per hand description and sampling settings (see
:func:`load_or_build_manifold`).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
import tempfile
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.hand.barrett import PROXIMAL_LIMITS, SPREAD_LIMITS, coupled_joints
from fingertip_grasp_ros.core.cache_dir import default_cache_dir
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables

_log = logging.getLogger(__name__)

#: Bump when the code or the sampling changes meaning, so old caches are not reused.
MANIFOLD_FORMAT = 2
_PAIRS = ((0, 1), (0, 2), (1, 2))
_PAIR_INDEX = (np.array([i for i, _ in _PAIRS]), np.array([j for _, j in _PAIRS]))
#: The manifold's arrays, as cached (by name).
ARRAYS = ('actuated', 'codes', 'contact_positions', 'contact_normals', 'configurations', 'tips')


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
    tip_angle_deg : float
        The tip contact's normal, turned from the pad's towards the finger's direction; 0
        records pad contacts only. Range [0, 90] deg.
    tip_reach : float
        The tip contact's distance ahead of the pad centre along the finger (m): the distal
        link's front edge, 3 mm ahead of the pad centre on our URDF. Range [0, 0.05] m.
    """

    samples: int = tunable(20000, 10, 10 ** 7,
                           doc='samples of the reachability manifold',
                           public_name='reachability_samples')
    seed: int = tunable(0, 0, 2 ** 32 - 1, public=False)
    distance_scale: float = tunable(0.1, 0, 1, low_open=True, unit='m', public=False)
    min_pad_distance: float = tunable(0.01, 0, 0.1, unit='m', public=False)
    min_press_cosine: float = tunable(0.2, -1, 1, public=False)
    tip_angle_deg: float = tunable(45.0, 0, 90, unit='deg',
                                   doc="tip contacts: normal turned from the pad's towards the "
                                       'finger (0: off)')
    tip_reach: float = tunable(0.003, 0, 0.05, unit='m',
                               doc='tip contacts: distance ahead of the pad centre along the '
                                   'finger')

    def __post_init__(self):
        validate_tunables(self)

    @property
    def contact_modes(self) -> np.ndarray:
        """Which fingers touch with their tips, one row per mode, shape (modes, 3), bool;
        mode 0 is all pads."""
        if self.tip_angle_deg == 0:
            return np.zeros((1, 3), dtype=bool)
        return np.array(list(itertools.product([False, True], repeat=3)))

    def contact_frames_in_pads(self, tips) -> tuple[np.ndarray, np.ndarray]:
        """Contact points and normals in each finger's pad-link frame (x along the finger, z
        the pad normal) for tip flags ``tips`` (..., 3): shapes (..., 3, 3) each."""
        tips = np.asarray(tips, dtype=bool)[..., None]
        angle = np.radians(self.tip_angle_deg)
        points = np.where(tips, [self.tip_reach, 0.0, 0.0], [0.0, 0.0, 0.0])
        directions = np.where(tips, [np.sin(angle), 0.0, np.cos(angle)], [0.0, 0.0, 1.0])
        return points, directions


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
    """Feasible hand configurations, their contact samples and the samples' codes.

    Attributes
    ----------
    actuated : ndarray, shape (K, 4)
        ``(spread, flex_1, flex_2, flex_3)`` of each configuration, radians.
    codes : ndarray, shape (M, 6)
        One per contact sample (a configuration in one contact mode).
    contact_positions, contact_normals : ndarray, shape (M, 3, 3)
        The contact samples' points and normals (into the grasp), hand frame.
    configurations : ndarray of int, shape (M,)
        The configuration (row of :attr:`actuated`) of each contact sample.
    tips : ndarray of bool, shape (M, 3)
        Which fingers of each contact sample touch with their tips.
    config : ReachabilityConfig
    tried : int
        Configurations drawn to find the K feasible ones.
    """

    actuated: np.ndarray
    codes: np.ndarray
    contact_positions: np.ndarray
    contact_normals: np.ndarray
    configurations: np.ndarray
    tips: np.ndarray
    config: ReachabilityConfig
    tried: int

    def __post_init__(self):
        object.__setattr__(self, '_tree', cKDTree(self.codes))

    def __len__(self) -> int:
        """Contact samples (what :meth:`query` indexes)."""
        return self.codes.shape[0]

    @property
    def pad_positions(self) -> np.ndarray:
        """Each configuration's pad centres in the hand frame, (K, 3, 3): mode 0's contacts."""
        return self.contact_positions[:len(self.actuated)]

    @property
    def pad_normals(self) -> np.ndarray:
        """Each configuration's pad normals (into the grasp), hand frame, (K, 3, 3)."""
        return self.contact_normals[:len(self.actuated)]

    def joints(self, index: int) -> np.ndarray:
        """The actuated joints (4,) of contact sample ``index``."""
        return self.actuated[self.configurations[index]]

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
            The nearest contact sample.
        """
        codes = contact_codes(positions, normals, self.config.distance_scale)
        residual, index = self._tree.query(codes)
        return residual, index

    def nearest(self, positions, normals, count: int):
        """The ``count`` nearest samples of each hypothesis, nearest first.

        Parameters
        ----------
        positions, normals : array-like, shape (..., 3, 3)
            As for :meth:`query`.
        count : int

        Returns
        -------
        residuals : ndarray, shape (..., count)
        indices : ndarray of int, shape (..., count)
        """
        codes = contact_codes(positions, normals, self.config.distance_scale)
        residuals, indices = self._tree.query(codes, k=min(int(count), len(self)))
        shape = (*codes.shape[:-1], -1)
        return np.reshape(residuals, shape), np.reshape(indices, shape)


def _presses(positions, normals, config: ReachabilityConfig) -> bool:
    """Contacts (3, 3) that can hold something: apart, each normal turned towards their
    centroid."""
    for i, j in _PAIRS:
        if np.linalg.norm(positions[i] - positions[j]) < config.min_pad_distance:
            return False
    towards = positions.mean(axis=0) - positions
    towards /= np.maximum(np.linalg.norm(towards, axis=1), 1e-12)[:, None]
    return bool(np.all(np.einsum('ij,ij->i', normals, towards) >= config.min_press_cosine))


def build_manifold(config: ReachabilityConfig = ReachabilityConfig(),
                   urdf_path: str | None = None, progress=None) -> ReachabilityManifold:
    """Rejection-sample ``config.samples`` feasible configurations and record their contact
    modes (see the module docstring). ``progress(done, total)``, when given, is told of the
    feasible configurations found as they come."""
    urdf_path = urdf_path or default_urdf_path()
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
            pads = hand.pad_frames()
            if not _presses(*pads, config) or hand.self_collisions():
                continue
            actuated.append(np.concatenate([[spread], flex]))
            positions.append(pads[0])
            normals.append(pads[1])
            if progress is not None and len(actuated) % 200 == 0:
                progress(len(actuated), config.samples)
    actuated, positions, normals = np.array(actuated), np.array(positions), np.array(normals)
    # contact samples, mode-major: (mode, configuration, contact positions, contact normals)
    modes = config.contact_modes
    rows = [(0, k, positions[k], normals[k]) for k in range(len(actuated))]  # checked above
    kinematics = PadKinematics(urdf_path)
    for mode, tips in enumerate(modes[1:], start=1):
        points, directions = config.contact_frames_in_pads(tips)
        for k, joints in enumerate(actuated):
            contact = kinematics.pad_frames(joints, points=points, directions=directions)
            if _presses(*contact, config):
                rows.append((mode, k, *contact))
    mode_of, configurations, contact_positions, contact_normals = (
        np.array(column) for column in zip(*rows))
    return ReachabilityManifold(
        actuated, contact_codes(contact_positions, contact_normals, config.distance_scale),
        contact_positions, contact_normals, configurations, modes[mode_of], config, tried)


def cache_key(config: ReachabilityConfig, urdf_path: str) -> str:
    """A digest of the hand description (URDF bytes), the settings and the format."""
    with open(urdf_path, 'rb') as urdf:
        digest = hashlib.sha256(urdf.read())
    digest.update(json.dumps({'format': MANIFOLD_FORMAT, **asdict(config)},
                             sort_keys=True).encode())
    return digest.hexdigest()[:20]


def manifold_cache_path(config: ReachabilityConfig = ReachabilityConfig(),
                        urdf_path: str | None = None, cache_dir: str | None = None) -> str:
    """The cache file of the manifold of ``config`` and the URDF (it may not exist yet)."""
    key = cache_key(config, urdf_path or default_urdf_path())
    return os.path.join(cache_dir or default_cache_dir(), f'reachability-{key}.npz')


def load_or_build_manifold(config: ReachabilityConfig = ReachabilityConfig(),
                           urdf_path: str | None = None, cache_dir: str | None = None,
                           progress=None) -> ReachabilityManifold:
    """The manifold from the cache, built and cached when missing, stale or unreadable.

    The cache file's name holds :func:`cache_key`, so a changed URDF or setting builds a new
    one. Writing goes to a temporary file renamed into place, so two processes building at
    once each leave a whole file and readers never see half of one. A corrupted file is
    rebuilt with a warning. ``progress`` is passed to :func:`build_manifold` when it builds.
    """
    urdf_path = urdf_path or default_urdf_path()
    cache_dir = cache_dir or default_cache_dir()
    key = cache_key(config, urdf_path)
    path = manifold_cache_path(config, urdf_path, cache_dir)
    if os.path.exists(path):
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data['key']) != key:
                    raise ValueError('cache key mismatch')
                manifold = ReachabilityManifold(
                    config=config, tried=int(data['tried']),
                    **{name: data[name] for name in ARRAYS})
            if (len(manifold.actuated) != config.samples or manifold.codes.shape[1:] != (6,)
                    or len(manifold.configurations) != len(manifold)):
                raise ValueError('unexpected array shapes')
            return manifold
        except Exception as error:  # any unreadable cache is rebuilt, never fatal
            _log.warning('reachability cache %s is unreadable (%s): rebuilding it', path, error)
    _log.info('building the reachability manifold (%d configurations, once per machine), '
              'cached in %s', config.samples, path)
    manifold = build_manifold(config, urdf_path, progress)
    if progress is not None:
        progress(config.samples, config.samples)
    os.makedirs(cache_dir, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix='.reachability-', suffix='.npz', dir=cache_dir)
    try:
        with os.fdopen(handle, 'wb') as out:
            np.savez(out, key=np.array(key), tried=np.array(manifold.tried),
                     **{name: getattr(manifold, name) for name in ARRAYS})
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    return manifold
