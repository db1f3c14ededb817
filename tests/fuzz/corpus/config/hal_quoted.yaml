hal:
  transport: udp
  interface: "can0"
  joints:
    count: 2
    node_ids: [1, 2]
  gripper:
    node_id: 0
