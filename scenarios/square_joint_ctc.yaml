# The square under joint-space computed torque control (Fig. 3): joint references by the
# inverse kinematics, joint errors from the encoders. Everything else as square_cartesian_ctc.
base: square_cartesian_ctc.yaml
name: square_joint_ctc
description: joint-space computed torque on the 50 mm square at 3 m/s^2
components:
  controller:
    fmu: joint_ctc
