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
  clearance: 0.010              # opening = contact width + this (at most max_opening), m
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
  palm_clearance: 0.005         # palm stays this far from the object's first surface, m
  table_clearance: 0.003        # gripper stays this far above the support plane, m
  collision_margin: 0.004       # gripper boxes grown by this against neighbours, m
  target_margin: 0.001          # ... and against the target on the way in, m
  sample_spacing: 0.004         # surface samples for the collision checks, m
  max_samples_per_object: 3000  # the spacing grows for large objects to stay within this
  max_contact_normal_deg: 20    # contact normals within this of the closing line
  clearance_reference: 0.03     # clearance to neighbours at which its score term saturates, m
  weights:                      # score = weighted mean of four terms in [0, 1]
    centre: 1.0                 # grasp centre near the object centre
    curvature: 1.0              # low curvature at the contacts (paper's k)
    clearance: 1.0              # clearance to neighbours
    vertical: 1.0               # approach near -up
  max_grasps: 5                 # grasps reported per object, best first (at most 8)

hal:
  # The arm and gripper hardware: CANopen CiA 402 drives on a CAN transport. Defaults
  # describe a UR5e-class 6-axis arm with a Robotiq 2F-85-class gripper. config/sim.yaml
  # runs the same against the drive simulator.
  transport: udp             # socketcan (a real bus) | udp (loopback, to the simulator) | inproc
  interface: can0            # SocketCAN interface (transport: socketcan); also the log's name
  udp_port: 0                # local UDP port of the loopback bus; 0 = ephemeral
  udp_peer_port: 0           # the other end's UDP port; 0 = learn it from the first frame
  master_node_id: 127        # node id of sqgrasp's own heartbeat (0x700 + id)
  sync_period_us: 4000       # SYNC period: one CSP target per joint per period, microseconds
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
