"""The Barrett BH8-282: its description and URDF, fingertip pad kinematics, the pybullet
collision model, the sampled reachability manifold and palm clearance."""
