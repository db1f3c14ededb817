# The perception service alone on the synthetic Kinect: `sqgrasp run --config
# config/sim-perception.yaml` and `sqgrasp latency --config config/sim-perception.yaml
# --frames N` need no camera, no arm and no set-up. Scenes seed 1 .. 8 of 5 objects each are
# rendered into a ring at start and replayed at the Kinect's 30 Hz. Keys not written here
# keep the defaults of config/sqgrasp.yaml.

capture:
  source: synthetic
  synthetic:
    seed: 1
    frames: 8
    objects: 5
    rate_hz: 30
    repeat: true

loop:
  arm: none
  deadline_ms: 33.3
