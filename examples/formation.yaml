# Ten identical drones for the formation missions of examples/missions/formation_*.yaml.
# `navlab fly examples/formation.yaml --sim` flies its default mission (grid) with ten
# virtual Plutos over TCP in real time; --mission picks another pattern. The camera runs
# at 30 fps here: ten drones, their virtual firmware, the renderer and the loop share one
# Python process, and on a 2-core laptop 60 fps drops 2-11 % of the frames and 120 fps
# half of them (README). On hardware the simulator's share is gone: try the camera's rate.
# On hardware, put each drone's address (station mode: `navlab drone wifi`, README) in its entry.
name: formation
marker: {outer_m: 0.090, inner_m: 0.035}   # identical plain WhyCon markers (55 mm ones are
# 6 px at the image's edges from 3 m: the detector's limit)
identity: gated      # or nearest: the paper's nearest previous position (a baseline)
mission: missions/formation_grid.yaml
drones:
  - {name: pluto0, start_m: [-0.78, -0.48, 0.0]}   # address: 192.168.1.101 on hardware
  - {name: pluto1, start_m: [-0.18, -0.48, 0.0]}   # address: 192.168.1.102 on hardware
  - {name: pluto2, start_m: [0.42, -0.48, 0.0]}   # address: 192.168.1.103 on hardware
  - {name: pluto3, start_m: [1.02, -0.48, 0.0]}   # address: 192.168.1.104 on hardware
  - {name: pluto4, start_m: [-0.78, 0.12, 0.0]}   # address: 192.168.1.105 on hardware
  - {name: pluto5, start_m: [-0.18, 0.12, 0.0]}   # address: 192.168.1.106 on hardware
  - {name: pluto6, start_m: [0.42, 0.12, 0.0]}   # address: 192.168.1.107 on hardware
  - {name: pluto7, start_m: [1.02, 0.12, 0.0]}   # address: 192.168.1.108 on hardware
  - {name: pluto8, start_m: [-0.78, 0.72, 0.0]}   # address: 192.168.1.109 on hardware
  - {name: pluto9, start_m: [-0.18, 0.72, 0.0]}   # address: 192.168.1.110 on hardware
cameras:
  - {width: 640, height: 480, fps: 30, height_m: 3.0, hfov_deg: 95,
     distortion: plumb_bob, coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]}
sim:
  link: {latency_s: 0.04, jitter_s: 0.01, drop_probability: 0.01}
render: {noise_sigma_dn: 2.0, exposure_s: 0.008}
safety:
  lost_land_s: 2.5          # a track lost this long lands its drone; the others fly on
  separation_guard_m: 0.2   # two drones closer than this are sent apart
