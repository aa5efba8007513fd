# The paper's three drones: rotation (default), square and circle traversals
# (examples/missions/formation_{rotation,square}.yaml; circle with one drone: sim.yaml).
name: formation (paper)
marker: {outer_m: 0.055, inner_m: 0.020}   # identical plain WhyCon markers
identity: gated      # or nearest: the paper's nearest previous position (a baseline)
mission: missions/formation_rotation.yaml
drones:
  - {name: pluto0, start_m: [-0.20, -0.20, 0.0]}   # address: 192.168.1.101 on hardware
  - {name: pluto1, start_m: [0.40, -0.20, 0.0]}   # address: 192.168.1.102 on hardware
  - {name: pluto2, start_m: [-0.20, 0.40, 0.0]}   # address: 192.168.1.103 on hardware
cameras:
  - {width: 640, height: 480, fps: 120, height_m: 3.0, hfov_deg: 95,
     distortion: plumb_bob, coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]}
sim:
  link: {latency_s: 0.04, jitter_s: 0.01, drop_probability: 0.01}
render: {noise_sigma_dn: 2.0, exposure_s: 0.008}
safety:
  lost_land_s: 2.5          # a track lost this long lands its drone; the others fly on
  separation_guard_m: 0.2   # two drones closer than this are sent apart
