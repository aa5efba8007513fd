# Take off, wait above the start, then follow the robot and land on its deck.
# Every `landing:` field is optional (defaults in navlab/missions/landing.py).
name: land on the robot
kind: landing
waypoints:
  - {position_m: [0.0, -1.0, 0.7], tolerance_m: 0.1, hold_s: 1.0}
landing:
  follow_height_m: 0.4       # above the deck while following
  align_tolerance_m: 0.04    # start down once this close for settle_s
  descent_speed_m_s: 0.5
  cone_slope: 0.3            # glide cone: allowed error grows 0.3 m per m of height
  flare_height_m: 0.04       # the touchdown is made from here
  touchdown_tolerance_m: 0.015
  touchdown: cut             # cut: AUX4 off (disarm at once); land: the firmware's land command
  abort_after_s: 2.5
  max_sigma_m: 0.08          # the robot's prediction worse than this → abort and climb
  retries: 4
max_duration_s: 90
