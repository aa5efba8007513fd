# The paper's step changes A -> B -> C -> A at 1 m altitude, each held 5 s, then land.
# A->B is a 1 m step in x, B->C a 1 m step in y, C->A the diagonal back: step responses
# per axis. All points stay within +-1.2 m, inside a 640x480, 95 deg camera's footprint
# at 1 m altitude with the camera 3 m above the origin. World frame: z up, metres.
name: paper steps
kind: waypoints
waypoints:
  - {position_m: [0.0, 0.0, 1.0], hold_s: 5.0}   # A
  - {position_m: [1.0, 0.0, 1.0], hold_s: 5.0}   # B
  - {position_m: [1.0, 1.0, 1.0], hold_s: 5.0}   # C
  - {position_m: [0.0, 0.0, 1.0], hold_s: 5.0}   # A again
land_at_end: true
max_duration_s: 120.0
