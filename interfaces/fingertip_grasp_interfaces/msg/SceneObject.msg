# One object found standing on the support plane, in the frame of the SceneObjects message
# that holds it (its header.frame_id). Metres.

# Mean of the object's points.
geometry_msgs/Point centroid

# Lower and upper corner of an axis-aligned box, in the header's frame, that holds every point
# of the object. When the answer's frame is not the cloud's, it is the box of the cloud-frame
# box's eight corners moved there: it still holds the object, and is larger where the frames
# are turned against each other.
geometry_msgs/Point box_min
# The box's upper corner.
geometry_msgs/Point box_max

# The object's size along the support plane and above it, whatever the frame: its two
# horizontal sides (x the larger, y the smaller, measured along its own principal axes in the
# plane) and its height above the plane (z). Zero when the scene has no support plane.
geometry_msgs/Vector3 size_on_plane

# Points of the cloud (full resolution) that belong to the object.
uint32 points

# True when the object touches the border of an organised cloud's image (within 2 pixels): the
# camera saw only part of it, and its far side may be missing. False for unorganised clouds.
bool cut_by_border
