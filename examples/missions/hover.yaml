# Hover 1 m above the arena origin for 20 s, then land (navlab.missions.load_mission).
# Only kind and waypoints are required; the other fields show their defaults.
# World frame: z up, metres; times in seconds.
name: hover
kind: hover
waypoints:
  - position_m: [0.0, 0.0, 1.0]
    tolerance_m: 0.05        # reached within 5 cm; the hold counts from then
hover_s: 20.0                # a hover mission's hold (leave the waypoint's hold_s out)
takeoff_height_m: 1.0        # the firmware's take-off climbs by itself (~1.2 m on MagisV2)
land_at_end: true
max_duration_s: 120.0        # time limit from the start; reaching it lands the drone
