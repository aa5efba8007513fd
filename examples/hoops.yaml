# Through the hoops (the paper's second application) in the simulator: the paper's
# camera over three hoops with their ArUco tags on the floor beside them, a tagged pole
# and a low tagged box in the way. `navlab fly examples/hoops.yaml --sim` surveys the tags in the camera (drones on
# the ground), plans RRT* paths through the hoops in the world it located, and flies
# them in real time over TCP; `navlab plan examples/hoops.yaml` plans the declared
# course and draws it; `navlab demo hoops` flies and judges it in lockstep.
# On hardware the same file binds your tags to your hoops: centre_m/yaw_deg are then
# only the declared course; what the camera locates replaces them.
name: through the hoops
marker: {outer_m: 0.055, inner_m: 0.020}
mission: missions/hoops.yaml
drones:
  - start_m: [-1.3, 0.0, 0.0]
cameras:
  - width: 640
    height: 480
    fps: 120
    height_m: 3.0
    hfov_deg: 95
    distortion: plumb_bob
    coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]
aruco_dictionary: 4X4_50
# Each hoop's tag lies on the floor, 0.35 m from the hoop's foot towards the point under
# the camera (seen from above, a raised hoop leans away from that point and so never
# covers its tag); offset_m is the hoop's centre from the tag, in the tag's frame.
hoops:                     # flown in this order (or plan.order)
  - centre_m: [-0.70, -0.55, 1.00]
    yaw_deg: 0             # the way through, from world +x
    inner_radius_m: 0.25
    tube_m: 0.03
    tag: {id: 1, size_m: 0.2, offset_m: [-0.2752, -0.2162, 1.0]}
  - centre_m: [0.85, -0.10, 1.00]
    yaw_deg: 80
    tag: {id: 2, size_m: 0.2, offset_m: [0.0201, -0.3494, 1.0]}
  - centre_m: [-0.20, 0.70, 1.00]
    yaw_deg: 180
    tag: {id: 3, size_m: 0.2, offset_m: [0.0962, -0.3365, 1.0]}
obstacles:
  - {shape: cylinder, centre_m: [0.10, -0.45], radius_m: 0.08, height_m: 1.7, tag: {id: 10, size_m: 0.15}}
  - {shape: box, centre_m: [0.48, 0.50], size_m: [0.20, 0.15], height_m: 0.85, yaw_deg: 20, tag: {id: 11, size_m: 0.15}}
plan:
  bounds_min_m: [-1.7, -1.25, 0.4]   # the flyable box: floor and ceiling limits
  bounds_max_m: [1.7, 1.25, 1.7]
  drone_radius_m: 0.08               # a Pluto X with its props, as a sphere
  margin_m: 0.08                     # position error and occlusions: keep 8 cm more
  planner: rrtstar                   # or informed, bitstar
  budget_s: 0.3                      # per leg, at most
  seed: 0
safety:
  lost_hold_s: 0.5   # a hoop's frame hides the marker for up to ~0.4 s as the drone passes
sim:
  link:
    latency_s: 0.04
    jitter_s: 0.01
    drop_probability: 0.01
render:
  noise_sigma_dn: 2.0
