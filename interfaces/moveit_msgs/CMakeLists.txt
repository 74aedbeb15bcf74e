# moveit_msgs/msg/Grasp and the one message it nests, for the venv route (there is no
# moveit_msgs wheel); a ROS workspace uses its installed moveit_msgs instead (COLCON_IGNORE).
cmake_minimum_required(VERSION 3.5)
project(moveit_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperTranslation.msg"
  "msg/Grasp.msg"
  DEPENDENCIES geometry_msgs trajectory_msgs
)

ament_package()
