"""Grasps from tabletop frames at one camera resolution, executed on the true object: Stable
with its 95 % Wilson interval.

    .venv/bin/python bench/resolution_stable_bench.py [--resolution 1280x720] [--frames 3]
        [--objects mug,milk_box,cylinder]

Each frame is scene_bench's (sim/tabletop.py: 58 degree field of view, 0.6 m away, 40 degrees
down, 1 mm noise, holes) at the given resolution, planned with the default settings (seed =
frame number) and the first grasp executed in pybullet on the true mesh standing on the
table (sim/execute.py). Run it on two versions of the planner to see whether a change of the
perception (the thinning of a finer camera) costs grasp quality.
"""
import argparse

import fingertip_grasp_ros  # noqa: F401  (before numpy: one BLAS thread)
import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.execute import TrueObject, execute_grasp
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import DepthCamera
from fingertip_grasp_ros.sim.tabletop import DEFAULT_DISTANCE, TabletopScene
from fingertip_grasp_ros.tools.intervals import percent_with_interval

UP = np.array([0.0, 0.0, 1.0])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--resolution', default='1280x720')
    parser.add_argument('--frames', type=int, default=3)
    parser.add_argument('--objects', default='mug,milk_box,cylinder')
    args = parser.parse_args()
    width, height = (int(v) for v in args.resolution.split('x'))
    camera = DepthCamera(width=width, height=height, distance=DEFAULT_DISTANCE)
    stable = runs = 0
    with GraspPlanner(PlannerConfig()) as planner:
        planner.load_manifold()
        for name in args.objects.split(','):
            scene = TabletopScene(load_object(name), camera=camera)
            for k in range(args.frames):
                frame = scene.view(rng=np.random.default_rng(k))
                result = planner.plan(frame.optical_cloud(), rng=np.random.default_rng(k))
                runs += 1
                if not result.success:
                    print(f'{name} frame {k}: no grasp ({result.reason})', flush=True)
                    continue
                grasp = result.grasp
                rotation, origin = frame.camera_pose
                quat = (Rotation.from_matrix(rotation)
                        * Rotation.from_quat(grasp.quat_xyzw)).as_quat()
                with BarrettHand() as hand:
                    truth = TrueObject(scene.mesh, hand, support=(UP, 0.0))
                    execution = execute_grasp(truth, grasp.joint_positions,
                                              rotation @ grasp.position + origin, quat,
                                              preshape_positions=grasp.preshape_positions)
                stable += bool(execution.stable)
                print(f'{name} frame {k}: stable {execution.stable}', flush=True)
    print(f'{args.resolution}: Stable {stable}/{runs}, {percent_with_interval(stable, runs)}')


if __name__ == '__main__':
    main()
