"""ROS-free numerical core: imports numpy, scipy, open3d and pybullet only."""
