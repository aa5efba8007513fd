# The paper's rotation formation: drones 360°/N apart (3 drones: 120°, wc_id 0, 1, 2)
# on a circle of radius r, stepping 10° at a time: x = r·sin(a·10° + d·w), y = r·cos(...).
# navlab fly examples/formation_paper.yaml --mission examples/missions/formation_rotation.yaml --sim
# (navlab.missions.FormationSpec; world frame, z up, metres, seconds)
kind: formation
pattern: rotation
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
