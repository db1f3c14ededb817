# sqgrasp against the drive simulator: `sqgrasp hal --config config/sim.yaml selftest`
# starts sqgrasp-drive-sim (built next to sqgrasp) and talks to it over loopback UDP with
# ephemeral ports, so it needs no CAN hardware, no set-up and no free fixed port. Keys not
# written here keep the defaults of config/sqgrasp.yaml.

hal:
  transport: udp
  udp_port: 0                # ephemeral; the simulator is told the port when it starts
  start_simulator: true
  frame_log: ""              # e.g. /tmp/sqgrasp-sim.log for a candump log of the session
  boot_timeout_ms: 5000      # room for the simulator process to start on a busy machine
  heartbeat_consumer_ms: 1000  # two processes on a shared machine: allow scheduling hiccups
  state_timeout_ms: 3000
  # The drives' following-error window (0x6065). The simulator process runs on the wall
  # clock: descheduled for 50 ms on a loaded machine while a joint moves at 1.5 rad/s, it
  # lags its target by 0.075 rad when it runs again. Real drives keep the default 0.05.
  following_tolerance: 0.3
  selftest:
    # Two processes sharing a loaded 2-core machine miss about a quarter of the 4 ms SYNC
    # periods (measured with eight builds running); the stop line still reports the share.
    # Real drives keep the default 0.05.
    max_missed_sync_share: 0.75

arm:
  # Clouds with an unknown camera pose: the base stands on the detected table.
  base_on_plane: true

# `sqgrasp run --config config/sim.yaml`: the synthetic Kinect, and the arm picking
# whenever it is idle: the CANopen master against the drive simulator on an in-process bus
# (its gripper closes on the frame's perceived superquadrics); `arm: mock` does the same
# with the mock HAL.
capture:
  source: synthetic

loop:
  arm: sim
  while_moving: pause
