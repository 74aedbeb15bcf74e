"""Playing a hand trajectory as a controller plays it: the grasp's
:class:`~fingertip_grasp_ros.core.hand.trajectory.HandTrajectory` on the simulated hand.

ros2_control's ``JointTrajectoryController`` samples the trajectory at the controller
manager's update rate and sends each joint a position command: from the hand's state when the
trajectory arrives to the first point, then point to point, each segment a cubic in time
through both ends' positions and velocities (the controller's spline interpolation when points
carry positions and velocities), and after the last point it holds the last point's
positions. :func:`sample_trajectory` is that interpolation; :func:`play_trajectory` sends its
samples at :data:`CONTROLLER_RATE` to the scene's finger drive
(:meth:`~fingertip_grasp_ros.sim.grasp_scene.GraspScene.command_joints`: position control of
every joint capped at its stall torque, so a finger that meets the object stops there and
presses towards the squeezed point with at most that torque).
"""
from __future__ import annotations

import numpy as np

#: Hz: the controller manager's update rate (ros2_control's examples run 100 Hz).
CONTROLLER_RATE = 100.0


def _hermite(p0, v0, p1, v1, duration: float, t: float) -> np.ndarray:
    s = np.clip(t / duration, 0.0, 1.0)
    h00, h10 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s
    h01, h11 = -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
    return h00 * p0 + h10 * duration * v0 + h01 * p1 + h11 * duration * v1


def sample_trajectory(trajectory, start, time: float) -> np.ndarray:
    """The position command (8,) at ``time`` seconds after the trajectory arrived.

    Parameters
    ----------
    trajectory : HandTrajectory
    start : array-like, shape (8,)
        The joints when it arrived (at rest).
    time : float
        Seconds since it arrived; past the last point, the last point's positions.
    """
    previous = (np.asarray(start, dtype=float), np.zeros(len(trajectory.joint_names)), 0.0)
    for point in trajectory.points:
        if time <= point.time_from_start:
            duration = point.time_from_start - previous[2]
            if duration <= 0:
                return np.array(point.positions, dtype=float)
            return _hermite(previous[0], previous[1], point.positions, point.velocities,
                            duration, time - previous[2])
        previous = (np.asarray(point.positions, float), np.asarray(point.velocities, float),
                    point.time_from_start)
    return np.array(previous[0])


def trajectory_duration(trajectory) -> float:
    """Seconds from arrival to the last point."""
    return float(trajectory.points[-1].time_from_start)


def play_trajectory(scene, trajectory, rate: float = CONTROLLER_RATE, gravity=None,
                    hold: float = 0.0) -> None:
    """Play ``trajectory`` on ``scene`` (a :class:`~fingertip_grasp_ros.sim.grasp_scene.
    GraspScene`): a position command every 1 / ``rate`` s until its last point, then that
    point held for ``hold`` s more. ``gravity`` as in :meth:`GraspScene.step`."""
    if not rate > 0:
        raise ValueError(f'the controller rate must be > 0 Hz, got {rate}')
    if list(trajectory.joint_names) != list(scene.joint_names):
        raise ValueError(f'the trajectory names the joints {list(trajectory.joint_names)}, '
                         f'the hand has {list(scene.joint_names)}')
    start = scene.joint_positions()
    period, step = 1.0 / rate, scene.physics.time_step
    end = trajectory_duration(trajectory) + hold
    elapsed, next_tick = 0.0, 0.0
    while elapsed <= end + 1e-9:
        if elapsed >= next_tick - 1e-9:  # a controller update: the command at this tick
            scene.command_joints(sample_trajectory(trajectory, start, next_tick))
            next_tick += period
        now = elapsed
        scene.step(step, None if gravity is None else (lambda t: gravity(now + t)))
        elapsed += step
