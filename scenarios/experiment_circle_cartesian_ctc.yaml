# The paper's experiment (section IV): a 60 mm circle at 0.2 m/s maximum speed and 3 m/s^2
# maximum acceleration (the speed limit sets the duration: 1.767 s). Both Cartesian
# controllers get the same, lower gains "to cope with the vision constraints (noise and
# delay)"; the paper does not give them: 3 Hz instead of 6 Hz is our assumption.
base: circle_cartesian_ctc.yaml
name: experiment_circle_cartesian_ctc
description: cartesian_ctc on the experiment's 60 mm circle at 0.2 m/s, gains lowered to 3 Hz
stop_time: 2.3           # s: 0.5 s settle + 1.767 s
components:
  trajectory:
    parameters:
      size: 0.06           # m, diameter
      max_speed: 0.2       # m/s
  controller:
    parameters:
      bandwidth_hz: 3.0
