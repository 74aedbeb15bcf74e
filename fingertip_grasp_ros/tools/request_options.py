"""The command-line options of one plan request (``plan``): which object to grasp, and from
where the hand may come."""
from __future__ import annotations

import argparse

import numpy as np


def numbers(count: int, option: str):
    """An argparse type: ``count`` comma-separated finite numbers, as a tuple of float."""
    def parse(text: str) -> tuple:
        try:
            values = tuple(float(v) for v in text.split(','))
        except ValueError:
            values = ()
        if len(values) != count or not np.all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(
                f'{option} takes {count} comma-separated numbers, got {text!r}')
        return values
    return parse


def add_request_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--target', type=numbers(3, '--target'), default=None,
                        metavar='X,Y,Z',
                        help='grasp the object nearest this point (m, the cloud\'s frame); '
                             'a point 5 cm or more from every object names none')
    parser.add_argument('--target-indices', default=None, metavar='FILE',
                        help='grasp the object holding most of these row-major point indices '
                             '(pixel row * width + column of an organised cloud): a .npy '
                             'array or a text file of integers')
    parser.add_argument('--target-roi', type=numbers(4, '--target-roi'), default=None,
                        metavar='X,Y,W,H',
                        help='grasp the object with most pixels in this image region '
                             '(x_offset, y_offset, width, height; organised clouds only)')
    parser.add_argument('--approach', type=numbers(4, '--approach'), default=None,
                        metavar='X,Y,Z,DEG',
                        help='allowed approach cone: the direction the palm moves in towards '
                             'the object (the cloud\'s frame) and a half angle in degrees')
    parser.add_argument('--palm-box', type=numbers(6, '--palm-box'), default=None,
                        metavar='XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX',
                        help='a box (m, the cloud\'s frame) the palm must stay in')


def read_indices(path: str) -> tuple:
    """Row-major point indices from a .npy file or a text file of integers (any whitespace
    or commas between them); a file that holds anything else is refused."""
    try:
        if path.endswith('.npy'):
            values = np.load(path, allow_pickle=False)
        else:
            with open(path) as text:
                values = np.array([float(v) for v in text.read().replace(',', ' ').split()])
    except (OSError, ValueError) as error:
        raise ValueError(f'--target-indices: cannot read {path}: {error}') from None
    values = np.asarray(values).ravel()
    if values.size == 0 or not np.issubdtype(values.dtype, np.number) or not np.all(
            np.isfinite(values)) or np.any(values != np.round(values)) or np.any(values < 0):
        raise ValueError(f'--target-indices: {path} must hold non-negative whole numbers')
    return tuple(int(v) for v in values)


def request_target(args):
    """The :class:`~fingertip_grasp_ros.core.perception.target.ObjectTarget` of the options
    (at most one of ``--target``, ``--target-indices``, ``--target-roi``), or None."""
    from fingertip_grasp_ros.core.perception.target import ObjectTarget
    given = {option: value for option, value in (
        ('--target', args.target), ('--target-indices', args.target_indices),
        ('--target-roi', args.target_roi)) if value is not None}
    if len(given) > 1:
        raise ValueError(f'a target is one of --target, --target-indices, --target-roi: got '
                         f'{", ".join(given)}')
    if not given:
        return None
    if '--target' in given:
        return ObjectTarget(point=args.target)
    if '--target-indices' in given:
        return ObjectTarget(indices=read_indices(args.target_indices))
    roi = args.target_roi
    if any(v != round(v) for v in roi):
        raise ValueError(f'--target-roi takes whole pixels, got {roi}')
    try:
        return ObjectTarget(roi=tuple(int(v) for v in roi))
    except ValueError as error:
        raise ValueError(f'--target-roi: {error}') from None


def request_approach(args):
    """The :class:`~fingertip_grasp_ros.core.hand.approach.ApproachConstraint` of the options,
    or None; a bad one is refused naming its option."""
    from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
    if args.approach is None and args.palm_box is None:
        return None
    cone = {} if args.approach is None else {'direction': args.approach[:3],
                                             'half_angle': args.approach[3]}
    box = {} if args.palm_box is None else {'palm_min': args.palm_box[:3],
                                            'palm_max': args.palm_box[3:]}
    try:
        return ApproachConstraint(**cone, **box)
    except ValueError as error:
        option = '--palm-box' if 'palm box' in str(error) else '--approach'
        raise ValueError(f'{option}: {error}') from None
