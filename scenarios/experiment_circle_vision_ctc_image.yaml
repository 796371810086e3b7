# The paper's experiment (section IV) with the image-level camera: the 60 mm circle at
# 0.2 m/s maximum speed and 3 m/s^2 maximum acceleration, vision-based computed torque at
# the experiment's lowered gains (3 Hz, our assumption, as experiment_circle_vision_ctc),
# the pose measured by camera_image as square_image_camera.yaml sets it (0.5 ms exposure,
# delivered 2.5 ms after each 400 Hz trigger; its geometry and optics are ASSUMPTIONS).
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
  controller:
    parameters:
      bandwidth_hz: 3.0
