# A real arena: one Pluto X in Wi-Fi station mode, one USB camera looking down.
# `navlab fly examples/hardware.yaml --mission examples/missions/hover.yaml`
# Calibrate first (see README): intrinsics → camera.yaml, extrinsics → extrinsics.yaml.
name: lab arena
marker: {outer_m: 0.055, inner_m: 0.020}
drones:
  - start_m: [0.0, 0.0, 0.0]     # where it sits before take-off (identity comes from this)
    heading_deg: 0               # point its nose along world +x before arming
    address: 192.168.1.50:23     # the drone's address on your Wi-Fi (station mode)
cameras:
  - source: /dev/video0          # or 0, or a video file to replay
    width: 640
    height: 480
    fps: 120
    mjpg: true
    calibration: camera.yaml     # `navlab calibrate intrinsics ... -o camera.yaml`
    extrinsics: extrinsics.yaml  # `navlab calibrate extrinsics ... -o extrinsics.yaml`
safety:
  bounds_min_m: [-1.5, -1.2, -0.2]
  bounds_max_m: [1.5, 1.2, 2.0]
  lost_land_s: 2.5
