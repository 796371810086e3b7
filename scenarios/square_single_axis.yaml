# The square under single-axis PID control (Fig. 2): one PID per joint from its encoder,
# joint references by the inverse kinematics. Everything else as square_cartesian_ctc.
base: square_cartesian_ctc.yaml
name: square_single_axis
description: single-axis PID on the 50 mm square at 3 m/s^2
components:
  controller:
    fmu: single_axis
