# The paper's circle (section III): 50 mm diameter in the XY plane, one turn from rest to
# rest with a quintic arc-length profile whose peak total (tangential + centripetal)
# acceleration is 3 m/s^2 (1.075 s, after the 0.5 s settle). Otherwise as square_vision_ctc.yaml.
base: square_vision_ctc.yaml
name: circle_vision_ctc
description: vision_ctc on the 50 mm circle at 3 m/s^2
stop_time: 1.6           # s: 0.5 s settle + 1.075 s
components:
  trajectory:
    parameters:
      shape: circle
      size: 0.05           # m, diameter
      peak_accel: 3.0      # m/s^2, total acceleration
