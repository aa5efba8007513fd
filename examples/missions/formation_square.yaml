# The paper's square traversal: two drones at opposite vertices of a square (inscribed in
# the circle of radius r) move vertex to vertex; a third holds the centre (2 or 3 drones).
# navlab fly examples/formation_paper.yaml --mission examples/missions/formation_square.yaml --sim
# (navlab.missions.FormationSpec; world frame, z up, metres, seconds)
kind: formation
pattern: square
height_m: 1.0
radius_m: 0.7
move_s: 2.0
hold_s: 2.0
seconds: 40.0              # how long the formation flies once formed (the steps repeat)
min_separation_m: 0.25     # refused unless setpoints stay this far apart plus the margin
tracking_margin_m: 0.07    # allowance for two drones' tracking errors together
max_speed_m_s: 0.5         # moves are lengthened to stay below this peak speed
takeoff_gap_s: 1.0         # drones take off in sequence ...
land_gap_s: 1.5            # ... and land in sequence
