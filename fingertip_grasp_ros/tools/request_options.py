"""The command-line options of one plan request (``plan``): which object to grasp."""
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


def request_target(args):
    """The :class:`~fingertip_grasp_ros.core.perception.target.ObjectTarget` of the options,
    or None."""
    from fingertip_grasp_ros.core.perception.target import ObjectTarget
    return None if args.target is None else ObjectTarget(point=args.target)
