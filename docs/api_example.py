"""The Python API in a few lines: run the paper's square, change the camera, compare.

    python docs/api_example.py

(tests/test_api.py runs this file and checks what it prints.)
"""
from pathlib import Path

from master import api

SQUARE = Path(__file__).resolve().parents[1] / "scenarios" / "square.yaml"

# the paper's square, as `python -m master run scenarios/square.yaml` runs it
base = api.run(SQUARE)
print(f"square, 10 um camera: static {base.summary['static_error_um']:.1f} um, "
      f"dynamic {base.summary['dynamic_error_um']:.1f} um")

# one component changed: a camera ten times noisier
noisy = api.run(SQUARE, {"components.camera.parameters.sigma": 100e-6})
print(f"square, 100 um camera: static {noisy.summary['static_error_um']:.1f} um")

# the recorded signals by name, as numpy arrays
error_x = noisy["plant.x"] - noisy["trajectory.x"]
print(f"largest X error: {abs(error_x).max() * 1e6:.1f} um at t = "
      f"{noisy.time[abs(error_x).argmax()]:.3f} s, over {len(noisy.time)} samples")

# a scenario as a dict: the square's file read, edited, run (where= locates its files)
raw = api.read(SQUARE)
raw["components"]["controller"]["parameters"]["law"] = "improved"
improved = api.run(raw, where=SQUARE)
print(f"square, improved law: static {improved.summary['static_error_um']:.1f} um "
      f"({', '.join(raw['components'])})")

try:                                    # pandas is optional
    frame = noisy.to_dataframe()
    print(f"DataFrame: {frame.shape[0]} rows x {frame.shape[1]} columns")
except ImportError:
    print("DataFrame: pandas is not installed")
