# Through the arena's hoops, in order (plan.order or as listed), along a path planned
# before take-off in the world the camera located (hoops and obstacles from their tags).
name: through the hoops
kind: hoops
follow:
  speed_m_s: 0.5        # top speed along the path
  gate_speed_m_s: 0.35  # through each hoop: the frame hides the marker briefly as it passes
  slow_from_m: 0.6      # slow down this far before a hoop
survey_frames: 30       # frames averaged to locate the tags (drones on the ground)
hold_s: 3.0             # at the end, then land
max_duration_s: 150
