# One grasp for an end-effector, wire-compatible with moveit_msgs/msg/Grasp of moveit_msgs 2.x
# (same package, field names, types and order, so the same type hash). It describes where the
# end-effector goes and how the hand moves, not a point on the object.

# A name of this grasp.
string id

# The hand's joints before the grasp (positions are what counts).
trajectory_msgs/JointTrajectory pre_grasp_posture

# The hand's joints closing for the grasp (positions, and efforts where given).
trajectory_msgs/JointTrajectory grasp_posture

# The pose of the end-effector's parent link at the grasp.
geometry_msgs/PoseStamped grasp_pose

# How good the grasp is: a success probability or another score.
float64 grasp_quality

# The move in towards the object before closing.
GripperTranslation pre_grasp_approach

# The move away with the object held, after closing.
GripperTranslation post_grasp_retreat

# The move away after the object was let go at a place.
GripperTranslation post_place_retreat

# The largest contact force (N) to grasp with; zero or less: no limit.
float32 max_contact_force

# Objects known to the planning scene that the grasp may touch, push or move.
string[] allowed_touch_objects
