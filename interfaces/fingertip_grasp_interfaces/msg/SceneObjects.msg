# What scene preparation found in the planned cloud: the support plane, every object on it, and
# which one the plan took and why. Published latched on scene/objects after each plan, and
# returned in the PlanGrasp answer (service and action).

# The planned cloud's stamp; frame_id is the frame of every value below (the answer's frame:
# the request's target_frame, else the node's target_frame parameter, else the cloud's).
# frame_id is empty when there is no scene (the plan stopped before scene preparation, or
# the answer refused the cloud or the request).
std_msgs/Header header

# True when a support plane was found in the cloud or placed under a segmented object; the
# plane_* fields are zero otherwise.
bool has_plane

# The support plane: plane_normal . x + plane_offset = 0 for x on it, plane_normal a unit
# vector pointing up, away from the table (towards the camera).
geometry_msgs/Vector3 plane_normal
# Metres.
float64 plane_offset

# True for a support the cloud does not show: a plane under the lowest points of a segmented
# object, along up (given, from up_frame, or estimated).
bool plane_inferred

# Cloud points lying on the plane (within the RANSAC threshold); 0 for an inferred plane.
uint32 plane_points

# Every object found on the plane, in the order the planner numbers them (object 1 is
# objects[0]). Empty when there is no support plane: the whole cloud is then the object.
SceneObject[] objects

# Index into objects of the object the plan took; -1 when it took none (a requested target
# that names no object, nothing on the plane) or there is no plane.
int32 taken

# Why that object was taken (the request's target, or the node's target rule: nearest the
# optical axis, or the largest), or why none was.
string taken_reason

# The scene in one line, as the answer's message gives it.
string description

# Warnings about the taken object: cut by the image border or the workspace box, wider than
# the hand can span.
string[] warnings
