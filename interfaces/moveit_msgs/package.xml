<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>moveit_msgs</name>
  <version>0.1.0</version>
  <description>
    moveit_msgs/msg/Grasp and moveit_msgs/msg/GripperTranslation only, wire-compatible with
    those of moveit_msgs 2.x (ROS 2 Jazzy), for fingertip_grasp_ros in a virtualenv (there is
    no moveit_msgs wheel). A ROS workspace uses its installed moveit_msgs.
  </description>
  <maintainer email="maintainers@fingertip-grasp-ros.invalid">fingertip_grasp_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>
  <depend>trajectory_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
