"""FK of 100 000 configurations of a 6R arm (the UR5 of tests/data/vendor)
through robocal's Python package: median and range of 20 calls, each the
whole robot.fk(q) of a (100000, 6) array (positions and quaternions out).
BENCHMARKS.md, section 7, has the numbers.

    python benches/python/fk_bench.py
"""

import os
import statistics
import time

import numpy as np

import robocal

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
robot = robocal.Robot.from_urdf(os.path.join(REPO, "tests/data/vendor/ur5_robot.urdf"),
                                base="world", tip="tool0")
q = np.random.default_rng(1).uniform(-3.0, 3.0, size=(100_000, robot.dof))
robot.fk(q)
times = []
for _ in range(20):
    t = time.perf_counter()
    robot.fk(q)
    times.append(time.perf_counter() - t)
jac = []
for _ in range(5):
    t = time.perf_counter()
    robot.joint_jacobian(q)
    jac.append(time.perf_counter() - t)
print(f"fk, 100 000 configurations: median {statistics.median(times) * 1e3:.1f} ms "
      f"({min(times) * 1e3:.1f}-{max(times) * 1e3:.1f} ms over 20 calls)")
print(f"joint_jacobian, 100 000 configurations: median {statistics.median(jac) * 1e3:.1f} ms "
      f"({min(jac) * 1e3:.1f}-{max(jac) * 1e3:.1f} ms over 5 calls)")
