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

arm:
  # Clouds with an unknown camera pose: the base stands on the detected table.
  base_on_plane: true
