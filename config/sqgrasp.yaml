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
