# square.yaml with a real camera's frame of latency (2.5 ms at 400 Hz) and the improved
# law, whose delay compensation compares each frame with the reference of its capture time
# (the paper's law would chase the 0.75 mm travelled during the latency). The plant keeps
# its 25 N of Coulomb friction, which the improved law feeds forward at the reference
# velocities. The linear analysis (python -m master analyze) is shown on this loop.
base: square.yaml
name: square_latency
description: vision-based CTC on the square with one frame of camera latency, improved law
components:
  plant:
    parameters:
      f_coulomb: 25.0      # N, the plant's default (ASSUMPTION)
  camera:
    parameters:
      latency: 0.0025      # s, one frame at 400 Hz
  controller:
    parameters:
      law: improved
