# The transforms published on /tf and /tf_static, wire-compatible with tf2_msgs/msg/TFMessage of
# ROS 2 Jazzy (the same package name, field name and type, so the same type hash).
geometry_msgs/TransformStamped[] transforms
