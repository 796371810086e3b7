# The paper's experiment (section IV) with the image-level camera: the 60 mm circle at
# 0.2 m/s maximum speed and 3 m/s^2 maximum acceleration, vision-based computed torque at
# the experiment's lowered gains (3 Hz, our assumption, as experiment_circle_vision_ctc),
# the pose measured by camera_image as identified from the paper's Table III
# (python -m master camera-bench --fit: 9 px windows, 0.1 ms exposure, a 0.316 mm
# calibration error of the camera's position), delivered at the tick after each 400 Hz
# trigger. Its geometry and optics are square_image_camera.yaml's ASSUMPTIONS (the bench's
# 1200 px focal length was chosen for its 200 mm move; here 2000 px).
base: square_image_camera.yaml
name: experiment_circle_vision_ctc_image
description: vision_ctc with the image-level camera on the experiment's 60 mm circle at 0.2 m/s
stop_time: 2.3           # s: 0.5 s settle + 1.767 s
components:
  trajectory:
    parameters:
      shape: circle
      size: 0.06           # m, diameter
      peak_accel: 3.0      # m/s^2, total acceleration
      max_speed: 0.2       # m/s
  camera:
    parameters:              # identified from Table III (camera-bench --fit)
      window_px: 9
      exposure: 0.0001       # s
      calib_translation: 0.000316   # m
  controller:
    parameters:
      bandwidth_hz: 3.0
