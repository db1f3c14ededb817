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
