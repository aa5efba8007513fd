# Example only: a 640x480 wide-angle USB camera. Replace it with your own
# `navlab calibrate intrinsics ... -o camera.yaml` (ROS camera_info format).
image_width: 640
image_height: 480
camera_name: example_usb_camera
camera_matrix:
  rows: 3
  cols: 3
  data: [372.4148744484238, 0.0, 319.5, 0.0, 372.4148744484238, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.25, 0.06, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [372.4148744484238, 0.0, 319.5, 0.0, 0.0, 372.4148744484238, 239.5, 0.0, 0.0,
    0.0, 1.0, 0.0]
