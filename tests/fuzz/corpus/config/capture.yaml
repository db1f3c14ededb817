capture:
  source: pcd
  pcd:
    files: a.pcd, b.pcd
    rate_hz: 30
scene:
  kinds: box,mug
  objects: 4
