# An arena for the simulator: the paper's geometry (640×480 camera 3 m up, 55/20 mm markers).
# Every field is optional; see navlab/config.py. `sim:` takes any SimParams field,
# `render:` any RenderOptions field.
name: sim arena
marker: {outer_m: 0.055, inner_m: 0.020}
drones:
  - start_m: [0.0, 0.0, 0.0]
  - start_m: [0.6, 0.0, 0.0]
    heading_deg: 0
  - start_m: [-0.6, 0.0, 0.0]
cameras:
  - width: 640
    height: 480
    fps: 120
    height_m: 3.0
    hfov_deg: 95
    distortion: plumb_bob
    coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]
robot:
  path: {rectangle_m: [2.0, 1.4], corner_radius_m: 0.4}
  speed_m_s: 0.1
  deck_height_m: 0.12
hoops:
  - {centre_m: [1.0, -0.8, 1.0], yaw_deg: 30, tag: {id: 3}}   # its tag on the floor before it
obstacles:
  - {centre_m: [-1.0, 0.8], radius_m: 0.05, height_m: 1.2}
reference_markers:
  - {position_m: [-1.2, -0.9]}
  - {position_m: [1.2, -0.9]}
  - {position_m: [1.2, 0.9]}
  - {position_m: [-1.2, 0.9]}
sim:
  sensors:
    acc_level_sigma_rad: 0.01745   # 1° level error: drifts without external control
  link:
    latency_s: 0.04
    jitter_s: 0.01
    drop_probability: 0.01
render:
  noise_sigma_dn: 2.0
  exposure_s: 0.008
