"""Hierarchical Fingertip Space precision grasp planning for the Barrett hand.

The numerical core (``fingertip_grasp_ros.core``) imports no ROS; the ROS layer
(``fingertip_grasp_ros.ros``) only converts messages and runs the node.
"""
import os

# One BLAS thread unless told otherwise (before numpy loads OpenBLAS): the planner's arrays
# are small or thin, and on a few cores shared with a robot's other processes OpenBLAS's
# thread pool costs far more than it gains on products such as a depth frame's (N, 3) points
# times a rotation. Set OPENBLAS_NUM_THREADS to choose otherwise.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
from fingertip_grasp_ros.core.geometry.cloud import PointCloud, load_cloud
from fingertip_grasp_ros.core.space.fingertip_space import (
    FingertipSpace, FingertipSpaceConfig, build_fingertip_space, fingertip_radius,
)
from fingertip_grasp_ros.core.space.hierarchy import FingertipHierarchy, HierarchyConfig, build_hierarchy
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.core.planner_results import Grasp, PlanResult
from fingertip_grasp_ros.core.grasp.tracking import TrackingConfig, TrackingVerdict
from fingertip_grasp_ros.core.planner_tracking import GraspTracker
from fingertip_grasp_ros.core.perception.target import ObjectTarget
from fingertip_grasp_ros.core.perception.scene_report import SceneReport, plan_scene_report
from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.hand.moveit_grasp import MoveItGrasp, moveit_grasp, moveit_grasps

__all__ = [
    'PointCloud', 'load_cloud',
    'FingertipSpace', 'FingertipSpaceConfig', 'build_fingertip_space', 'fingertip_radius',
    'FingertipHierarchy', 'HierarchyConfig', 'build_hierarchy',
    'GraspPlanner', 'PlannerConfig', 'Grasp', 'PlanResult',
    'GraspTracker', 'TrackingConfig', 'TrackingVerdict',
    'ObjectTarget', 'ApproachConstraint', 'SceneReport', 'plan_scene_report',
    'MoveItGrasp', 'moveit_grasp', 'moveit_grasps',
]
