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
BIN = os.environ.get("ROBOCAL_BIN") or os.path.join(REPO, "target", "debug", "robocal")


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
    assert np.abs(quat - expected[:, 3:]).max() < 1e-12


def test_the_jacobian_is_the_derivative_of_fk():
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "tests/data/vendor/panda.urdf"),
                                    base="panda_link0", tip="panda_hand_tcp")
    q = random_q(robot, 10, 4)
    J = robot.joint_jacobian(q)
    assert J.shape == (10, 6, robot.dof)
    h = 1e-6
    for i in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[i] = h
        p1, _ = robot.fk(q + dq)
        p0, _ = robot.fk(q - dq)
        assert np.abs((p1 - p0) / (2 * h) - J[:, :3, i]).max() < 1e-7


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


def test_a_dict_configuration_runs_like_its_yaml():
    config = {
        "robot": {"urdf": "robots/puma560.urdf"},
        "parameters": {"identify": ["joints.theta", "joints.a"]},
        "measurements": {
            "type": "position",
            "point": "50 0 100 mm",
            "noise": {"position": "0.01 mm"},
            "source": {"simulate": {"seed": 2, "poses": 40, "validation_poses": 50,
                                    "deviations": {"joint_2.a": "2 mm", "joint_3.theta": "-3 mrad"}}},
        },
    }
    report, _ = robocal.run(config, base_dir=REPO)
    assert not report["quality"]["poor"]
    a = next(p for p in report["parameters"] if p["id"] == "joint_2.a")
    assert abs(a["estimate"] - a["nominal"] - 2e-3) < 4 * a["std"]


def test_simulate_plan_and_compensate(tmp_path):
    config = os.path.join(REPO, "configs/puma-tool.yaml")
    text, truth = robocal.simulate(config)
    assert text.splitlines()[0].startswith("joint_1,")
    nominal = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf")).dh_table()
    a2 = nominal["rows"][1]["a"]
    assert abs(truth["parameters"]["joint_2.a"] - a2 - 2.5186e-3) < 1e-12
    plan, q = robocal.plan(config, poses=15)
    assert q.shape == (15, 6) and plan["poses"] == 15
    report, _ = robocal.run(config)
    with open(tmp_path / "report.json", "w") as f:
        json.dump(report, f)
    robot = robocal.Robot.from_urdf(os.path.join(REPO, "robots/puma560.urdf"))
    q = random_q(robot, 30, 5) * 0.5
    p, _ = robot.fk(q)
    targets = p + np.array([0.05, 0.0, 0.1]) @ np.eye(3)  # any reachable points near the tool
    result = robocal.compensate(tmp_path / "report.json", targets=targets, joints_in=q)
    assert result["joints"].shape == (30, 6)
    ok = [f == "" for f in result["flag"]]
    assert sum(ok) >= 25, result["message"]
    assert np.all(result["predicted_error_m"][ok] < 1e-9)
    assert np.all(result["uncertainty_m"][ok] > 0)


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
    assert "leave-one-out" in out.stdout and "mm" in out.stdout
