# The paper's circular traversal: 36 setpoints 10° apart on a circle of radius r
# (one drone: dist_apart = wc_id = 0; N drones are spread 360°/N apart). Fly it with sim.yaml.
# navlab fly examples/sim.yaml --mission examples/missions/formation_circle.yaml --sim
# (navlab.missions.FormationSpec; world frame, z up, metres, seconds)
kind: formation
pattern: circle
height_m: 1.0
radius_m: 0.7
move_s: 1.5
hold_s: 1.5
seconds: 40.0              # how long the formation flies once formed (the steps repeat)
min_separation_m: 0.25     # refused unless setpoints stay this far apart plus the margin
tracking_margin_m: 0.07    # allowance for two drones' tracking errors together
max_speed_m_s: 0.5         # moves are lengthened to stay below this peak speed
takeoff_gap_s: 1.0         # drones take off in sequence ...
land_gap_s: 1.5            # ... and land in sequence
