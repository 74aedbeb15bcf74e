# planner_node parameters with their defaults, generated from PlannerConfig by
# scripts/generate_interface_files.py (test/ros/test_interface_docs.py checks it).
# Use: ros2 run fingertip_grasp_ros planner_node --ros-args --params-file <this file>
/**:
  ros__parameters:
    # fingertip pad radius r (Barrett r1 = 0.0115, r2 = 0.026); a number in (0.002, 0.1] m
    fingertip_radius: 0.0115
    # every link of the hand stays this far above the support plane; a number in [0, 0.05] m
    table_margin: 0.005
    # spacing of the object points for the palm clearance; a number in [0.001, 0.05] m
    obstacle_voxel: 0.01
    # spacing of the cloud points the collision surface is made of; a number in [0.001, 0.05] m
    surface_spacing: 0.003
    # largest quadric error (area-weighted squared distance) an edge collapse of the collision surface may add (0: no simplification); a number in [0, 1e-08] m^4
    surface_decimation: 1.0e-11
    # collision surface built in a worker process on the second core beside the fingertip space and the first search (serial: all in the planning thread; the same grasps); one of 'parallel', 'serial'
    parallel_stages: 'parallel'
    # an organised depth frame's ranges smoothed by a bilateral filter, or not (none); one of 'bilateral', 'none'
    depth_smoothing: 'bilateral'
    # depth noise the smoothing aims to leave; quieter frames are not smoothed; a number in (0, 0.01] m
    residual_noise: 0.0005
    # widest the depth smoothing may be (pixels, one standard deviation); a number in [0.5, 10] px
    max_smoothing_px: 4.0
    # pixels of its 5 x 5 window a depth pixel needs on its own surface (fewer: a flying pixel, dropped; 0: off); an integer in [0, 24]
    flying_pixel_support: 7
    # RANSAC inlier distance of the support plane (depth noise); a number in (0, 0.05] m
    plane_threshold: 0.005
    # points lower than this above the support plane belong to it; a number in [0, 0.05] m
    object_clearance: 0.005
    # points closer than this belong to one object; a number in (0.002, 0.2] m
    cluster_distance: 0.015
    # which object on the support plane to grasp: the one nearest the optical axis, or the largest; one of 'nearest', 'largest'
    target: 'nearest'
    # lower corner (cloud frame) of the box objects are looked for in; three numbers (x, y, z), infinite for an unbounded side, m
    workspace_min: [-.inf, -.inf, -.inf]
    # upper corner (cloud frame) of the box objects are looked for in; three numbers (x, y, z), infinite for an unbounded side, m
    workspace_max: [.inf, .inf, .inf]
    # other objects within this distance of the target are obstacles; a number in [0, 2] m
    obstacle_radius: 0.3
    # 'mirror': one view on a support plane is completed by symmetry, 'none': plan on what was seen; one of 'mirror', 'none'
    completion: 'mirror'
    # fingertip unit filter: mean normal deviation limit; a number in (0, 90) deg
    max_normal_deviation_deg: 25.0
    # fingertip unit filter: RMS distance from the plane, in r; a number in (0, 1) r
    max_planarity: 0.1
    # hierarchy levels below the root (paper: 4); an integer in [1, 8]
    levels: 4
    # cells at the coarsest searched level (paper: 20); an integer in [2, 1000]
    top_cells: 20
    # weight of normals against positions in the clustering, in object sizes; a number in [0, 10] object sizes
    alpha: 1.0
    # Algorithm 1 refinement steps per level (paper: 100); an integer in [1, 100000]
    max_iterations: 100
    # T of the acceptance probability, Eq. 6; a number in (0, 10]
    temperature: 0.01
    # -beta of Psi = Q + beta R (paper: 0.4); a number in [0, 100]
    reachability_weight: 0.4
    # Coulomb friction coefficient mu; a number in [0, 5]
    friction: 0.5
    # edges of each linearised friction cone for the reported Q; an integer in [3, 64]
    cone_edges: 8
    # children combinations tried per extension step; an integer in [1, 100000]
    max_extension_candidates: 512
    # cone edges while searching (4 is a conservative, faster bound); an integer in [3, 64]
    search_cone_edges: 4
    # gamma: Psi penalty per metre of palm intrusion (0: the paper's Psi); a number in [0, 10000] 1/m
    clearance_weight: 100.0
    # nearest reachability samples considered per hypothesis; an integer in [1, 1000]
    clearance_candidates: 4
    # metres of pad error that weigh like one unit of normal error; a number in [0, 1] m
    normal_weight: 0.02
    # realisation descent evaluations per variable; an integer in [1, 1000]
    descent_iterations: 20
    # flexion each finger opens by before closing; a number in [0, 2.44] rad
    preshape_opening: 0.25
    # joint increment when closing; a number in (0, 0.5] rad
    close_step: 0.05
    # largest reachability residual accepted; a number in (0, 100]
    max_residual: 1.0
    # how far inside the surface the descent aims the pads; a number in [0, 0.05] m
    squeeze: 0.005
    # the squeeze at most this share of the thickness behind the contact; a number in [0, 1]
    squeeze_share: 0.25
    # radius of the line along which that thickness is measured; a number in (0, 0.05] m
    thickness_width: 0.002
    # flexion kept free below the joint limit in the descent; a number in [0, 1] rad
    closing_reserve: 0.3
    # reachability samples tried when aligning the hand; an integer in [1, 1000]
    candidate_samples: 16
    # Q the realised contacts must exceed; a number in [0, 1]
    min_quality: 0.001
    # Q a grasp with a contact on inferred surface is preferred to exceed; a number in [0, 1]
    inferred_min_quality: 0.02
    # distance palm, knuckles and proximal links must keep from the object; a number in [0, 0.05] m
    body_clearance: 0.001
    # hand starts taken through descent, closing and checks per hypothesis; an integer in [1, 100]
    attempts: 2
    # how far realised contacts may move and the grasp stay force closure; a number in [0, 0.05] m
    perturbation_radius: 0.003
    # perturbed contact sets checked (0: no check); an integer in [0, 1000]
    perturbation_samples: 16
    # closings re-aimed by the realised contact error after a failed one; an integer in [0, 20]
    corrections: 4
    # edges check: nearest a distal link or a contact may come to an edge (0: off); a number in [0, 0.05] m
    edge_margin: 0.002
    # edges check: normal angle from the contact's that makes an edge; a number in [0, 180] deg
    edge_angle_deg: 75.0
    # how far the descent may move the spread from its start sample's; a number in [0, 3.15] rad
    spread_window: 0.5
    # how far the palm may withdraw along its approach to clear the object; a number in [0, 0.1] m
    back_off: 0.02
    # step of the palm's withdrawal when it touches the object (back_off); a number in (0, 0.1] m
    back_off_step: 0.002
    # most object weights the closing torques may leave unbalanced; a number in [0, 1000]
    max_unbalanced: 100.0
    # share of mu the friction cones get against the weight-sized loads; a number in (0, 1]
    disturbance_friction: 1.0
    # times its stall torque a joint holds against a load; a number in (0, 100]
    disturbance_torque_factor: 2.0
    # the loads of the resistance check, in object weights; a number in (0, 100]
    disturbance_load: 1.0
    # share of a load that may stay unresisted; a number in [0, 1]
    disturbance_tolerance: 0.01
    # the object's mass for the load checks (0: its hull at 400 kg/m^3); a number in [0, 100] kg
    object_mass: 0.0
    # samples of the reachability manifold; an integer in [10, 1e+07] (read-only)
    reachability_samples: 20000
    # tip contacts: normal turned from the pad's towards the finger (0: off); a number in [0, 90] deg (read-only)
    tip_angle_deg: 45.0
    # tip contacts: distance ahead of the pad centre along the finger; a number in [0, 0.05] m (read-only)
    tip_reach: 0.003
    # restarts of Algorithm 1 before giving up; an integer in [1, 10000]
    max_rounds: 20
    # rounds searched on for a grasp within the inferred-surface margin once one under it is found; an integer in [0, 10000]
    margin_rounds: 3
    # seconds of restarts before giving up; a number in (0, 3600] s
    time_budget: 10.0
    # k best distinct grasps published on grasp/candidates; an integer in [1, 100]
    grasp_count: 1
    # the hand trajectory closes every flexion joint this far past the grasp; a number in [0, 0.5] rad
    trajectory_squeeze: 0.1
    # the palm path lifts the object this far along up; a number in [0, 1] m
    lift_distance: 0.1
    # plan every new cloud as it arrives (latest wins)
    auto_plan: true
    # seconds a plan may take before it stops with a timeout; a number in (0, 3600] s
    plan_timeout: 20.0
    # clouds with more points (height x width) are rejected unread; an integer in [1, 5e+07]
    max_points: 2000000
    # clouds older (or further in the future) than this by header stamp and the node's clock are refused, STALE_CLOUD naming their age; 0: off; a number in [0, 1e+06] s
    max_cloud_age: 5.0
    # seed of the planner's random generator, with the cloud's digest; -1: fresh entropy per plan; an integer in [-1, 2.14748e+09]
    seed: -1
    # frame the grasps are published and answered in (empty: the cloud's own), at the cloud's stamp from /tf; a frame id (no leading '/'), or '' for none
    target_frame: ''
    # the camera's frame: its origin, from /tf at the cloud's stamp, is the viewpoint of clouds in a frame that is not optical; a frame id (no leading '/'), or '' for none
    sensor_frame: ''
    # a frame whose +z is up (e.g. base_link), from /tf at the cloud's stamp: a cloud without a table is planned on a support under the object along it (empty: up estimated for a view in its camera's optical frame); a frame id (no leading '/'), or '' for none
    up_frame: ''
    # the camera's position in the cloud's frame, when neither an optical frame nor sensor_frame gives it; three finite numbers (x, y, z), or NaN for none, m
    viewpoint: [.nan, .nan, .nan]
    # seconds a plan waits for /tf to reach a cloud's stamp; a number in [0, 10] s
    transform_timeout: 0.5
    # how far a grasp's pregrasp_pose stands back from its palm pose, along the approach; a number in [0, 0.5] m
    pregrasp_distance: 0.1
    # how many of the newest clouds are merged into the one planned on; 1: no fusion; an integer in [1, 16]
    fuse_clouds: 1
    # frame of approach_direction, from /tf at the cloud's stamp (empty: the cloud's own); a frame id (no leading '/'), or '' for none
    approach_frame: ''
    # default approach cone: the direction the palm moves in towards the object, in approach_frame, for requests (and automatic plans) that give none; NaN: any approach; three finite numbers (x, y, z), or NaN for none
    approach_direction: [.nan, .nan, .nan]
    # half angle of the default approach cone about approach_direction; a number in (0, 180] degrees
    approach_half_angle: 90.0
    # frame of the default palm box, from /tf at the cloud's stamp (empty: the cloud's own); a frame id (no leading '/'), or '' for none
    palm_box_frame: ''
    # lower corner of the default box (axis-aligned in palm_box_frame) the palm's origin must stay in, for requests that give none; NaN: no box; three finite numbers (x, y, z), or NaN for none, m
    palm_box_min: [.nan, .nan, .nan]
    # upper corner of the default palm box; NaN: no box; three finite numbers (x, y, z), or NaN for none, m
    palm_box_max: [.nan, .nan, .nan]
    # an automatic plan first re-validates the current grasp on the new cloud (same object in the same place, contacts on its surface, force closure, no points inside the hand) and plans anew only when that fails
    track_grasps: true
    # publish each plan's grasps as moveit_msgs/msg/Grasp on grasp/moveit (offered only where moveit_msgs is importable)
    publish_moveit_grasps: true
