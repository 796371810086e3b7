# The paper's square tracked by Cartesian computed torque control with the pose estimated
# from the joint encoders by forward kinematics (Fig. 4), the paper's law. Encoders at
# 1 um; the controller's model has an "accurate" identification error, a settled start of
# 0.5 s and the plant's assumptions as in square.yaml.
name: square_cartesian_ctc
description: Cartesian computed torque (pose by forward kinematics) on the 50 mm square at 3 m/s^2
stop_time: 1.75
rate_hz: 400
seed: 1

# stepping order: plant, sensors, trajectory, controller (see README, "Stepping")
components:
  plant:
    fmu: plant
    parameters:
      n_substeps: 4
      f_coulomb: 0.0       # N, ASSUMPTION (see square.yaml)
  encoders:
    fmu: encoders
    parameters:
      resolution: 1.0e-6   # m
  trajectory:
    fmu: trajectory
    parameters:
      shape: square
      size: 0.05           # m
      peak_accel: 3.0      # m/s^2
      t_start: 0.5         # s: the settle time
  controller:
    fmu: cartesian_ctc
    parameters:
      law: paper
      bandwidth_hz: 6.0
      f_max: 600.0         # N
    identification:
      level: accurate
      of: plant

connections:
  - plant.{q1,q2,q3} -> encoders.{q1,q2,q3}
  - encoders.{q1_m,q2_m,q3_m} -> controller.{q1_m,q2_m,q3_m}
  - trajectory.{x,y,z} -> controller.{x_ref,y_ref,z_ref}
  - trajectory.{vx,vy,vz} -> controller.{vx_ref,vy_ref,vz_ref}
  - trajectory.{ax,ay,az} -> controller.{ax_ref,ay_ref,az_ref}
  - controller.{f1,f2,f3} -> plant.{f1,f2,f3}

metrics:
  reference: trajectory.{x,y,z}
  actual: plant.{x,y,z}
  window: [trajectory.t_start, null]
