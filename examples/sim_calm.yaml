# The simulator flight arena in still air (no turbulence): for relay experiments and
# comparisons that turbulence would blur. Otherwise as examples/sim.yaml.
marker: {outer_m: 0.055, inner_m: 0.020}
drones:
  - start_m: [0.0, 0.0, 0.0]
cameras:
  - {width: 640, height: 480, fps: 120, height_m: 3.0, hfov_deg: 95, distortion: plumb_bob, coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]}
sim:
  drone: {turbulence_sigma_m_s2: 0.0, turbulence_z_sigma_m_s2: 0.0}
