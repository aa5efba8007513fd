# Example only: replace with `navlab calibrate extrinsics ... -o extrinsics.yaml`.
world_T_camera:
- [1.0, 0.0, 0.0, 0.0]
- [0.0, -1.0, 0.0, 0.0]
- [0.0, 0.0, -1.0, 3.0]
- [0.0, 0.0, 0.0, 1.0]
