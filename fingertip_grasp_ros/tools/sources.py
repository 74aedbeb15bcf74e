"""Where the command line's cloud comes from: a built-in object scanned by the virtual sensor
(merged, one view, on a table, or segmented out of a table frame) or a file; and what it is
told about the view: where the sensor was (``--viewpoint``) and where up is (``--up``).
"""
from __future__ import annotations

import argparse
import os
from dataclasses import replace

import numpy as np


def add_source_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--object', default=None,
                        help='a built-in object (see `fingertip-grasp objects`); default bunny')
    source.add_argument('--cloud', default=None, metavar='FILE',
                        help='a point cloud (.ply .pcd .xyz .xyzn) or mesh (.obj .stl) file')
    parser.add_argument('--radius', default='r1',
                        help='fingertip radius: r1 (11.5 mm), r2 (26 mm) or metres')
    parser.add_argument('--partial', action='store_true',
                        help='plan on a single virtual view of a built-in object')
    _add_table_argument(parser)
    parser.add_argument('--segmented', action='store_true',
                        help='with --table: keep only the object\'s pixels of the frame (camera '
                             'frame, no table), as a perception pipeline\'s cluster')
    parser.add_argument('--viewpoint', type=_viewpoint, default='file', metavar='X,Y,Z|none',
                        help='with --cloud: where the sensor was, in the file\'s frame, or '
                             '"none" for a merged scan (default: a PCD\'s VIEWPOINT, else the '
                             'origin for point files; meshes are complete scans)')
    add_view_argument(parser)
    add_noise_argument(parser)
    add_up_argument(parser)
    parser.add_argument('--seed', type=int, default=0, help='random seed')


def add_up_argument(parser: argparse.ArgumentParser, truth: bool = False) -> None:
    parser.add_argument('--up', type=_up if not truth else _up_or_truth, default=None,
                        metavar='X,Y,Z' + ('|truth' if truth else ''),
                        help='where up is, in the cloud\'s frame (the support is then inferred '
                             'under the object when the cloud shows no table); without it a '
                             'camera-frame view\'s up is estimated' +
                             ('; "truth": the scene\'s own up' if truth else ''))


def _three_numbers(text: str, what: str) -> np.ndarray:
    try:
        values = np.array([float(part) for part in text.split(',')])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(f'{what} takes X,Y,Z (three numbers), got {text!r}')
    return values


def _up(text: str) -> np.ndarray:
    up = _three_numbers(text, '--up')
    if not np.linalg.norm(up) > 1e-9:
        raise argparse.ArgumentTypeError(f'--up must not be all zero, got {text!r}')
    return up


def _up_or_truth(text: str):
    return 'truth' if text == 'truth' else _up(text)


def _viewpoint(text: str):
    if text in ('file', 'none'):  # 'file': what the file says (the default)
        return None if text == 'none' else text
    return _three_numbers(text, '--viewpoint')


def describe_view(cloud) -> str:
    """Which viewpoint and which up the cloud comes with, in words."""
    def vector(v):
        return '(' + ', '.join(f'{x:.3g}' for x in v) + ')'
    where = ('none (a merged scan: no completion)' if cloud.viewpoint is None
             else vector(cloud.viewpoint))
    up = 'not given' if cloud.up is None else vector(cloud.up)
    return f'viewpoint {where}, up {up} in "{cloud.frame_id}"'


def _add_table_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--table', action='store_true',
                        help='stand the built-in object on a table and take one 640x480 '
                             'depth frame of it, table included, in the camera\'s optical '
                             'frame, as a robot sees it')


def add_noise_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--noise', type=float, default=None, metavar='SIGMA',
                        help='Gaussian depth noise in metres along the virtual sensor rays '
                             '(default 0, 0.001 on a --table)')


def noise_of(args) -> float:
    """The --noise asked for, or its default (1 mm for a table frame, else none)."""
    noise = args.noise if args.noise is not None else (
        0.001 if getattr(args, 'table', False) else 0.0)
    if not (noise >= 0 and np.isfinite(noise)):
        raise ValueError(f'--noise must be a non-negative number of metres, got {noise}')
    return noise


def add_view_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--view', type=_view_angles, default=None, metavar='AZ,EL',
                        help='with --partial: the camera at azimuth AZ and elevation EL, degrees '
                             '(default -51,25: front right)')


def _view_angles(text: str) -> tuple[float, float]:
    """``AZ,EL`` in degrees, for --view."""
    try:
        azimuth, elevation = (float(part) for part in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'expected AZIMUTH,ELEVATION in degrees (e.g. 90,30), got {text!r}') from None
    if not (np.isfinite(azimuth) and -90.0 <= elevation <= 90.0):
        raise argparse.ArgumentTypeError(
            f'azimuth must be finite and elevation within [-90, 90] degrees, got {text!r}')
    return azimuth, elevation


def _view_direction(args):
    """The --view direction (3,), or None; refused without --partial or --table."""
    from fingertip_grasp_ros.sim.scanner import view_direction

    if args.view is None:
        return None
    if not (args.partial or getattr(args, 'table', False)):
        raise ValueError('--view chooses the camera of a single view: add --partial')
    return view_direction(*args.view)


def load_source(args):
    """The cloud named by --object/--cloud, and a label for it."""
    from fingertip_grasp_ros.core.geometry.cloud import load_cloud
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.scanner import scan_object

    rng = np.random.default_rng(args.seed)
    up = getattr(args, 'up', None)
    if args.cloud is not None:
        if args.partial or args.noise or args.view is not None or args.table or args.segmented:
            raise ValueError('--partial, --table, --segmented, --view and --noise apply to '
                             'built-in objects, not to --cloud')
        cloud = load_cloud(args.cloud, rng=rng, viewpoint=args.viewpoint)
        return (cloud if up is None else replace(cloud, up=up)), os.path.basename(args.cloud)
    if not isinstance(args.viewpoint, str):
        raise ValueError('--viewpoint applies to --cloud files; the virtual sensor knows its own')
    if args.segmented and not args.table:
        raise ValueError('--segmented keeps the object\'s pixels of a table frame: add --table')
    name = args.object or 'bunny'
    noise = noise_of(args)
    view = _view_direction(args)
    label = name + (' on a table' if args.table else '') + (
        ', segmented' if args.segmented else '') + (
        ' (partial view)' if args.partial and view is None and not args.table else '') + \
        (f' (view from {args.view[0]:g}, {args.view[1]:g} degrees)' if view is not None
         else '') + (f' (noise {noise * 1000:g} mm)' if noise else '')
    if args.table:
        from fingertip_grasp_ros.sim.tabletop import (
            DEFAULT_AZIMUTH_DEG, DEFAULT_ELEVATION_DEG, TabletopScene)
        azimuth, elevation = args.view or (DEFAULT_AZIMUTH_DEG, DEFAULT_ELEVATION_DEG)
        frame = TabletopScene(load_object(name)).view(azimuth, elevation, noise, rng)
        cloud = frame.segmented_cloud() if args.segmented else frame.optical_cloud()
    else:
        cloud = scan_object(load_object(name), partial=args.partial, noise_std=noise, rng=rng,
                            view=view)
    return (cloud if up is None else replace(cloud, up=up)), label
