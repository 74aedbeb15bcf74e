# One planned precision grasp for the Barrett hand (BH8-282, urdf/barrett_hand.urdf of
# fingertip_grasp_ros). Every pose, point and vector is in pose.header.frame_id (the cloud's
# frame, or the requested target frame) and pose.header.stamp is the cloud's stamp.

# Pose of the palm frame (palm_link) at the grasp: orientation as a unit quaternion (x, y, z, w).
geometry_msgs/PoseStamped pose

# The same palm orientation stood off from pose along the approach (the palm's outward normal,
# away from the object): move here first in the pre-shape, then along a straight line to pose.
# Same header as pose.
geometry_msgs/PoseStamped pregrasp_pose

# Joint positions (rad) to approach in, before closing: the 8 joints of the URDF, names in
# name[]; velocity[] and effort[] empty. header as pose.header.
sensor_msgs/JointState preshape

# Joint positions (rad) of the closed grasp, fingers on the object: same names and order as
# preshape.
sensor_msgs/JointState joints

# Q: the L1 force-closure quality of the realised contacts (Ferrari-Canny with the sum of normal
# forces bounded by 1, torques divided by the object's radius about its centre); dimensionless,
# > 0 exactly when the contacts are force closure.
float64 quality

# R: the reachability residual of the synthesised contacts, the distance from their contact code
# to the nearest sample of the hand's reachability manifold; dimensionless, >= 0, smaller is
# better.
float64 reachability_residual

# Realised fingertip contacts on the object, one per finger (fingers 1, 2, 3), metres.
geometry_msgs/Point[] contacts

# Outward unit surface normals of the object at contacts[i], same order and length.
geometry_msgs/Vector3[] contact_normals

# contact_observed[i] is true when contacts[i] lies on surface the sensor observed, false when it
# lies on surface completed beyond the observed points; same order and length as contacts.
bool[] contact_observed

# Net wrench (N) the hand's closing joint torques leave unbalanced on the object at these
# contacts: 0 is an equilibrium grasp. NaN when it was not computed (rosidl cannot default a
# float to NaN, so a new message holds 0: a producer that does not compute it sets NaN).
float64 unbalanced_wrench

# The hand's joint trajectory, for a hand's JointTrajectoryController: the 8 joints of
# preshape by name; point 0 is the pre-shape (reached from the open hand: flexion joints at 0,
# spread at the pre-shape's), point 1 the closed grasp (joints), point 2 every flexion joint
# trajectory_squeeze rad further closed (the squeeze margin that presses the fingers on the
# object, within the joint limits). Each segment takes as long as its slowest joint needs at
# the BH8-282's joint speed (1 rad/s); velocities are given at every point, 0 at the last.
# header.stamp is zero (start when received) and header.frame_id empty (joints have no frame).
trajectory_msgs/JointTrajectory trajectory

# The palm's path (palm_link poses, same orientation throughout): poses[0] is pregrasp_pose,
# poses[1] pose, poses[2] the lift: pose moved lift_distance m (a node parameter) along up
# (given, from up_frame, the support plane's normal, or estimated; without any, back along
# the approach). header as pose.header.
geometry_msgs/PoseArray palm_path
