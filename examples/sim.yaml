# The flight arena for the simulator: the paper's set-up with one drone.
# `navlab fly examples/sim.yaml --sim` flies it in real time over TCP;
# `navlab demo hover --config examples/sim.yaml` flies it in lockstep.
# Every field is optional (defaults in navlab/config.py and the dataclasses it names).
name: sim flight arena
marker: {outer_m: 0.055, inner_m: 0.020}   # printed WhyCon marker on the drone
drones:
  - start_m: [0.0, 0.0, 0.0]
    heading_deg: 0          # the drone's nose along world +x when armed
cameras:
  - width: 640
    height: 480
    fps: 120
    height_m: 3.0
    hfov_deg: 95
    distortion: plumb_bob
    coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]
sim:
  sensors:
    acc_level_sigma_rad: 0.01745   # 1° accelerometer level error: drifts without control
  link:
    latency_s: 0.04
    jitter_s: 0.01
    drop_probability: 0.01
render:
  noise_sigma_dn: 2.0
  exposure_s: 0.008
# control: position PID gains (µs of stick per metre ...); omitted fields keep the shipped
# defaults, e.g.
#   control:
#     x: {kp: 160.0}
safety:
  lost_land_s: 2.5       # marker lost longer than this → land
