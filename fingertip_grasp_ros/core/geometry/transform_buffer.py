"""A small transform buffer: a frame tree with static and time-stamped transforms, as tf2 keeps.

Frames form a forest: each frame has at most one parent, set with
:meth:`TransformBuffer.set_transform` (``parent`` is tf's ``header.frame_id``, ``child`` its
``child_frame_id``; the transform maps points in ``child`` to ``parent``). A lookup chains the
transforms through the lowest common ancestor of the two frames, so any two frames of one tree
can be looked up, in either direction.

Time: stamps are integer nanoseconds (ROS time). A static transform holds at every time. A
dynamic one is kept as samples within a cache window (default 10 s, measured back from the
newest sample of that frame) and evaluated at the requested stamp by interpolating between the
two samples around it: translation linearly, rotation by quaternion slerp. A stamp after a
frame's newest sample by at most ``future_tolerance_ns`` (default 5 ms, one sample period of a
200 Hz publisher) takes the newest sample; any other stamp outside a frame's samples is an
:class:`ExtrapolationError`, which gives the available range. ``stamp_ns=None`` asks for the
latest transform: every dynamic link of the chain evaluated at the newest stamp they all have
data for (tf2's time 0).

Quaternions are (x, y, z, w), as ROS and scipy order them. Thread-safe: one lock guards the
tree, so a ROS subscription thread may write while a planner thread looks up. Memory is
bounded: a frame keeps only the samples of its cache window (and at most
``max_samples_per_frame`` of them).
"""
from __future__ import annotations

import bisect
import logging
import threading
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

_log = logging.getLogger(__name__)

NANOSECONDS = 1_000_000_000
#: Default length of the dynamic transforms' history, nanoseconds (tf2's default is 10 s too).
DEFAULT_CACHE_NS = 10 * NANOSECONDS
#: Default tolerance for a stamp after a frame's newest sample, nanoseconds.
DEFAULT_FUTURE_TOLERANCE_NS = 5_000_000
#: A quaternion whose norm is below this cannot be normalised into a rotation.
MIN_QUATERNION_NORM = 1e-6


class TransformError(LookupError):
    """A lookup that the buffer cannot answer; the message names the frames."""


class UnknownFrameError(TransformError):
    """A frame that no transform has mentioned (as parent or child)."""


class ConnectivityError(TransformError):
    """Two known frames in different trees: no chain of transforms joins them."""


class ExtrapolationError(TransformError):
    """The stamp is outside the time range for which a link of the chain has data."""


class ExtrapolationPastError(ExtrapolationError):
    """The stamp is before the oldest sample of a link of the chain."""


class ExtrapolationFutureError(ExtrapolationError):
    """The stamp is after the newest sample of a link of the chain (beyond the tolerance)."""


def _seconds(stamp_ns: int) -> str:
    return f'{stamp_ns / NANOSECONDS:.9f} s'


@dataclass(frozen=True, eq=False)
class RigidTransform:
    """A rotation and a translation: ``x_target = rotation @ x_source + translation``.

    Attributes
    ----------
    rotation : ndarray, shape (3, 3)
        Proper rotation matrix (read-only).
    translation : ndarray, shape (3,)
        Metres (read-only).
    """

    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        rotation = np.array(self.rotation, dtype=float)
        translation = np.array(self.translation, dtype=float)
        if rotation.shape != (3, 3):
            raise ValueError(f'rotation must have shape (3, 3), got {rotation.shape}')
        if translation.shape != (3,):
            raise ValueError(f'translation must have shape (3,), got {translation.shape}')
        rotation.setflags(write=False)
        translation.setflags(write=False)
        object.__setattr__(self, 'rotation', rotation)
        object.__setattr__(self, 'translation', translation)

    @classmethod
    def identity(cls) -> 'RigidTransform':
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def from_quat_xyzw(cls, translation, quat_xyzw) -> 'RigidTransform':
        """From a translation, shape (3,), and a unit quaternion (x, y, z, w), shape (4,)."""
        return cls(Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix(),
                   translation)

    @property
    def quat_xyzw(self) -> np.ndarray:
        """The rotation as a unit quaternion (x, y, z, w) with w >= 0, shape (4,)."""
        quat = Rotation.from_matrix(self.rotation).as_quat()
        return -quat if quat[3] < 0 else quat

    def apply(self, points) -> np.ndarray:
        """Transform points.

        Parameters
        ----------
        points : array-like, shape (N, 3) or (3,)
            In the source frame, metres.

        Returns
        -------
        ndarray, same shape as ``points``
            In the target frame.
        """
        array = np.asarray(points, dtype=float)
        if array.shape[-1:] != (3,) or array.ndim > 2:
            raise ValueError(f'points must have shape (N, 3) or (3,), got {array.shape}')
        return array @ self.rotation.T + self.translation

    def inverse(self) -> 'RigidTransform':
        """The transform from this one's target frame back to its source frame."""
        rotation = self.rotation.T
        return RigidTransform(rotation, -rotation @ self.translation)

    def __matmul__(self, other: 'RigidTransform') -> 'RigidTransform':
        """``a @ b`` applies ``b`` first: frame C to B by ``b``, then B to A by ``a``."""
        if not isinstance(other, RigidTransform):
            return NotImplemented
        return RigidTransform(self.rotation @ other.rotation,
                              self.rotation @ other.translation + self.translation)


class _Link:
    """The transform from one frame to its parent: static, or samples sorted by stamp."""

    __slots__ = ('parent', 'static', 'stamps', 'translations', 'quats_xyzw')

    def __init__(self, parent: str, static: bool):
        self.parent = parent
        self.static = static
        self.stamps: list = []
        self.translations: list = []
        self.quats_xyzw: list = []

    def insert(self, stamp_ns: int, translation: np.ndarray, quat_xyzw: np.ndarray,
               cache_ns: int, max_samples: int) -> bool:
        if self.static:
            self.stamps, self.translations, self.quats_xyzw = [stamp_ns], [translation], \
                [quat_xyzw]
            return True
        if self.stamps and stamp_ns < self.stamps[-1] - cache_ns:
            return False  # older than the window: it would be pruned at once
        index = bisect.bisect_left(self.stamps, stamp_ns)
        if index < len(self.stamps) and self.stamps[index] == stamp_ns:
            self.translations[index], self.quats_xyzw[index] = translation, quat_xyzw
            return True
        self.stamps.insert(index, stamp_ns)
        self.translations.insert(index, translation)
        self.quats_xyzw.insert(index, quat_xyzw)
        oldest = self.stamps[-1] - cache_ns
        drop = max(bisect.bisect_left(self.stamps, oldest), len(self.stamps) - max_samples)
        if drop > 0:
            del self.stamps[:drop], self.translations[:drop], self.quats_xyzw[:drop]
        return True

    def at(self, child: str, stamp_ns, future_tolerance_ns: int) -> RigidTransform:
        """The transform child -> parent at ``stamp_ns`` (None: the newest sample)."""
        if self.static or stamp_ns is None:
            return RigidTransform.from_quat_xyzw(self.translations[-1], self.quats_xyzw[-1])
        oldest, newest = self.stamps[0], self.stamps[-1]
        if stamp_ns > newest:
            if stamp_ns - newest <= future_tolerance_ns:
                return RigidTransform.from_quat_xyzw(self.translations[-1], self.quats_xyzw[-1])
            raise ExtrapolationFutureError(
                f'extrapolation into the future: {_seconds(stamp_ns)} is after the newest '
                f'transform {self.parent!r} -> {child!r} at {_seconds(newest)} by '
                f'{(stamp_ns - newest) / 1e6:.3f} ms; data from {_seconds(oldest)} to '
                f'{_seconds(newest)}')
        if stamp_ns < oldest:
            raise ExtrapolationPastError(
                f'extrapolation into the past: {_seconds(stamp_ns)} is before the oldest '
                f'transform {self.parent!r} -> {child!r} at {_seconds(oldest)} by '
                f'{(oldest - stamp_ns) / 1e6:.3f} ms; data from {_seconds(oldest)} to '
                f'{_seconds(newest)}')
        index = bisect.bisect_left(self.stamps, stamp_ns)
        if self.stamps[index] == stamp_ns:
            return RigidTransform.from_quat_xyzw(self.translations[index],
                                                 self.quats_xyzw[index])
        before, after = self.stamps[index - 1], self.stamps[index]
        alpha = (stamp_ns - before) / (after - before)
        translation = ((1.0 - alpha) * self.translations[index - 1]
                       + alpha * self.translations[index])
        slerp = Slerp([0.0, 1.0], Rotation.from_quat(
            [self.quats_xyzw[index - 1], self.quats_xyzw[index]]))
        return RigidTransform(slerp([alpha]).as_matrix()[0], translation)


class TransformBuffer:
    """Frame tree with static and time-stamped transforms; see the module docstring.

    Parameters
    ----------
    cache_ns : int
        How far back from a frame's newest sample dynamic samples are kept, nanoseconds
        (default 10 s).
    future_tolerance_ns : int
        A stamp at most this far after a frame's newest sample takes that sample,
        nanoseconds (default 5 ms).
    max_samples_per_frame : int
        Hard bound on the samples kept per dynamic frame, oldest dropped first (default
        10000: 10 s at 1 kHz).
    """

    def __init__(self, cache_ns: int = DEFAULT_CACHE_NS,
                 future_tolerance_ns: int = DEFAULT_FUTURE_TOLERANCE_NS,
                 max_samples_per_frame: int = 10_000):
        if not int(cache_ns) > 0:
            raise ValueError(f'cache_ns must be > 0, got {cache_ns}')
        if not int(future_tolerance_ns) >= 0:
            raise ValueError(f'future_tolerance_ns must be >= 0, got {future_tolerance_ns}')
        if not int(max_samples_per_frame) >= 2:
            raise ValueError(f'max_samples_per_frame must be >= 2, got {max_samples_per_frame}')
        self.cache_ns = int(cache_ns)
        self.future_tolerance_ns = int(future_tolerance_ns)
        self.max_samples_per_frame = int(max_samples_per_frame)
        self._links: dict = {}  # child frame -> _Link to its parent
        self._lock = threading.RLock()

    def set_transform(self, parent: str, child: str, stamp_ns: int, translation, quat_xyzw,
                      static: bool = False) -> bool:
        """Add the transform of ``child`` in ``parent`` (tf's frame_id and child_frame_id).

        Parameters
        ----------
        parent, child : str
            Frame ids, non-empty and different.
        stamp_ns : int
            ROS time of the transform, nanoseconds (>= 0); ignored for lookups of a static one.
        translation : array-like, shape (3,)
            Origin of ``child`` in ``parent``, metres.
        quat_xyzw : array-like, shape (4,)
            Orientation of ``child`` in ``parent`` as a quaternion (x, y, z, w); normalised
            here.
        static : bool
            True for a transform valid at all times (``/tf_static``).

        Returns
        -------
        bool
            False when a dynamic sample is older than the frame's cache window and was dropped.

        Raises
        ------
        ValueError
            For an empty or equal frame id, a negative stamp, a non-finite value, a zero
            quaternion, or a parent that would make the tree a loop. The buffer is unchanged.

        Notes
        -----
        A frame has one parent and is static or dynamic: a transform with another parent or
        of the other kind replaces the frame's history (logged), as a re-parented frame in tf.
        """
        if not isinstance(parent, str) or not isinstance(child, str) or not parent or not child:
            raise ValueError(f'frame ids must be non-empty strings, got parent={parent!r} '
                             f'child={child!r}')
        if parent == child:
            raise ValueError(f'a frame cannot be its own parent: {child!r}')
        stamp_ns = int(stamp_ns)
        if stamp_ns < 0:
            raise ValueError(f'stamp_ns must be >= 0, got {stamp_ns} ({parent!r} -> {child!r})')
        translation = np.array(translation, dtype=float)
        quat = np.array(quat_xyzw, dtype=float)
        if translation.shape != (3,):
            raise ValueError(f'translation must have shape (3,), got {translation.shape}')
        if quat.shape != (4,):
            raise ValueError(f'quat_xyzw must have shape (4,), got {quat.shape}')
        if not (np.all(np.isfinite(translation)) and np.all(np.isfinite(quat))):
            raise ValueError(f'non-finite transform {parent!r} -> {child!r}: translation '
                             f'{translation.tolist()}, quat_xyzw {quat.tolist()}')
        norm = float(np.linalg.norm(quat))
        if norm < MIN_QUATERNION_NORM:
            raise ValueError(f'zero quaternion in transform {parent!r} -> {child!r}: '
                             f'{quat.tolist()}')
        quat /= norm
        static = bool(static)
        with self._lock:
            ancestor = parent
            while ancestor in self._links:
                ancestor = self._links[ancestor].parent
                if ancestor == child:
                    raise ValueError(f'{parent!r} -> {child!r} would make a loop: {parent!r} '
                                     f'already descends from {child!r}')
            link = self._links.get(child)
            if link is None or link.parent != parent or link.static != static:
                if link is not None:
                    _log.warning('frame %r: now %s of %r (was %s of %r); its history is '
                                 'replaced', child, 'static' if static else 'dynamic', parent,
                                 'static' if link.static else 'dynamic', link.parent)
                link = self._links[child] = _Link(parent, static)
            return link.insert(stamp_ns, translation, quat, self.cache_ns,
                               self.max_samples_per_frame)

    def clear(self) -> None:
        """Forget every transform (e.g. after ROS time jumped backwards)."""
        with self._lock:
            self._links.clear()

    def frames(self) -> list:
        """Every known frame id, sorted."""
        with self._lock:
            known = set(self._links)
            known.update(link.parent for link in self._links.values())
        return sorted(known)

    def can_transform(self, target_frame: str, source_frame: str, stamp_ns=None) -> bool:
        """Whether :meth:`lookup` would succeed now."""
        try:
            self.lookup(target_frame, source_frame, stamp_ns)
        except TransformError:
            return False
        return True

    def root_of(self, frame: str) -> str:
        """The root of ``frame``'s tree (the frame itself when it has no parent): the fixed
        frame its tree hangs from.

        Raises
        ------
        UnknownFrameError
        """
        with self._lock:
            if frame not in self._links and frame not in {
                    link.parent for link in self._links.values()}:
                raise UnknownFrameError(f'frame "{frame}" is not known to the buffer')
            return self._path_to_root(frame)[-1]

    def _path_to_root(self, frame: str) -> list:
        path = [frame]
        while path[-1] in self._links:
            path.append(self._links[path[-1]].parent)
        return path

    def _chain(self, target_frame: str, source_frame: str):
        """Children whose links lead source -> common ancestor and target -> it."""
        known = self._links.keys() | {link.parent for link in self._links.values()}
        for name, frame in (('target_frame', target_frame), ('source_frame', source_frame)):
            if frame not in known:
                listed = ', '.join(sorted(known)[:20]) or 'none'
                raise UnknownFrameError(f'{name} {frame!r} is not a known frame (known: '
                                        f'{listed})')
        source_path = self._path_to_root(source_frame)
        target_path = self._path_to_root(target_frame)
        if source_path[-1] != target_path[-1]:
            raise ConnectivityError(
                f'{target_frame!r} and {source_frame!r} are not connected: {target_frame!r} '
                f'is in the tree rooted at {target_path[-1]!r}, {source_frame!r} in the one '
                f'rooted at {source_path[-1]!r}')
        in_target = set(target_path)
        common = next(frame for frame in source_path if frame in in_target)
        return (source_path[:source_path.index(common)],
                target_path[:target_path.index(common)])

    def latest_common_stamp_ns(self, target_frame: str, source_frame: str):
        """The stamp a lookup with ``stamp_ns=None`` uses: the newest that every dynamic link
        of the chain has data for, nanoseconds; None when the chain is static throughout.

        Raises
        ------
        TransformError
            For unknown or unconnected frames.
        """
        with self._lock:
            up, down = self._chain(target_frame, source_frame)
            newest = [self._links[child].stamps[-1] for child in up + down
                      if not self._links[child].static]
        return min(newest) if newest else None

    def lookup(self, target_frame: str, source_frame: str, stamp_ns=None) -> RigidTransform:
        """The transform from ``source_frame`` to ``target_frame`` at a time.

        Parameters
        ----------
        target_frame, source_frame : str
            Frame ids; ``result.apply(p)`` maps points in ``source_frame`` to ``target_frame``
            (tf2's ``lookup_transform(target_frame, source_frame, time)``).
        stamp_ns : int or None
            ROS time, nanoseconds; None for the latest (see
            :meth:`latest_common_stamp_ns`).

        Returns
        -------
        RigidTransform

        Raises
        ------
        UnknownFrameError, ConnectivityError, ExtrapolationPastError, ExtrapolationFutureError
            All are :class:`TransformError` (a ``LookupError``); the message names the frames
            and, for extrapolation, the time range that is available.
        """
        with self._lock:
            up, down = self._chain(target_frame, source_frame)
            if stamp_ns is None:
                newest = [self._links[child].stamps[-1] for child in up + down
                          if not self._links[child].static]
                stamp_ns = min(newest) if newest else None
            else:
                stamp_ns = int(stamp_ns)
            try:
                source_in_common = RigidTransform.identity()
                for child in up:
                    link = self._links[child]
                    source_in_common = link.at(child, stamp_ns, self.future_tolerance_ns) \
                        @ source_in_common
                target_in_common = RigidTransform.identity()
                for child in down:
                    link = self._links[child]
                    target_in_common = link.at(child, stamp_ns, self.future_tolerance_ns) \
                        @ target_in_common
            except ExtrapolationError as error:
                raise type(error)(f'cannot look up {source_frame!r} in {target_frame!r}: '
                                  f'{error}') from None
        return target_in_common.inverse() @ source_in_common
