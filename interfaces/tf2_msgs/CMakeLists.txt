# tf2_msgs/msg/TFMessage alone, for the venv route (there is no tf2_msgs wheel); a ROS
# workspace uses its installed tf2_msgs instead (COLCON_IGNORE).
cmake_minimum_required(VERSION 3.5)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_package()
