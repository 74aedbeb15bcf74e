"""The physics engines that judge a grasp (pybullet, MuJoCo), as columns named after them.

Both engines run the same two procedures on the same hand, drive and convex pieces: the hold
test (close, lift, shake) and DexGraspBench's disturbance protocol. pybullet takes the
planner's friction; MuJoCo takes DexGraspBench's contact settings (mu 0.6, torsional 0.02;
:class:`~fingertip_grasp_ros.sim.mujoco_hand.MujocoPhysics`). docs/hold.md compares them.
"""
from __future__ import annotations

import numpy as np

ENGINES = ('pybullet', 'mujoco')
PHYSICS = ('pybullet', 'mujoco', 'both')


def engines_of(physics: str) -> tuple:
    """The engines a ``--physics`` choice runs; a ValueError that says how to install MuJoCo
    when the choice needs it and it is missing."""
    if physics not in PHYSICS:
        raise ValueError(f'--physics must be one of {", ".join(PHYSICS)}, got {physics!r}')
    if physics != 'pybullet':
        from fingertip_grasp_ros.sim.mujoco_hand import require_mujoco
        require_mujoco()
    return ENGINES if physics == 'both' else (physics,)


def add_judge_arguments(parser) -> None:
    """``--protocol`` and ``--physics`` on an argparse parser."""
    parser.add_argument('--protocol', action='store_true',
                        help="also judge each grasp by DexGraspBench's disturbance protocol "
                             '(10 N/kg for 2 s along +-x, +-y, +-z)')
    parser.add_argument('--physics', choices=PHYSICS, default='pybullet',
                        help='the engine(s) of the hold test and the protocol: pybullet, '
                             'mujoco (pip install .[mujoco]) or both')


def judge_physics(engine: str, mesh, joint_positions, preshape_positions, position,
                  quat_xyzw, *, friction: float = 0.5, held: bool = True,
                  protocol: bool = True) -> dict:
    """The hold test and the protocol of one engine on one grasp (object frame).

    Returns
    -------
    dict
        ``held_<engine>``, ``held_phase_<engine>``, ``mass_<engine>`` (with ``held``) and
        ``protocol_held_<engine>``, ``protocol_failed_<engine>`` (with ``protocol``; the
        failed directions comma-separated).
    """
    if engine == 'pybullet':
        from fingertip_grasp_ros.sim.disturbance_protocol import disturbance_test
        from fingertip_grasp_ros.sim.contact_physics import ContactPhysics
        from fingertip_grasp_ros.sim.held import held_test
        physics = ContactPhysics(friction=friction)
    elif engine == 'mujoco':
        from fingertip_grasp_ros.sim.mujoco_hold import (
            MujocoPhysics, mujoco_disturbance_test as disturbance_test,
            mujoco_held_test as held_test)
        physics = MujocoPhysics()
    else:
        raise ValueError(f'unknown engine {engine!r}; known: {", ".join(ENGINES)}')
    pose = (np.asarray(joint_positions, float), np.asarray(position, float),
            np.asarray(quat_xyzw, float))
    options = dict(preshape_positions=np.asarray(preshape_positions, float), physics=physics)
    columns = {}
    if held:
        hold = held_test(mesh, *pose, **options)
        columns.update({f'held_{engine}': bool(hold.held), f'held_phase_{engine}': hold.phase,
                        f'mass_{engine}': float(hold.mass)})
    if protocol:
        verdict = disturbance_test(mesh, *pose, stop_at_failure=True, **options)
        columns.update({f'protocol_held_{engine}': bool(verdict.held),
                        f'protocol_failed_{engine}': ','.join(verdict.failed)})
    return columns


def _percent(values) -> float | None:
    values = [bool(v) for v in values if v is not None]
    return 100.0 * float(np.mean(values)) if values else None


def mujoco_summary(records, pybullet_held: str = 'held', judged: str = 'held_reason') -> dict:
    """MuJoCo's columns of a summary row: Held and the protocol in MuJoCo, and how often the
    two engines' Held agree on the grasps both judged (records with ``judged`` and
    ``held_mujoco``); None where nothing was judged."""
    both = [r for r in records if 'held_mujoco' in r and judged in r]
    return {'held_mujoco_pct': _percent(r.get('held_mujoco') for r in records),
            'protocol_mujoco_pct': _percent(r.get('protocol_held_mujoco') for r in records),
            'engines_agree_pct': _percent(r['held_mujoco'] == r[pybullet_held] for r in both)}
