<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fingertip_grasp_ros</name>
  <version>0.1.0</version>
  <description>
    Precision (fingertip) grasp planning for the Barrett hand from object point clouds:
    the Hierarchical Fingertip Space method (Hang, Stork, Kragic, IROS 2014) with a pybullet
    model of the hand.
  </description>
  <maintainer email="maintainers@fingertip-grasp-ros.invalid">fingertip_grasp_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- In this repository: interfaces/fingertip_grasp_interfaces (docs/interfaces.md). -->
  <exec_depend>fingertip_grasp_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- Not in rosdep's default keys: install with pip (see README). -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <exec_depend>python3-open3d-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
