"""robocal: kinematic calibration of serial robot arms, from Python.

The Rust core of the ``robocal`` command line, called directly: every loop
over poses or configurations runs in Rust, and arrays cross as whole numpy
arrays. Units are SI throughout: metres and radians (prismatic joints in
metres).

>>> import numpy as np, robocal
>>> robot = robocal.Robot.from_urdf("robots/puma560.urdf")
>>> positions, quaternions = robot.fk(np.zeros((1, 6)))
>>> report, urdf = robocal.run("configs/puma.yaml")

Errors raise Python exceptions with robocal's message: ``FileNotFoundError``
(a missing file), another ``OSError`` (a file that cannot be read),
``ValueError`` (bad content: a key, a column, a value, a setting),
``CalibrationError`` (a ``RuntimeError``: the data cannot support the
calibration asked for), and ``RuntimeError`` for an internal error.
"""

import csv
import io
import json
import os
import warnings

import numpy as np

from . import _robocal
from ._robocal import CalibrationError

__version__ = _robocal.__version__
__all__ = ["Robot", "run", "simulate", "plan", "compensate", "CalibrationError",
           "PoorCalibrationError", "JointLimitWarning"]


class PoorCalibrationError(CalibrationError):
    """The run judged its calibration poor (``robocal run``'s exit 3): its
    calibrated URDF should not be used as it is. ``report`` (report.json as
    a dict) and ``calibration`` (calibration.json as a dict) hold what the
    run computed; ``report["quality"]["problems"]`` says why."""

    def __init__(self, message, report, calibration):
        super().__init__(message)
        self.report = report
        self.calibration = calibration


class JointLimitWarning(UserWarning):
    """Configurations given to ``Robot.fk`` lie outside the URDF's joint
    limits (the poses are computed anyway)."""


def _array(x, name):
    """``x`` as a C-contiguous float64 array; ``ValueError`` for anything
    that is not an array of real numbers (text, objects, complex or boolean
    values, ragged rows)."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not an array of numbers ({e})") from None
    if a.dtype.kind not in "fiu":
        raise ValueError(f"{name}: expected real numbers, got an array of {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _rows(q, n, name):
    """``q`` as a C-contiguous float64 array of shape (N, n)."""
    a = _array(q, name)
    if a.ndim == 1:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != n:
        raise ValueError(f"{name}: expected shape (N, {n}), got {np.shape(q)}")
    return a


class Robot:
    """A serial chain of a URDF, as robocal models it (the exact DH/Hayati
    model with base and tool transforms)."""

    def __init__(self, inner):
        self._inner = inner

    @classmethod
    def from_urdf(cls, path, base=None, tip=None):
        """The chain from link ``base`` (default: the root) to link ``tip``
        (default: the only leaf below the base) of the URDF at ``path``."""
        return cls(_robocal.Robot.from_urdf(os.fspath(path), base, tip))

    @property
    def joint_names(self):
        """The moving joints' URDF names, base to tip."""
        return list(self._inner.joint_names)

    @property
    def dof(self):
        """The number of moving joints."""
        return len(self._inner.joint_names)

    def dh_table(self):
        """The DH/Hayati table, as ``robocal dh --json`` prints it: a dict
        with ``base``, ``rows`` (a list of dicts, one per joint) and ``tool``,
        SI units."""
        return json.loads(self._inner.dh_table_json())

    def fk(self, q):
        """Tip link poses at configurations ``q`` (shape (N, n), rad / m):
        positions (N, 3) in m and unit quaternions (N, 4) as (w, x, y, z)
        with w >= 0, in the base link frame. Configurations outside the
        URDF's joint limits are computed all the same, with a
        ``JointLimitWarning`` naming the first (and the unit the values look
        written in, when they look like degrees or mm)."""
        a = _rows(q, self.dof, "q")
        why = self._inner.limits_warning(a.tobytes())
        if why is not None:
            warnings.warn(why, JointLimitWarning, stacklevel=2)
        p, r = self._inner.fk(a.tobytes())
        n = a.shape[0]
        return (np.frombuffer(p, dtype=np.float64).reshape(n, 3),
                np.frombuffer(r, dtype=np.float64).reshape(n, 4))

    def joint_jacobian(self, q):
        """Geometric Jacobians (N, 6, n) of the tip link's origin at
        configurations ``q`` (N, n): rows 0-2 linear (m/rad, m/m), rows 3-5
        angular (rad/rad), in the base link frame."""
        a = _rows(q, self.dof, "q")
        j = self._inner.joint_jacobian(a.tobytes())
        return np.frombuffer(j, dtype=np.float64).reshape(a.shape[0], 6, self.dof)


def _config(config, base_dir):
    """(path, text, dir) for the extension: a path as it is, a dict as JSON
    text (JSON is YAML) whose relative paths are relative to ``base_dir``
    (default: the working folder)."""
    if isinstance(config, dict):
        d = os.fspath(base_dir) if base_dir is not None else os.getcwd()
        return os.path.join(d, "<dict>"), json.dumps(config), d
    return os.fspath(config), None, None


def run(config, base_dir=None, with_calibration=False, allow_poor=False):
    """The whole calibration of a configuration: a path to a YAML file, or a
    dict with the same schema (configs/README.md). Returns ``(report,
    calibrated_urdf)``: report.json as a dict (what ``robocal run`` writes,
    without its ``outputs``) and the calibrated URDF's text; with
    ``with_calibration=True``, ``(report, calibrated_urdf, calibration)``,
    the third calibration.json as a dict (schemas/calibration.schema.json),
    which ``compensate`` reads once written to a file.

    A calibration the run judges poor (``report["quality"]["poor"]``, the
    command line's exit 3) raises ``PoorCalibrationError``, which carries
    ``report`` and ``calibration``, as ``robocal run`` withholds its URDF;
    ``allow_poor=True`` returns it like any other, as ``--allow-poor``
    writes it."""
    path, text, d = _config(config, base_dir)
    report, urdf, calibration = _robocal.run(path, text, d)
    report, calibration = json.loads(report), json.loads(calibration)
    quality = report["quality"]
    if quality["poor"] and not allow_poor:
        why = "; ".join(p["message"] for p in quality["problems"])
        raise PoorCalibrationError(
            f"{path}: poor calibration, so its URDF is withheld: {why}; "
            "allow_poor=True returns it anyway (this error's .report says more)",
            report, calibration)
    if with_calibration:
        return report, urdf, calibration
    return report, urdf


def simulate(config, base_dir=None):
    """A configuration's simulated campaign, as ``robocal simulate`` writes
    it: ``(measurements_csv, truth)``, the measurement file's text and the
    true parameters and frames as a dict."""
    path, text, d = _config(config, base_dir)
    csv_text, truth = _robocal.simulate(path, text, d)
    return csv_text, json.loads(truth)


def plan(config, poses=None, target_rms_m=None, candidates=None, seed=1, base_dir=None):
    """The poses to measure for a configuration's calibration (``robocal
    plan``): ``poses`` of them, or the fewest whose predicted validation RMS
    meets ``target_rms_m`` (m). Returns ``(plan, configurations)``: plan.json
    as a dict and the chosen configurations, shape (K, n), rad / m."""
    path, text, d = _config(config, base_dir)
    report, q = _robocal.plan(path, text, d, poses, target_rms_m, candidates, seed)
    report = json.loads(report)
    return report, np.array(q, dtype=np.float64).reshape(-1, len(report["joints"]))


def _table_text(header, columns):
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(header)
    for row in zip(*columns):
        w.writerow([repr(float(v)) for v in row])
    return out.getvalue()


def compensate(calibration, targets=None, trajectory=None, joints_in=None, frame=None,
               tool=None, joints=None, seed_joints=None, allow_poor=False):
    """Corrected joint commands for a program (``robocal compensate``), with
    the calibration saved at ``calibration``: a run's folder, its
    calibration.json, or (as earlier releases saved it) its report.json.

    Give ``targets``: a CSV path, or an array (N, 3) of positions or (N, 7)
    of positions and quaternions (w, x, y, z), with optional ``joints_in``
    (N, n), the nominal joints that pick the branch; or ``trajectory``: a
    CSV path or an array (N, n) of nominal joints. ``frame`` is "base" or
    "measurement" (default: the calibration's), ``tool`` 0 for the tip
    link's frame or k for marker k (default 1), ``joints`` the names of the
    joints that may move, ``seed_joints`` where the first IK starts. A
    calibration its run judged poor raises ``CalibrationError`` unless
    ``allow_poor``.

    An array is passed as the CSV text it stands for, so a row's message
    names line k + 2 for row k (line 1 is the header).

    Returns a dict: ``joints`` (N, n) corrected (NaN on flagged rows with no
    usable command: invalid, limits, unreached; a singular row keeps its), ``predicted_error_m``, ``uncertainty_m``, ``correction_rad``
    (N,), ``flag`` and ``message`` (lists of str: "" when fine, else
    invalid, limits, unreached or singular), ``columns`` (every output
    column as read back), ``csv`` (the output text) and ``notes``."""
    if (targets is None) == (trajectory is None):
        raise ValueError("give one of targets and trajectory")
    calibration = os.fspath(calibration)
    source = targets if targets is not None else trajectory
    args = dict(trajectory=trajectory is not None, frame=frame, tool=tool, joints=joints,
                seed_joints=seed_joints, allow_poor=allow_poor)
    if isinstance(source, (str, os.PathLike)):
        out, notes, names = _robocal.compensate(calibration, path=os.fspath(source), **args)
    else:
        what = "trajectory" if trajectory is not None else "targets"
        a = _array(source, what)
        if a.ndim != 2:
            raise ValueError(f"{what}: expected a 2-D array, got shape {a.shape}")
        if trajectory is not None:
            n = len(_robocal.joint_names(calibration))
            if a.shape[1] != n:
                raise ValueError(f"trajectory: expected shape (N, {n}), one column a joint, got {a.shape}")
            header, cols = None, list(a.T)  # the calibration's joint names, below
        elif a.shape[1] in (3, 7):
            header = ["x", "y", "z", "qw", "qx", "qy", "qz"][: a.shape[1]]
            cols = list(a.T)
        else:
            raise ValueError(f"targets: expected shape (N, 3) or (N, 7), got {a.shape}")
        if header is None or joints_in is not None:
            names = _robocal.joint_names(calibration)
            if header is None:
                header = names
            else:
                j = _rows(joints_in, len(names), "joints_in")
                if j.shape[0] != a.shape[0]:
                    raise ValueError(f"joints_in has {j.shape[0]} rows, targets {a.shape[0]}")
                header, cols = header + names, cols + list(j.T)
        out, notes, names = _robocal.compensate(calibration, text=_table_text(header, cols),
                                                name="<array>", **args)
    rows = list(csv.DictReader(io.StringIO(out)))

    def number(r, k):
        v = r.get(k, "")
        return float(v) if v else float("nan")

    return {
        "joints": np.array([[number(r, n) for n in names] for r in rows]).reshape(-1, len(names)),
        "predicted_error_m": np.array([number(r, "predicted_error_m") for r in rows]),
        "uncertainty_m": np.array([number(r, "uncertainty_m") for r in rows]),
        "correction_rad": np.array([number(r, "correction_rad") for r in rows]),
        "flag": [r["flag"] for r in rows],
        "message": [r["message"] for r in rows],
        "columns": rows,
        "csv": out,
        "notes": notes,
    }
