# The per-frame loop on the shared real Kinect clouds (the 27 organized 640x480 mOSD scenes
# of ../shared/data/mosd, beside the checkout: run from the checkout's top folder), replayed
# by the pcd source as fast as the loop takes them, round and round, no arm:
#   sqgrasp latency --config config/replay-real.yaml --frames 270
# Keys not written here keep the defaults of config/sqgrasp.yaml.

capture:
  source: pcd
  pcd:
    folder: ../shared/data/mosd
    rate_hz: 0
    repeat: true

loop:
  arm: none
  deadline_ms: 33.3
