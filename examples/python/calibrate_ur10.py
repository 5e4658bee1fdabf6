"""Calibrate the UR10 from its real motion-capture data with robocal's
Python package: read the data with the csv module, calibrate with the
configuration of configs/ur10-mocap.yaml given as a dict, print the
parameter table and the leave-one-out error.

    pip install ./crates/python
    python examples/python/calibrate_ur10.py
"""

import csv
import os

import numpy as np

import robocal

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DATA = os.path.join(REPO, "tests/data/mocap/ur10_measurements.csv")
URDF = os.path.join(REPO, "tests/data/mocap/ur10_robot.urdf")

with open(DATA) as f:
    rows = list(csv.DictReader(f))
robot = robocal.Robot.from_urdf(URDF, base="world", tip="wrist_3_link")
q = np.array([[float(r[j]) for j in robot.joint_names] for r in rows])
marker = np.array([[float(r[k]) for k in ("x1", "y1", "z1")] for r in rows])
print(f"{len(rows)} poses of {', '.join(robot.joint_names)}; the marker spans "
      f"{np.ptp(marker, axis=0).round(3)} m")

config = {
    "robot": {"urdf": URDF, "base": "world", "tip": "wrist_3_link"},
    "parameters": {"identify": ["joints"], "select_model": "bic-forward"},
    "measurements": {
        "type": "pose",
        "noise": {"position": "2 mm", "orientation": "10 mrad"},
        "source": {"file": {"path": DATA, "units": {"length": "m", "angle": "rad"}}},
        "frames": "estimate",
    },
    "validation": {"loo": True},
}
report, _ = robocal.run(config)

print(f"\n{'parameter':<28}{'nominal':>12}{'estimate':>12}{'1 sigma':>12}  status")
for p in report["parameters"]:
    if not p["id"].startswith(tuple(robot.joint_names)) or p["status"] == "unidentifiable":
        continue
    scale, unit = (1e3, "mm") if p["unit"] == "m" else (1e3, "mrad")
    std = f"{p['std'] * scale:12.4f}" if p["std"] is not None else f"{'-':>12}"
    print(f"{p['id'] + ' (' + unit + ')':<28}{p['nominal'] * scale:12.4f}"
          f"{p['estimate'] * scale:12.4f}{std}  {p['status']}")
v = report["validation"]
print(f"\nleave-one-out over {v['poses']} poses: position RMS {v['rms_before_m'] * 1e3:.3f} mm "
      f"before, {v['rms_after_m'] * 1e3:.3f} mm after calibration")
