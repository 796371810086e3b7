# The paper's square (section III) tracked by the vision-based computed torque controller,
# with the image-level camera (camera_image, README "The image-level camera") in place of
# the noise-and-delay camera: five blobs rendered with motion blur, pixel noise and 8-bit
# quantisation in 11 px windows, centroids, POSIT, 0.5 ms exposure, delivered 2.5 ms after
# each 400 Hz trigger. Everything else is square.yaml. The camera's geometry and optics are
# ASSUMPTIONS (the paper gives none): looking down the machine's Z axis from 1 m, 2000 px
# focal length, a 20 mm pattern, no calibration error.
name: square_image_camera
description: vision-based computed torque on the 50 mm square, image-level camera
stop_time: 1.75          # s; 0.5 s settle + the square's 4 x 0.3102 s = 1.7408 s
rate_hz: 400             # base tick of the master
seed: 1                  # seeds the camera noise and the identification draw

# stepping order: plant, sensors, trajectory, controller (see README, "Stepping")
components:
  plant:
    fmu: plant
    parameters:
      n_substeps: 4
      f_coulomb: 0.0       # N, ASSUMPTION (see above)
  camera:
    fmu: camera_image
    parameters:
      frame_rate: 400.0    # Hz, the controller's trigger
      exposure: 0.0005     # s
      latency: 0.0025      # s, trigger to delivery
  trajectory:
    fmu: trajectory
    parameters:
      shape: square
      size: 0.05           # m
      peak_accel: 3.0      # m/s^2
      t_start: 0.5         # s: the settle time
  controller:
    fmu: vision_ctc
    parameters:
      law: paper           # paper | improved (delay compensation, friction feed-forward)
      bandwidth_hz: 6.0
      f_max: 600.0         # N
    identification:
      level: accurate      # exact | accurate | classical
      of: plant

connections:
  - plant.{x,y,z} -> camera.{x,y,z}
  - camera.{x_m,y_m,z_m,t_frame} -> controller.{x_m,y_m,z_m,t_frame}
  - trajectory.{x,y,z} -> controller.{x_ref,y_ref,z_ref}
  - trajectory.{vx,vy,vz} -> controller.{vx_ref,vy_ref,vz_ref}
  - trajectory.{ax,ay,az} -> controller.{ax_ref,ay_ref,az_ref}
  - controller.{f1,f2,f3} -> plant.{f1,f2,f3}

metrics:
  reference: trajectory.{x,y,z}
  actual: plant.{x,y,z}
  window: [trajectory.t_start, null]   # from the start of the square to the stop time
