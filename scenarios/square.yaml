# The paper's square (section III): a 50 mm square in the XY plane at 3 m/s^2, tracked by
# the vision-based computed torque controller (Fig. 5). Camera at 400 Hz with 10 um noise and
# one frame (2.5 ms) of latency; the controller's model is the plant's with an "accurate"
# identification error (10 um on D4, D6, a; 1 % on every mass, inertia and friction).
name: square
description: vision-based computed torque on the 50 mm square at 3 m/s^2
stop_time: 1.25          # s; the square takes 4 x 0.3102 s = 1.2408 s
rate_hz: 400             # base tick of the master
seed: 1                  # seeds the camera noise and the identification draw

# stepping order: plant, sensors, trajectory, controller (see README, "Stepping")
components:
  plant:
    fmu: plant
    parameters:
      n_substeps: 4
  camera:
    fmu: camera
    parameters:
      sigma: 10.0e-6       # m
      latency: 0.0025      # s, one frame at 400 Hz
      frame_rate: 400.0    # Hz
  trajectory:
    fmu: trajectory
    parameters:
      shape: square
      size: 0.05           # m
      peak_accel: 3.0      # m/s^2
  controller:
    fmu: vision_ctc
    parameters:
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
