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
    parser.add_argument('--approach', type=numbers(4, '--approach'), default=None,
                        metavar='X,Y,Z,DEG',
                        help='allowed approach cone: the direction the palm moves in towards '
                             'the object (the cloud\'s frame) and a half angle in degrees')
    parser.add_argument('--palm-box', type=numbers(6, '--palm-box'), default=None,
                        metavar='XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX',
                        help='a box (m, the cloud\'s frame) the palm must stay in')


def request_target(args):
    """The :class:`~fingertip_grasp_ros.core.perception.target.ObjectTarget` of the options,
    or None."""
    from fingertip_grasp_ros.core.perception.target import ObjectTarget
    return None if args.target is None else ObjectTarget(point=args.target)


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
