# A straight move of the gripper, wire-compatible with moveit_msgs/msg/GripperTranslation of
# moveit_msgs 2.x (same package, field names, types and order, so the same type hash): how
# the hand comes in before a grasp, or goes away after one.

# Which way the gripper moves, in the header's frame.
geometry_msgs/Vector3Stamped direction

# How far it should move along direction (m).
float32 desired_distance

# The least distance (m) that must be reachable for the grasp to be tried at all.
float32 min_distance
