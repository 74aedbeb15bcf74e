"""Grasps from tabletop frames with and without a top-grasp approach cone, executed on the true
object: answered, within the cone, and Stable, each with its 95 % Wilson interval.

    .venv/bin/python bench/approach_cone_bench.py [--frames 5] [--objects mug,milk_box]
        [--half-angle 30]

Each frame is a default tabletop frame (sim/tabletop.py, 640x480, 1 mm noise, holes; frame k
drawn with seed k), planned with the default settings (seed k) once without a constraint and
once with the cone about the table's down (the palm moving down onto the object) of the given
half angle; the first grasp is executed in pybullet on the true mesh standing on the table
(sim/execute.py).
"""
import argparse

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.execute import TrueObject, execute_grasp
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene
from fingertip_grasp_ros.tools.intervals import percent_with_interval

UP = np.array([0.0, 0.0, 1.0])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=5)
    parser.add_argument('--objects', default='mug,milk_box')
    parser.add_argument('--half-angle', type=float, default=30.0)
    args = parser.parse_args()
    tally = {kind: {'runs': 0, 'answered': 0, 'inside': 0, 'stable': 0}
             for kind in ('unconstrained', 'cone')}
    with GraspPlanner(PlannerConfig()) as planner:
        planner.load_manifold()
        for name in args.objects.split(','):
            scene = TabletopScene(load_object(name))
            for k in range(args.frames):
                frame = scene.view(rng=np.random.default_rng(k))
                down = -frame.up_optical
                cone = ApproachConstraint(direction=tuple(down), half_angle=args.half_angle)
                for kind, approach in (('unconstrained', None), ('cone', cone)):
                    result = planner.plan(frame.optical_cloud(), rng=np.random.default_rng(k),
                                          approach=approach)
                    counts = tally[kind]
                    counts['runs'] += 1
                    if not result.success:
                        print(f'{name} frame {k} {kind}: no grasp ({result.reason})', flush=True)
                        continue
                    grasp = result.grasp
                    rotation, origin = frame.camera_pose
                    approach_axis = Rotation.from_quat(grasp.quat_xyzw).as_matrix()[:, 2]
                    angle = float(np.degrees(np.arccos(np.clip(approach_axis @ down, -1, 1))))
                    quat = (Rotation.from_matrix(rotation)
                            * Rotation.from_quat(grasp.quat_xyzw)).as_quat()
                    with BarrettHand() as hand:
                        truth = TrueObject(scene.mesh, hand, support=(UP, 0.0))
                        execution = execute_grasp(truth, grasp.joint_positions,
                                                  rotation @ grasp.position + origin, quat,
                                                  preshape_positions=grasp.preshape_positions)
                    counts['answered'] += 1
                    counts['inside'] += angle <= args.half_angle + 1e-6
                    counts['stable'] += bool(execution.stable)
                    print(f'{name} frame {k} {kind}: approach {angle:.1f} deg from down, '
                          f'stable {execution.stable}', flush=True)
    for kind, counts in tally.items():
        n = counts['runs']
        print(f'{kind}: answered {counts["answered"]}/{n} '
              f'{percent_with_interval(counts["answered"], n)}; within {args.half_angle:g} deg '
              f'of down {counts["inside"]}/{counts["answered"]}; Stable {counts["stable"]}/{n} '
              f'{percent_with_interval(counts["stable"], n)}')


if __name__ == '__main__':
    main()
