# The paper's camera bench (Sec. IV, Table III, Fig. 8): the visual measure of a 200 mm
# linear displacement (one rest-to-rest quintic along X) against a 1 um linear sensor,
# here the trajectory itself (the ground truth). The image-level camera (camera_image)
# looks at the middle of the move.
#   python -m master run scenarios/camera_bench.yaml           (1 m/s^2)
# ASSUMPTIONS (the paper gives none): the camera's geometry and optics (1 m away, 1200 px
# focal length: 0.83 mm per pixel, so that the 360 px region of interest holds the 200 mm
# move and the pattern), its timing (0.5 ms exposure, 2.5 ms trigger-to-delivery) and image
# (1.5 px blobs, 2 grey levels of noise, 8 bits, 11 px windows), no calibration error.
name: camera_bench
description: the visual measure of a 200 mm move against the ground truth (Table III)
stop_time: 1.3           # s; 0.1 s at rest + the move's 1.0746 s at 1 m/s^2 + 0.125 s
rate_hz: 400
seed: 1

components:
  trajectory:
    fmu: trajectory
    parameters:
      shape: line
      size: 0.2            # m
      peak_accel: 1.0      # m/s^2
      x0: -0.1             # m: the move is centred on the camera's target (x = 0)
      t_start: 0.1         # s
  camera:
    fmu: camera_image
    parameters:
      focal_px: 1200.0
      exposure: 0.0005     # s
      latency: 0.0025      # s

connections:
  - trajectory.{x,y,z} -> camera.{x,y,z}

metrics:                 # along the move only: the bench's sensor is a linear one
  reference: trajectory.x
  actual: camera.x_m
  window: [trajectory.t_start, null]
