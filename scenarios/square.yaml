# The paper's square (section III) as the paper runs it: a 50 mm square in the XY plane at
# 3 m/s^2, tracked by the vision-based computed torque controller (Fig. 5) with the paper's
# law (each frame compared with the current reference, eq. (9) with no friction term, no
# computation delay). Camera at 400 Hz with 10 um noise and no latency (the paper's
# simulation states none); the controller's model is the plant's with an "accurate"
# identification error (normal, standard deviation 10 um on each leg's geometric
# parameters and 1 % on every mass, inertia and friction coefficient).
#
# Settled start: the loop holds the start pose for 0.5 s before the square begins (the
# machine starts at rest under servo, its integral holding the weight), and the accuracy
# is measured from the start of the square (metrics.window).
#
# ASSUMPTIONS the paper does not state (the plant's unknowns; see README, "Assumptions"):
# the masses, inertias and viscous friction of orthoglide.params; no Coulomb friction in
# the plant (the paper's dynamic model, eq. (9), has no friction term).
name: square
description: vision-based computed torque on the 50 mm square at 3 m/s^2 (the paper's law)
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
    fmu: camera
    parameters:
      sigma: 10.0e-6       # m
      latency: 0.0         # s
      frame_rate: 400.0    # Hz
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
