"""Hierarchical Fingertip Space precision grasp planning for the Barrett hand.

The numerical core (``fingertip_grasp_ros.core``) imports no ROS; the ROS layer
(``fingertip_grasp_ros.ros``) only converts messages and runs the node.
"""
from fingertip_grasp_ros.core.cloud import PointCloud, load_cloud
from fingertip_grasp_ros.core.fingertip_space import (
    FingertipSpace, FingertipSpaceConfig, build_fingertip_space, fingertip_radius,
)
from fingertip_grasp_ros.core.hierarchy import FingertipHierarchy, HierarchyConfig, build_hierarchy
from fingertip_grasp_ros.core.planner import Grasp, GraspPlanner, PlannerConfig, PlanResult

__all__ = [
    'PointCloud', 'load_cloud',
    'FingertipSpace', 'FingertipSpaceConfig', 'build_fingertip_space', 'fingertip_radius',
    'FingertipHierarchy', 'HierarchyConfig', 'build_hierarchy',
    'GraspPlanner', 'PlannerConfig', 'Grasp', 'PlanResult',
]
