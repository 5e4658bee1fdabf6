"""The robocal Python package against independent expectations: the
``robocal`` command line (FK of vendor URDFs, the PUMA report), finite
differences (the Jacobian), and bad inputs that must raise the right
exception with robocal's message. Run by scripts/test.sh in a fresh venv;
ROBOCAL_BIN names the command-line binary."""

import csv
import io
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import robocal

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.environ.get("ROBOCAL_BIN") or os.path.join(REPO, "target", "release", "robocal")


def cli(*args, cwd=REPO):
    return subprocess.run([BIN, *args], cwd=cwd, capture_output=True, text=True)


def vendor_chains():
    with open(os.path.join(REPO, "tests/data/vendor/manifest.csv")) as f:
        return list(csv.DictReader(f))


def random_q(robot, n, seed):
    table = robot.dh_table()
    rng = np.random.default_rng(seed)
    lo = np.array([r["lower"] if r["lower"] is not None else -3.0 for r in table["rows"]])
    hi = np.array([r["upper"] if r["upper"] is not None else 3.0 for r in table["rows"]])
    return lo + (hi - lo) * rng.uniform(size=(n, robot.dof))


@pytest.mark.parametrize("chain", vendor_chains(), ids=lambda c: c["name"])
def test_fk_matches_the_command_line(chain, tmp_path):
    urdf = os.path.join(REPO, "tests/data/vendor", chain["file"])
    robot = robocal.Robot.from_urdf(urdf, base=chain["base"], tip=chain["tip"])
    q = random_q(robot, 25, 3)
    joints = tmp_path / "q.csv"
    with open(joints, "w") as f:
        f.write(",".join(robot.joint_names) + "\n")
        for row in q:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    out = cli("fk", urdf, "--base", chain["base"], "--tip", chain["tip"], "--joints", str(joints))
    assert out.returncode == 0, out.stderr
    expected = np.array([[float(v) for v in r] for r in list(csv.reader(io.StringIO(out.stdout)))[1:]])
    p, quat = robot.fk(q)
    assert p.shape == (25, 3) and quat.shape == (25, 4)
    assert np.abs(p - expected[:, :3]).max() < 1e-12
    e = expected[:, 3:]
    sign_free = np.minimum(np.abs(quat - e).max(axis=1), np.abs(quat + e).max(axis=1))
    assert sign_free.max() < 1e-12


def rotation(qwxyz):
    """Rotation matrices of unit quaternions (w, x, y, z), shape (N, 3, 3)."""
    w, x, y, z = qwxyz.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def homogeneous(xyz, rpy):
    """4 x 4 transform of URDF xyz and rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = xyz
    return t


def dh_fk(table, q):
    """FK written here from the table's row formulas (README: dh rows
    Rz(theta + q) Tz(d) Tx(a) Rx(alpha), hayati rows Rz(theta + q) Tx(a)
    Rx(alpha) Ry(beta), prismatic rows add q to d)."""
    t = homogeneous(table["base"]["xyz"], table["base"]["rpy"])
    for row, v in zip(table["rows"], q):
        theta = row["theta"] + (v if row["kind"] == "revolute" else 0.0)
        d = (row["d"] or 0.0) + (v if row["kind"] == "prismatic" else 0.0)
        a = homogeneous([0, 0, d], [0, 0, theta]) @ homogeneous([row["a"], 0, 0], [row["alpha"], 0, 0])
        if row["convention"] == "hayati":
            a = a @ homogeneous([0, 0, 0], [0, row["beta"], 0])
        t = t @ a
    return t @ homogeneous(table["tool"]["xyz"], table["tool"]["rpy"])


@pytest.mark.parametrize("chain", vendor_chains()[:6], ids=lambda c: c["name"])
def test_the_dh_table_reproduces_fk(chain):
    urdf = os.path.join(REPO, "tests/data/vendor", chain["file"])
    robot = robocal.Robot.from_urdf(urdf, base=chain["base"], tip=chain["tip"])
    q = random_q(robot, 10, 6)
    p, quat = robot.fk(q)
    r = rotation(quat)
    table = robot.dh_table()
    for k in range(len(q)):
        t = dh_fk(table, q[k])
        assert np.abs(t[:3, 3] - p[k]).max() < 1e-12
        assert np.abs(t[:3, :3] - r[k]).max() < 1e-12


def test_any_array_layout_gives_the_same_poses_and_outputs_are_writable():
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    q = random_q(robot, 8, 7)
    p, quat = robot.fk(q)
    wide = np.zeros((8, 12))
    wide[:, ::2] = q
    for other in (wide[:, ::2], np.asfortranarray(q), q.astype(">f8")):
        p2, quat2 = robot.fk(other)
        assert np.array_equal(p2, p) and np.array_equal(quat2, quat)
    q32 = q.astype(np.float32)
    assert np.array_equal(robot.fk(q32)[0], robot.fk(q32.astype(np.float64))[0])
    p -= 1.0
    quat[0, 0] = 0.0
    empty_p, empty_q = robot.fk(np.zeros((0, 6)))
    assert empty_p.shape == (0, 3) and empty_q.shape == (0, 4)


def test_the_jacobian_is_the_derivative_of_fk():
    """Linear rows against central differences of the position, angular rows
    against those of the rotation (R(q + h) R(q - h)^T ~ I + 2h [w]x)."""
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "tests/data/vendor/panda.urdf"),
                                    base="panda_link0", tip="panda_hand_tcp")
    q = random_q(robot, 10, 4)
    J = robot.joint_jacobian(q)
    assert J.shape == (10, 6, robot.dof)
    h = 1e-6
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = h
        p1, r1 = robot.fk(q + dq)
        p0, r0 = robot.fk(q - dq)
        assert np.abs((p1 - p0) / (2 * h) - J[:, :3, i]).max() < 1e-7
        skew = rotation(r1) @ np.transpose(rotation(r0), (0, 2, 1))
        w = np.stack([skew[:, 2, 1] - skew[:, 1, 2], skew[:, 0, 2] - skew[:, 2, 0],
                      skew[:, 1, 0] - skew[:, 0, 1]], -1) / (4 * h)
        assert np.abs(w - J[:, 3:, i]).max() < 1e-7


def test_the_dh_table_is_the_command_lines():
    urdf = os.path.join(REPO, "robots/puma560.urdf")
    out = cli("dh", urdf, "--json")
    assert out.returncode == 0, out.stderr
    assert robocal.Robot.from_urdf(urdf).dh_table() == json.loads(out.stdout)


def test_run_gives_the_command_lines_report(tmp_path):
    out = cli("run", "configs/puma.yaml", "--out", str(tmp_path / "out"), "-q")
    assert out.returncode == 0, out.stderr
    with open(tmp_path / "out" / "report.json") as f:
        expected = json.load(f)
    report, urdf = robocal.run(os.path.join(REPO, "configs/puma.yaml"))
    expected.pop("outputs")
    assert report.pop("outputs") is None
    assert report == expected
    with open(tmp_path / "out" / "puma560_calibrated.urdf") as f:
        assert urdf == f.read()


def puma_simulation(**parameters):
    """A PUMA simulation as a dict configuration: joint_2.a +2 mm and
    joint_3.theta -3 mrad injected, `parameters` added to its parameters."""
    return {
        "robot": {"urdf": "robots/puma560.urdf"},
        "parameters": {"identify": ["joints.theta", "joints.a"], **parameters},
        "measurements": {
            "type": "position",
            "point": "50 0 100 mm",
            "noise": {"position": "0.01 mm"},
            "source": {"simulate": {"seed": 2, "poses": 40, "validation_poses": 50,
                                    "deviations": {"joint_2.a": "2 mm", "joint_3.theta": "-3 mrad"}}},
        },
    }


def test_a_dict_configuration_runs_like_its_yaml():
    config = puma_simulation()
    report, _ = robocal.run(config, base_dir=REPO)
    assert not report["quality"]["poor"]
    a = next(p for p in report["parameters"] if p["id"] == "joint_2.a")
    assert abs(a["estimate"] - a["nominal"] - 2e-3) < 4 * a["std"]


def test_a_dict_configuration_takes_a_prior():
    # The same simulation under a declared prior: MAP, each parameter with its
    # prior σ, the posterior σ below it (the data add to it), the estimate
    # still within 4σ of the injected deviation.
    config = puma_simulation(prior={"length": "5 mm", "angle": "5 mrad"})
    report, _ = robocal.run(config, base_dir=REPO)
    assert report["prior"]["length_m"] == 5e-3 and not report["prior"]["empirical"]
    a = next(p for p in report["parameters"] if p["id"] == "joint_2.a")
    assert a["prior_std"] == 5e-3 and a["std"] < a["prior_std"]
    assert abs(a["estimate"] - a["nominal"] - 2e-3) < 4 * a["std"]
    config["parameters"]["prior"] = {"length": "5", "angle": "5 mrad"}
    with pytest.raises(ValueError, match="parameters.prior.length"):
        robocal.run(config, base_dir=REPO)


def test_simulate_plan_and_compensate(tmp_path):
    config = os.path.join(REPO, "configs/puma-tool.yaml")
    text, truth = robocal.simulate(config)
    assert text.splitlines()[0].startswith("joint_1,")
    nominal = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf")).dh_table()
    a2 = nominal["rows"][1]["a"]
    assert abs(truth["parameters"]["joint_2.a"] - a2 - 2.5186e-3) < 1e-12
    plan, q = robocal.plan(config, poses=15)
    assert q.shape == (15, 6) and plan["poses"] == 15
    report, urdf, saved = robocal.run(config, with_calibration=True)
    assert saved["schema_version"] == 1
    assert saved["models"] == report["models"] and saved["chain"] == report["chain"]
    with open(tmp_path / "calibration.json", "w") as f:
        json.dump(saved, f)
    (tmp_path / "calibrated.urdf").write_text(urdf)
    nominal = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    calibrated = robocal.Robot.from_urdf(tmp_path / "calibrated.urdf")
    marker = np.array([0.05, 0.0, 0.1])  # measurements.point of puma-tool.yaml
    q = random_q(nominal, 30, 5) * 0.5
    p, r = nominal.fk(q)
    targets = p + np.einsum("nij,j->ni", rotation(r), marker)
    result = robocal.compensate(tmp_path / "calibration.json", targets=targets, joints_in=q)
    assert result["joints"].shape == (30, 6)
    ok = np.array([f == "" for f in result["flag"]])
    assert ok.sum() >= 28, result["message"]
    # Where the calibrated URDF puts the marker at the corrected joints.
    p2, r2 = calibrated.fk(result["joints"][ok])
    reached = p2 + np.einsum("nij,j->ni", rotation(r2), marker)
    assert np.abs(reached - targets[ok]).max() < 1e-8
    assert np.all(result["uncertainty_m"][ok] > 0)
    with pytest.raises(ValueError, match="joints_in has 29 rows"):
        robocal.compensate(tmp_path / "calibration.json", targets=targets, joints_in=q[1:])
    # A report.json alone, as earlier releases saved the calibration, gives
    # the same rows, with a note.
    os.mkdir(tmp_path / "old")
    with open(tmp_path / "old" / "report.json", "w") as f:
        json.dump(report, f)
    from_report = robocal.compensate(tmp_path / "old", targets=targets, joints_in=q)
    assert from_report["csv"] == result["csv"]
    assert any("read from a report.json" in n for n in from_report["notes"]), from_report["notes"]
    # A calibration its run judged poor is refused unless allowed.
    report["quality"]["poor"] = True
    report["quality"]["problems"] = [{"kind": "no_redundancy", "message": "nothing checks the fit"}]
    with open(tmp_path / "poor.json", "w") as f:
        json.dump(report, f)
    with pytest.raises(robocal.CalibrationError, match="nothing checks the fit"):
        robocal.compensate(tmp_path / "poor.json", targets=targets)
    robocal.compensate(tmp_path / "poor.json", targets=targets, allow_poor=True)
    with pytest.raises(FileNotFoundError, match="nothing.json"):
        robocal.compensate(tmp_path / "nothing.json", targets=targets)


def test_missing_files_raise_file_not_found_naming_them(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.urdf"):
        robocal.Robot.from_urdf(tmp_path / "nothing.urdf")
    with pytest.raises(FileNotFoundError, match="nothing.yaml"):
        robocal.run(tmp_path / "nothing.yaml")
    config = {
        "robot": {"urdf": "gone.urdf"},
        "parameters": {"identify": ["joints.a"]},
        "measurements": {"type": "position", "noise": {"position": "0.01 mm"},
                         "source": {"simulate": {"seed": 1, "poses": 20}}},
    }
    with pytest.raises(FileNotFoundError, match="robot.urdf: cannot read .*gone.urdf"):
        robocal.run(config, base_dir=tmp_path)


def test_bad_content_raises_value_error_naming_the_key():
    with pytest.raises(ValueError, match="bogus"):
        robocal.run({"robot": {"urdf": "robots/puma560.urdf"}, "bogus": 1}, base_dir=REPO)
    with pytest.raises(ValueError, match="measurements.noise.position"):
        robocal.run({
            "robot": {"urdf": "robots/puma560.urdf"},
            "parameters": {"identify": ["joints.a"]},
            "measurements": {"type": "position", "noise": {"position": "-1 mm"},
                             "source": {"simulate": {"seed": 1, "poses": 20}}},
        }, base_dir=REPO)
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        robot.fk(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="poses"):
        robocal.plan(os.path.join(REPO, "configs/puma.yaml"))
    with pytest.raises(ValueError, match="nothing_here"):
        robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"), tip="nothing_here")
    with pytest.raises(ValueError, match="a positive length"):
        robocal.plan(os.path.join(REPO, "configs/puma.yaml"), target_rms_m=float("nan"))
    with pytest.raises(ValueError, match="plan at least 4 poses"):
        robocal.plan(os.path.join(REPO, "configs/puma.yaml"), poses=0)
    with pytest.raises(ValueError, match="simulate"):
        robocal.simulate(os.path.join(REPO, "configs/ur10-mocap.yaml"))


def test_malformed_and_unreadable_files(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(ValueError, match="bad.urdf"):
        robocal.Robot.from_urdf(bad)
    with pytest.raises(OSError, match=str(tmp_path)):
        robocal.run(tmp_path)


def test_a_calibration_the_data_cannot_support_raises_calibration_error():
    config = {
        "robot": {"urdf": "robots/puma560.urdf"},
        "parameters": {"identify": ["joints"]},
        "solver": {"select": "strict"},
        "measurements": {"type": "position", "noise": {"position": "0.01 mm"},
                         "source": {"simulate": {"seed": 1, "poses": 40}}},
    }
    with pytest.raises(robocal.CalibrationError, match="unidentifiable|identif"):
        robocal.run(config, base_dir=REPO)
    assert issubclass(robocal.CalibrationError, RuntimeError)


def test_the_ur10_example_runs():
    out = subprocess.run([sys.executable, os.path.join(REPO, "examples/python/calibrate_ur10.py")],
                         cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    line = next(l for l in out.stdout.splitlines() if l.startswith("leave-one-out"))
    before, after = [float(w) for w in line.replace(",", " ").split() if w.replace(".", "").isdigit()][1:3]
    assert after < before, line


def test_a_poor_calibration_raises_unless_allowed_as_the_binary_withholds_it():
    # The paper's newest-batch reading: the batches cap the iterations, so
    # the binary exits 3 without the URDF.
    config = os.path.join(REPO, "configs/puma-newest.yaml")
    with pytest.raises(robocal.PoorCalibrationError, match="simulate.batches") as e:
        robocal.run(config)
    assert isinstance(e.value, robocal.CalibrationError)
    assert e.value.report["quality"]["poor"]
    assert e.value.report["quality"]["problems"][0]["kind"] == "not_converged"
    assert e.value.calibration["quality"]["poor"]
    report, urdf = robocal.run(config, allow_poor=True)
    assert report["quality"]["poor"] and "<robot" in urdf


def test_fk_warns_outside_the_joint_limits_and_names_a_degree_slip():
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    table = robot.dh_table()
    inside = np.array([[(r["lower"] + r["upper"]) / 2 for r in table["rows"]]])
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robot.fk(inside)  # no warning
    q = random_q(robot, 20, 4) * 0.9
    with pytest.warns(robocal.JointLimitWarning, match=r"of 20 configurations are outside") as w:
        p_deg, _ = robot.fk(np.degrees(q))
    assert "look like deg, not rad" in str(w[0].message)
    # The poses are computed all the same (what the values say, in rad).
    assert np.all(np.isfinite(p_deg))


def test_every_array_argument_refuses_a_wrong_shape_or_type_with_value_error(tmp_path):
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    bad = [np.zeros((2, 5)), np.zeros((2, 6, 1)), [[0.0] * 6, [0.0] * 5], [["a"] * 6],
           np.zeros((1, 6), dtype=complex), np.zeros((1, 6), dtype=bool), {"q": 1}]
    for q in bad:
        with pytest.raises(ValueError):
            robot.fk(q)
        with pytest.raises(ValueError):
            robot.joint_jacobian(q)
    out = tmp_path / "puma"
    assert cli("run", "configs/puma-tool.yaml", "--out", str(out), "-q").returncode == 0
    for targets in [np.zeros((2, 4)), np.zeros(3), [["x", "y", "z"]], {"x": 1}]:
        with pytest.raises(ValueError):
            robocal.compensate(out, targets=targets)
    for trajectory in [np.zeros((2, 5)), np.zeros(6), [[0.0] * 6, [0.0]]]:
        with pytest.raises(ValueError):
            robocal.compensate(out, trajectory=trajectory)
    with pytest.raises(ValueError):
        robocal.compensate(out, targets=np.zeros((2, 3)), joints_in=np.zeros((2, 5)))
    with pytest.raises(ValueError):
        robocal.compensate(out, targets=np.zeros((2, 3)), joints_in=np.zeros((3, 6)))
