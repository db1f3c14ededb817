# sqgrasp configuration: the defaults, documented key by key.
#
# Every key is optional; an absent key keeps the default written here. Units are SI
# (metres, radians, seconds) unless the key's name says otherwise (_deg, _ms, _mm).
# Loaded once at start and validated: an unknown key, a wrong type, NaN or a value out
# of range stops the program with one line naming the file, the line and the key.

camera:
  # Depth camera intrinsics in pixels (Kinect v1 depth camera, N. Burrus' calibration).
  fx: 594.214
  fy: 591.041
  cx: 339.308
  cy: 242.739
  width: 640            # image width in pixels
  height: 480           # image height in pixels
  # Optional camera pose in a world frame with z up (X_WC: p_W = R p_C + t). With it,
  # "up" is world z and outputs are in the world frame; without it, "up" is the
  # support-plane normal and outputs are in the camera frame. Example:
  # extrinsics:
  #   translation: [0.0, -0.6, 0.9]          # camera centre in the world, metres
  #   rotation: [[1, 0, 0], [0, -0.5, 0.866], [0, -0.866, -0.5]]  # rows of R_WC

capacities:
  # Storage is sized once from these at start; the per-frame path never grows it.
  frame_width: 640              # largest frame width the pipeline accepts, pixels
  frame_height: 480             # largest frame height, pixels
  max_objects: 32               # objects kept per frame (the rest are dropped, reported)
  max_points_per_object: 40000  # points per object after mirroring (visible + mirrored)
  max_grasp_candidates: 128     # grasp candidates per object before ranking
  memory_budget_mb: 4096        # capacities needing more memory than this are refused at start

# ---- perception (plane, normals, segment, workspace, outliers, pose, mirror) ----

plane:
  # Support-plane RANSAC on a deterministic subsample, refined by least squares.
  distance_threshold: 0.01    # inlier band half-width, metres
  max_hypotheses: 300         # RANSAC hypotheses per candidate plane (adaptive, at most this)
  sample_size: 4000           # points in the deterministic subsample
  max_planes: 4               # candidate planes extracted one after another
  min_inliers: 2000           # inliers over the whole cloud for a support plane
  refine_stride: 2            # the full-cloud refine takes every 2nd block of 256 points (1: all)
  max_tilt_deg: 40.0          # largest angle between the plane normal and "up"
  # "Up" in the camera frame when camera.extrinsics is absent (then world z is used):
  # the table normal seen from 60 degrees of elevation; any elevation 20-100 passes.
  prior_normal: [0.0, -0.5, -0.8660254037844386]
  above_band: 0.3             # points up to this far above a candidate count as objects on it, m
  seed: 1                     # RANSAC PRNG seed (same seed, same input: same plane)

normals:
  smoothing_radius: 3         # box half-size of the integral-image smoothing, pixels
  tangent_offset: 3           # pixels between the points whose difference is a tangent
  max_depth_step: 0.02        # a per-pixel depth step above this * z is a depth edge

segment:
  # Region growing over the organized grid with LCCP-style convexity.
  max_depth_step: 0.015       # neighbours join only if |dz| <= this * z
  max_normal_angle_deg: 45.0  # non-convex neighbours whose normals differ more are cut
  concavity_tolerance_deg: 15.0  # concave connections bending more than this are cut
  convexity_offset_px: 4      # normals compared this many pixels beyond each side of an edge
  min_region_pixels: 200      # smaller regions merge into a neighbour or are dropped
  max_region_pixels: 150000   # larger regions are dropped (walls, clutter)
  merge_part_fraction: 0.1    # a region this small relative to a neighbour may join it as a part
  merge_min_border_px: 4      # ... when they share at least this much border, pixels
  merge_passes: 3             # rounds of merging (parts of parts)
  merge_gap_px: 3             # pixels this far apart along a row/column count as a border...
  merge_gap: 0.015            # ... when their points are this close, metres
  fragment_base_height: 0.04  # a floating part beside an object, lowest point above this: dropped
  contained_share: 0.8        # a part this much inside a larger object's footprint (no higher) joins it
  touching_share: 0.5         # ... or this much inside while touching it (merge_min_border_px)
  min_low_part_pixels: 20     # base-band regions this large may join as contained parts (mug floors)
  thin_part_width: 0.015      # a part narrower than this (metres) joins the object it touches; 0 = off
  thin_min_border_px: 2       # ... touching it along at least this many pixels
  round_min_arc_deg: 200.0    # a part joins when both footprints make one circle (it inside) over
  round_min_on_fraction: 0.6  # ... this arc and this share of the perimeter; arc 0 = off
  low_part_margin: 0.005      # base-band pixels farther outside the object's footprint are dropped, m
  stacked_apart: true         # the part rules above never join an object to one it rests on...
  stacked_min_height: 0.03    # ... whose top is this much (metres) below its own...
  stacked_colour: 0.03        # ... when their mean chromaticities differ by more than this
  stacked_quantile: 0.05      # heights compared: this share of each one's points above / below (0: extremes)
  occluder_join: true         # pieces of one surface split by an occluder in front join
  colour_edge: 0.06           # clouds with colour: a chromaticity step above this cuts...
  colour_weak_step: 0.004     # ... where a depth step above this * z (beyond the slope)...
  colour_weak_bend_deg: 10.0  # ... or a valley bending more than this agrees; colour_edge 0 = off

regions:
  # After segmentation: an object holding one object standing on or beside another splits.
  enabled: true
  min_step: 0.02              # two up-facing tops at least this far apart in height, metres
  top_angle_deg: 15.0         # normals within this of the support normal face up
  min_top_pixels: 60          # each top at least this many up-facing pixels
  min_top_width: 0.008        # the lower top's footprint at least this wide (no handle), metres
  outside_share: 0.5          # share of the lower top beside the upper's footprint (a mug's floor is inside)
  margin: 0.006               # band around the upper object's footprint edge, metres
  min_object_pixels: 200      # each side of a split at least this many pixels
  max_splits: 2               # splits per segmented object
  # An object resting on another cuts the lower one's visible part into pieces around it:
  # the pieces touching it whose tops lie at its bottom's height become one object.
  join: true
  join_tolerance: 0.015       # the pieces' tops and the resting object's bottom agree, metres
  join_cover: 0.5             # share of the resting object's footprint over the pieces' hull
  join_colour: 0.03           # the pieces' mean chromaticities at most this apart (0: depth alone)

workspace:
  # Where objects may be; points elsewhere are never segmented.
  min_height: 0.012           # above the support plane, metres (below: the plane's noise)
  base_height: 0.004          # from here to min_height points only join objects grown from above
  max_height: 0.5             # above the support plane, metres
  min_range: 0.2              # distance from the camera, metres
  max_range: 2.0              # metres
  require_footprint: true     # only points over the support's inlier hull...
  footprint_margin: 0.03      # ... grown by this margin, metres
  # Where the arm can act, in the world frame of camera.extrinsics (the camera frame when
  # there are none). Objects whose centre lies outside get no grasp (reason out_of_reach);
  # points more than `margin` beyond it are cropped before segmentation. Off by default.
  reach:
    # box_min: [-0.6, -0.6, -0.1]   # an axis-aligned box, metres (give both or neither)
    # box_max: [0.6, 0.6, 0.8]
    radius: 0.0               # metres from the arm's base (arm.base; needs camera.extrinsics), 0 = off
    margin: 0.1               # metres

outliers:
  enabled: true
  voxel_size: 0.01            # neighbourhood cell, metres
  min_neighbors: 6            # points in the 27 cells around a point below this: a stray
  keep_fraction: 0.2          # detached clumps smaller than this share of the largest go
  max_voxels: 16384           # voxel hash capacity per object
  max_points: 8192            # points per object looked at and kept (an even subset of a larger one; 0: all up to capacity / 2)

pose:
  centre: footprint           # footprint (at half height: circle fitted to the hull's near half
                              # when the footprint is round, else min-area rectangle) | paper (mean)
  hull_bins: 128              # slabs of the hull's extreme-point prefilter
  min_points: 10              # fewer visible points: no pose

mirror:
  method: point               # point (m = 2c - p, the paper) | half_turn (about the vertical) | none

fit:
  # The superquadric fit (hand-written Levenberg-Marquardt, include/sqgrasp/fit.hpp).
  mode: shape_yaw             # shape (5: pose fixed, the paper) | shape_yaw (9: + position, yaw) | full (11)
  residual: authors           # authors (their code's form, measured best) | radial (|p|(1 - F^(-e1/2)), metres) | solina
  loss: none                  # none | huber | cauchy (robust loss against outliers)
  loss_scale: 0.004           # where the robust loss turns, metres (radial, authors); solina: its own units
  init: extents               # a_i from: extents (half the cloud's extent) | covariance (the paper's)
  point_budget: 400           # points per fit after mirroring (deterministic even subsample)
  # The fit's work per frame, min(point_budget, max_points_per_object) x iterations per object
  # x capacities.max_objects, must stay within 20,000,000 point-iterations (refused at start).
  max_iterations: 40          # LM iterations per start
  exponent_starts: 1          # (e1, e2) starts: 1 (1,1), 2 + (0.3,0.3), 3 + (0.3,1), 4 + (1,0.3)
  axis_permutations: 1        # 1: S = O; 2, 3: also start with S's z along O's x, y
  start_iterations: 8         # with several starts: iterations each; the best continues
  switching: false            # EMS-style equivalent candidates from the best fit
  switch_iterations: 15       # iteration cap of each switched candidate
  diamond_check: true         # without switching: a diamond-like fit (e2 > 1.3, similar horizontal
                              # axes) is also tried as the square turned 45 deg; the lower cost stands
  orientation_hypotheses: true # a poorly explained fit also tries lying/turned starts (the winner
                              # must not grow where the camera saw past the object)
  hypothesis_misfit: 0.12     # ... above this rms radial residual x mean axis: on the seen points
  hypothesis_completed_misfit: 0.06 # ... tried above this x mean axis (winner on seen points: below)
  hypothesis_noise_floor: 0.003 # ... and above this rms radial residual, metres (sensor noise)
  hypothesis_iterations: 15   # iteration cap of each hypothesis on the coarse subsample
  step_tolerance: 1.0e-5      # stop when the step is this small relative to the parameters
  cost_tolerance: 1.0e-5      # stop when the cost decreases by less than this fraction
  gradient_tolerance: 1.0e-12 # stop when the largest gradient entry is this small
  initial_damping: 0.001      # LM lambda at the start, relative to diag(J^T J)
  min_axis: 0.002             # semi-axis bounds, metres
  max_axis: 2.0
  max_centre_shift: 1.0       # a start whose centre moves more than this x its largest axis is discarded
  support_weight: 1.0         # the object rests on the support plane: weight in point counts (0 = off)
  refine_visible: true        # refine on the seen points alone (modes shape_yaw, full)
  refine_max_shift: 2.0       # ... kept if the centre moves <= this x the smaller horizontal axis
  refine_max_axis_change: 1.0 # ... and no axis changes by more than this fraction
  refine_iterations: 15       # iteration cap of the refinement
  refine_mirrored_weight: 0.0 # weight of the mirrored points in it (0: the seen points alone)
  refine_coverage: true       # ... not kept if more of its camera-facing surface lies where no
  refine_coverage_margin: 0.1 # point was seen than the completed fit's (by this share): free space
  refine_round: true          # a round cross-section (upright, a1 ~ a2, e2 ~ 1) is refined as one
                              # (a2 = a1, e2 = 1, no yaw) before a free refinement is tried
  round_axis_ratio: 0.85      # ... round: smaller horizontal axis >= this x the larger
  round_max_e2_deviation: 0.2 # ... and |e2 - 1| <= this
  round_max_axis_change: 0.5  # refine_max_axis_change of the round refinement
  work_budget: 100000         # point residuals per fit over all its solves; once spent, every
                              # solve stops at its next iteration (bounds a fit's work)
  hold_at_bounds: false       # a parameter at its bound whose descent points out of the box is
                              # held for the step (fewer iterations; moves the fits)

gripper:
  # A two-finger parallel-jaw gripper; defaults: a Robotiq 2F-85 class gripper. Gripper
  # frame: z = approach, x = closing (finger 0 to finger 1); the palm sits behind the
  # fingers; the wrist and arm behind the palm are not modelled.
  max_opening: 0.085            # w: largest distance between the finger pads, m
  finger_depth: 0.040           # h: pad length from fingertip towards the palm, m
  finger_width: 0.022           # finger extent across the closing line, m
  finger_thickness: 0.010       # finger extent along the closing line, m
  palm_length: 0.130            # palm extent along the closing line (>= w + 2 thickness), m
  palm_width: 0.060             # palm extent across the closing line, m
  palm_height: 0.080            # palm extent along the approach, behind the fingers, m
  clearance: 0.020              # opening = contact width + this (at most max_opening), m
  pregrasp_distance: 0.100      # pregrasp = position - this * approach, m
  max_approach_angle_deg: 90    # alpha: largest angle between approach and -up (never from below)

grasp:
  # Grasp synthesis (the paper's Algorithm 1 and Table I) plus collision checks in clutter.
  reach_rule: surface           # surface: contacts within the finger depth of the first
                                # surface met along the approach (moved towards the gripper
                                # for tall objects); paper: extent along the approach <= h
  tilt_step_deg: 15             # approaches tilted about the closing line in these steps...
  max_tilt_deg: 30              # ...up to this angle either way
  circle_step_deg: 45           # closing directions on a round cross-section (e = 1, a1 = a2)
  exponent_tolerance: 0.05      # |e - 1| below this counts as e = 1 (Table I)
  axis_equal_tolerance: 0.05    # relative semi-axis difference below this counts as a1 = a2
  longer_axis: true             # also try the longer in-plane axis (beyond the paper)
  fingertip_margin: 0.005       # least distance from the contacts to the fingertips, m
  palm_clearance: 0.010         # palm stays this far from the object's first surface, m
  table_clearance: 0.003        # gripper stays this far above the support plane, m
  collision_margin: 0.004       # gripper boxes grown by this against neighbours, m
  target_margin: 0.001          # ... and against the target on the way in, m
  sample_spacing: 0.004         # surface samples for the collision checks, m
  max_samples_per_object: 3000  # the spacing grows for large objects to stay within this
  max_contact_normal_deg: 20    # contact normals within this of the closing line
  clearance_reference: 0.03     # clearance to neighbours at which its score term saturates, m
  weights:                      # score = weighted mean of five terms in [0, 1]
    centre: 1.0                 # grasp centre near the object centre
    curvature: 1.0              # low curvature at the contacts (paper's k)
    clearance: 1.0              # clearance to neighbours
    vertical: 1.0               # approach near -up
    view: 1.0                   # closing across the camera's line of sight (measured width)
  max_grasps: 5                 # grasps reported per object, best first (at most 8)
  max_cloud_points: 800         # measured points per object joining the collision checks
  min_points_between: 10        # target points required between the pads (0: no check)
  min_normal_points: 8          # seen points needed to check the surface under a pad against
                                # max_contact_normal_deg (0: no check)
  max_fit_rms: 0.008            # the frame's best grasp prefers objects fitted this well
                                # (rms residual, m); the others only when none has a grasp

hal:
  # The arm and gripper hardware: CANopen CiA 402 drives on a CAN transport. Defaults
  # describe a UR5e-class 6-axis arm with a Robotiq 2F-85-class gripper. config/sim.yaml
  # runs the same against the drive simulator.
  transport: udp             # socketcan (a real bus) | udp (loopback, to the simulator) | inproc
  interface: can0            # SocketCAN interface (transport: socketcan); also the log's name
  udp_port: 0                # local UDP port of the loopback bus; 0 = ephemeral
  udp_peer_port: 0           # the other end's UDP port; 0 = learn it from the first frame
  master_node_id: 127        # node id of sqgrasp's own heartbeat (0x700 + id)
  sync_period_us: 4000       # SYNC period: one CSP target per joint per period, microseconds (100 us steps)
  min_sync_period_us: 1000   # a shorter sync_period_us is refused at start; `hal selftest` measures what is kept
  heartbeat_producer_ms: 100 # sqgrasp's heartbeat period, and each node's (0x1017)
  heartbeat_consumer_ms: 400 # silence that counts as a lost node, both ways (0x1016)
  sdo_timeout_ms: 200        # per SDO request/response exchange
  boot_timeout_ms: 3000      # boot-up after NMT reset communication, operational after start
  state_timeout_ms: 1500     # CiA 402 transitions: enable, disable, quick stop, fault reset
  following_tolerance: 0.05  # radians between reference and actual before a drive faults (0x6065)
  frame_log: ""              # candump log file of every frame ("(time) iface ID#DATA"); "" = off
  start_simulator: false     # sqgrasp starts sqgrasp-drive-sim itself (transport udp or inproc)
  simulator_path: ""         # the simulator program; "" = next to the sqgrasp binary
  pdo:
    command_rpdo: 1          # RPDO (1-4): controlword, target position (gripper: + max torque)
    feedback_tpdo: 1         # TPDO (1-4): statusword, position actual
    velocity_torque_tpdo: 2  # TPDO (1-4): velocity actual, torque actual; 0 = not mapped
    transmission_type: 1     # 1-240: PDOs act and transmit on every n-th SYNC
  joints:
    count: 6
    node_ids: [1, 2, 3, 4, 5, 6]
    # Encoder counts per radian at the joint: 2^20 per revolution.
    counts_per_rad: [166886.05, 166886.05, 166886.05, 166886.05, 166886.05, 166886.05]
    # Software position limits, radians (also written to each drive's 0x607D).
    position_min: [-6.283185, -6.283185, -3.141593, -6.283185, -6.283185, -6.283185]
    position_max: [6.283185, 6.283185, 3.141593, 6.283185, 6.283185, 6.283185]
    max_velocity: [3.14, 3.14, 3.14, 3.14, 3.14, 3.14]           # radians per second
    max_acceleration: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]       # radians per second squared
  gripper:
    node_id: 7               # 0 = no gripper
    counts_per_m: 1000000    # position counts per metre of opening
    max_opening: 0.085       # metres, fully open
    rated_force: 235.0       # newtons at 1000 per mille of max torque (0x6072)
    min_force: 20.0          # newtons, the smallest grip force accepted
    max_force: 235.0         # newtons, the largest grip force accepted
    speed: 0.15              # metres per second (profile velocity)
    acceleration: 1.0        # metres per second squared
  selftest:
    # `sqgrasp hal selftest`: each joint moves out by joint_step and back in CSP.
    joint_step: 0.05         # radians
    move_time: 0.6           # seconds for each half of the move
    gripper_open: 0.085      # metres
    gripper_close: 0.010     # metres
    gripper_force: 40.0      # newtons
    position_tolerance: 0.002  # radians allowed between target and actual at the end
    max_missed_sync_share: 0.05  # more SYNC periods missed than this share fails the selftest

arm:
  # The 6-axis arm (include/sqgrasp/robot/arm_model.hpp): standard DH parameters, limits,
  # tool and base. The defaults are UR5e kinematics (Universal Robots' published DH values)
  # on generic CiA 402 drives; they model no real controller. Frames: W the world of
  # camera.extrinsics, B the base (DH frame 0), G the gripper frame of the grasp stage.
  d: [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]   # metres, along z_{k-1}
  a: [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0]        # metres, along x_k
  alpha: [1.5707963267948966, 0.0, 0.0, 1.5707963267948966, -1.5707963267948966, 0.0]  # rad, about x_k
  theta_offset: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]    # radians added to each joint value
  position_min: [-6.283185, -6.283185, -3.141593, -6.283185, -6.283185, -6.283185]  # rad, within hal.joints
  position_max: [6.283185, 6.283185, 3.141593, 6.283185, 6.283185, 6.283185]
  max_velocity: [3.14, 3.14, 3.14, 3.14, 3.14, 3.14]          # rad/s, at most hal.joints'
  max_acceleration: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]      # rad/s^2, at most hal.joints'
  tool: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]   # X_6G: x y z (m) roll pitch yaw (rad) of G in the flange
  # X_WB: where the base stands in W (x y z m, roll pitch yaw rad). Hand-eye calibration
  # gives camera.extrinsics (X_WC); measure the base in the same W, or set W = B by
  # calibrating the camera against the robot's base (then base stays all zeros).
  base: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  base_on_plane: false       # true: ignore `base`; stand the base on the detected support
  base_offset: 0.45          # plane this far (m) beyond the objects' centre, seen from the camera
  safety_box_min: [-0.95, -0.95, -0.05]  # m in B: no commanded TCP position leaves this box
  safety_box_max: [0.95, 0.95, 1.10]
  link_radius: [0.075, 0.065, 0.055, 0.050, 0.050, 0.045]  # m, collision capsules of the links
  solver: ur                 # ur (closed form, 8 branches, needs the UR geometry) | dls (any arm)

motion:
  # Planned moves (include/sqgrasp/robot/motion.hpp), streamed one target per SYNC period.
  joint_speed_scale: 0.5     # fraction of each joint's velocity/acceleration limit for moves
  linear_speed: 0.10         # m/s of the TCP on straight lines (approach, lift, retreat)
  linear_acceleration: 0.5   # m/s^2
  angular_speed: 0.8         # rad/s of the gripper's rotation on a line
  max_joint_step: 0.02       # rad: largest joint change between periods on a line
  collision_margin: 0.01     # m the links keep from the plane and other objects
  check_step: 0.01           # m (TCP) or rad (joints) between collision checks along a move
  max_points: 8192           # periods one trajectory may hold (8192 x 4 ms = 32 s)

pick:
  # The pick-and-place sequence of `sqgrasp pick` (include/sqgrasp/robot/pick.hpp).
  max_attempts: 3            # grasps tried (closed) before giving up
  grip_force: 40.0           # N, within hal.gripper.min_force..max_force
  lift_height: 0.10          # m straight up after closing
  missed_opening: 0.004      # m: closing below this = missed
  width_tolerance: 0.010     # m: opening beyond the grasp width + this = not held
  settle_tolerance: 0.002    # rad: a move has ended when every joint is this close
  motion_timeout_margin: 1.0 # s allowed beyond a move's planned duration
  gripper_timeout: 3.0       # s for the gripper to open or close
  hal_timeout: 10.0          # s for the HAL to configure and activate
  home_joints: [3.1416, -1.9, 1.9, -1.571, -1.571, 0.0]   # rad: parked behind the base
  place_joints: [1.5708, -1.9, 1.9, -1.571, -1.571, 0.0]  # rad: where objects are released

scene:
  # The synthetic Kinect of `sqgrasp scene` (include/sqgrasp/scene.hpp); its flags
  # override these. The world frame has z up and the floor at z = 0.
  objects: 5                    # objects resting on the table (clutter: touching, never interpenetrating)
  kinds: all                    # all, or a comma list of sphere, box, cylinder, superellipsoid, cone, mug, banana, screwdriver
  table:
    length: 1.2                 # along world x, m
    width: 0.8                  # along world y, m
    height: 0.75                # top above the floor, m
    thickness: 0.04             # m
  clutter_length: 0.40          # objects' centres are drawn in this rectangle on the table, m
  clutter_width: 0.30
  max_attempts: 400             # pose draws per object before the scene fails
  camera:
    distance: 0.9               # camera centre to the table centre, m
    elevation_deg: 50           # above the table plane; 90 = straight down
    yaw_deg: 0                  # azimuth about world z; 0 = looking along world +y

sensor:
  # The Kinect v1 defects of the synthetic sensor; each can be switched off
  # (`sqgrasp scene --noise off` switches all off).
  disparity: true               # depth through the 11-bit raw disparity (Burrus); needed by the next two
  disparity_noise: true         # Gaussian disparity noise
  # Defaults as measured on the real Kinect frames of ../shared/data (tools/bench/bench_sensor).
  depth_sigma_coefficient: 0.9e-3  # white (per pixel) depth error sigma_z = this * z^2 (noise and rounding), 1/m
  correlated_noise: true        # a spatially correlated depth error on top (block matching, depth pattern)
  correlated_sigma_floor: 0.0014     # its sigma_z = floor + coefficient * z^2, m
  correlated_sigma_coefficient: 0.0009  # 1/m
  correlated_cell_px: 16        # grid of the interpolated noise field, px
  quantize: true                # round to whole raw disparity steps (about 2.5 mm at 0.9 m)
  lateral_noise: true           # jitter the depth ray by a Gaussian of lateral_sigma_px
  lateral_sigma_px: 0.5
  grazing_dropout: true         # no reading at grazing incidence: probability 0 at start, 1 at full
  grazing_start_deg: 82
  grazing_full_deg: 88
  projector_shadow: true        # no reading where the projector cannot see the surface
  projector_baseline: 0.017     # projector position along camera +x, m (fits real shadows)
  camera_occlusion: true        # no reading where a second viewpoint cannot see the surface
  occlusion_baseline: -0.017    # that viewpoint along camera +x, m (IR camera of a registered image)
  min_range: 0.5                # no reading nearer (z) than this, m; 0 = no limit
  max_range: 4.0                # no reading farther than this, m; 0 = no limit

capture:
  # Where frames come from (`sqgrasp capture`, include/sqgrasp/capture/). Every source
  # delivers an organized 640x480 cloud in the camera frame, NaN where there is no depth.
  source: synthetic             # kinect | pcd | synthetic
  kinect:
    # A Kinect v1 through libfreenect (needs the udev rule of libfreenect0.5 and group plugdev).
    device_index: 0             # which Kinect, when serial is empty
    serial: ""                  # camera serial number; empty = open by index
    rgb: false                  # also stream RGB (a depth frame never waits for it)
    set_tilt: false             # move the motor to tilt_deg at start; false = leave it alone
    tilt_deg: 0                 # -30..30
    led: -1                     # -1 = leave alone; 0 off, 1 green, 2 red, 3 yellow, 4 blink green, 6 blink red-yellow
    poll_timeout_ms: 50         # one wait for USB events is at most this
    reconnect_min_ms: 250       # after the device is lost, retry after this, doubling ...
    reconnect_max_ms: 4000      # ... up to this
  pcd:
    # A sequence of PCD files: exactly one of files, folder, glob.
    files: ""                   # comma-separated paths, played in this order
    folder: ""                  # every *.pcd in the folder, sorted by name
    glob: ""                    # e.g. frames/f-*.pcd (* and ? in the file name), sorted by name
    rate_hz: 0                  # 0 = as fast as the caller asks
    repeat: false               # start again after the last file instead of ending
    memory_budget_mb: 512       # files whose total size fits are loaded once at start, else read per frame
  synthetic:
    # The synthetic Kinect: scenes seed, seed+1, ... rendered into a ring at start (the
    # table, clutter area and sensor defects come from the scene and sensor sections).
    seed: 1
    frames: 8                   # scenes in the ring
    objects: 5                  # objects per scene
    kinds: all                  # all, or a comma list as scene.kinds
    distance: [0.8, 1.0]        # camera to table centre, drawn uniformly, m
    elevation_deg: [40, 60]     # above the table plane, drawn uniformly
    noise: true                 # the sensor section's defects; false = exact depth
    rate_hz: 30                 # 0 = as fast as the caller asks
    repeat: true                # go round the ring again; false = end after `frames`

loop:
  # The per-frame loop of `sqgrasp run` and `sqgrasp latency` (include/sqgrasp/runtime/):
  # capture -> pipeline -> decision -> the best grasp to the arm when it is idle.
  deadline_ms: 33.3             # budget from "frame captured" to "decision made"; 0 = off (deterministic)
  while_moving: pause           # pause | perceive: while the arm moves, skip perception or perceive without acting
  arm: none                     # none (perception service) | mock (mock HAL, gripper on the perceived shapes) | sim (CANopen master + in-process drive simulator)
  warmup_frames: 3              # processed before READY, not reported
  capture_timeout_ms: 200       # one wait for a frame is at most this
  no_frame_timeout_ms: 5000     # no frame for this long: the source is lost (exit 4)
  trace_records: 65536          # the per-stage trace ring, records (about 20 per frame)
  status_period_s: 5            # the status line's period without --json
  # Real-time settings, each optional; a refusal (EPERM) is one line naming the setting.
  mlockall: false               # lock every page in memory (needs LimitMEMLOCK / CAP_IPC_LOCK)
  sched_fifo_priority: 0        # 1..99: SCHED_FIFO at this priority (needs LimitRTPRIO); 0 = leave
  cpu: -1                       # pin the process to this CPU; -1 = leave
  prefault_stack_kb: 0          # touch this much stack at start so that it is resident; 0 = leave
  realtime_required: false      # true: a refused setting is fatal (exit 2); false: go on
  # Snapshots (docs/output.md, "The loop"): the frame's overlay picture as a PNG in
  # snapshot_dir, every snapshot_every perceived frames and on SIGUSR1; after the frame's
  # deadline, timed in the trace as the stage `snapshot`. The oldest is deleted beyond
  # snapshot_max_files, so that the folder stays bounded.
  snapshot_every: 0             # frames between snapshots; 0 = only on SIGUSR1
  snapshot_dir: ""              # the folder (must exist); "" = no snapshots, SIGUSR1 ignored
  snapshot_max_files: 100       # at most this many snapshot files are kept

log:
  # Lines on stderr, with sd-daemon priority prefixes (<3> .. <7>) under systemd
  # (JOURNAL_STREAM set), plain otherwise.
  level: info                   # error | warning | notice | info | debug
