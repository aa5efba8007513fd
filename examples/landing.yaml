# Landing on a moving ground robot (the paper's first application) in the simulator:
# the paper's camera, one drone beside a robot that drives a printed ellipse at a
# speed varying between 0.1 and 0.3 m/s. `navlab fly examples/landing.yaml --sim`
# lands on it in real time over TCP; `navlab demo landing` runs many trials in lockstep.
# On hardware the same file describes your line, deck and markers; navlab never
# commands the robot, it only sees its marker.
name: landing on a moving robot
marker: {outer_m: 0.055, inner_m: 0.020}   # the drone's marker
mission: missions/landing.yaml
drones:
  - start_m: [0.0, -1.0, 0.0]      # beside the line
cameras:
  - width: 640
    height: 480
    fps: 120
    height_m: 3.0
    hfov_deg: 95
    distortion: plumb_bob
    coefficients: [-0.25, 0.06, 0.0, 0.0, 0.0]
robot:
  path: {ellipse_m: [0.9, 0.6]}     # or circle_radius_m, figure8_m, rectangle_m, points_m (+ spline)
  speed: {kind: varying, min_m_s: 0.1, max_m_s: 0.3, period_s: 8}   # or speed_m_s: 0.2
  deck_size_m: [0.36, 0.26]
  deck_height_m: 0.12
  marker: {outer_m: 0.08, inner_m: 0.0291}   # the drones' diameter ratio: one detector finds both
  marker_offset_m: -0.13            # behind the deck's centre: the landed drone does not hide it
drone_body_m: 0.12                  # simulator: the Pluto's body hides what lies below it
sim:
  link:
    latency_s: 0.04
    jitter_s: 0.01
    drop_probability: 0.01
render:
  noise_sigma_dn: 2.0
  exposure_s: 0.002   # short: at 8 ms a drone moving with the robot blurs its 5.5 px marker, 4 % range
