# N drones in a V (arms ±35°), spacing apart along each arm; it turns 45° and back.
# navlab fly examples/formation.yaml --mission examples/missions/formation_v.yaml --sim
# (navlab.missions.FormationSpec; world frame, z up, metres, seconds)
kind: formation
pattern: v
height_m: 1.0
spacing_m: 0.4
seconds: 40.0              # how long the formation flies once formed (the steps repeat)
min_separation_m: 0.25     # refused unless setpoints stay this far apart plus the margin
tracking_margin_m: 0.07    # allowance for two drones' tracking errors together
max_speed_m_s: 0.5         # moves are lengthened to stay below this peak speed
takeoff_gap_s: 1.0         # drones take off in sequence ...
land_gap_s: 1.5            # ... and land in sequence
