//! robocal's Python extension, `robocal._robocal`: thin calls into the
//! libraries (robocal-model for kinematics, robocal-pipeline for runs,
//! simulations, plans and compensation). The `robocal` Python package
//! (python/robocal) wraps it with numpy arrays and dicts.
//!
//! Arrays cross the boundary as native-endian f64 bytes (one copy each way,
//! no per-element Python call); JSON and CSV texts cross as strings, the
//! same texts the command line writes. Every call releases the GIL while
//! it computes.
//!
//! Errors become Python exceptions carrying robocal's message: a file that
//! is missing `FileNotFoundError`, one that cannot be read another
//! `OSError`, bad content `ValueError`, a calibration the data cannot
//! support `CalibrationError` (a `RuntimeError`), and a panic, which would
//! be a bug, `RuntimeError` rather than an abort.

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;
use pyo3::types::PyByteArray;
use robocal_model::tables::DhTable;
use robocal_model::units::{unit_slips, JointRange};
use robocal_model::{joint_jacobian, tip_pose, KinematicModel, Workspace};
use robocal_pipeline::common::input::{read_text, MAX_MEASUREMENT_BYTES};
use robocal_pipeline::tools::planning::{self, PlanRequest, PlanSize};
use robocal_pipeline::tools::program::{self, Input, InputUnits, Settings};
use robocal_pipeline::{ConfigFile, Error, Saved, Setup, Silent};
use robocal_solver::compensate::{Controlled, TargetFrame};

pyo3::create_exception!(
    _robocal,
    CalibrationError,
    PyRuntimeError,
    "The data cannot support the calibration asked for (robocal's exit code 1)."
);

/// The Python exception for a robocal error (of any layer).
fn py_error(e: impl Into<Error>) -> PyErr {
    let e: Error = e.into();
    let message = e.to_string();
    match e.io_error_kind() {
        Some(ErrorKind::NotFound) => PyFileNotFoundError::new_err(message),
        Some(ErrorKind::PermissionDenied) => PyPermissionError::new_err(message),
        Some(_) => PyOSError::new_err(message),
        None if e.is_bad_input() => PyValueError::new_err(message),
        None => CalibrationError::new_err(message),
    }
}

/// Runs `f` (without the GIL), a panic turned into `RuntimeError`.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(
        || match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
            Ok(result) => result,
            Err(panic) => {
                let what = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                Err(PyRuntimeError::new_err(format!(
                    "robocal internal error (a bug; please report it): {what}"
                )))
            }
        },
    )
}

/// The f64 values of native-endian bytes, in rows of `width`.
fn values(bytes: &[u8], width: usize, what: &str) -> PyResult<Vec<f64>> {
    if width == 0 || !bytes.len().is_multiple_of(8 * width) {
        return Err(PyValueError::new_err(format!(
            "{what}: {} bytes are not rows of {width} float64 values",
            bytes.len()
        )));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_ne_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

/// Native-endian bytes of `v`.
fn to_bytes(v: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 * v.len());
    for x in v {
        out.extend_from_slice(&x.to_ne_bytes());
    }
    out
}

/// Slack on the joint limits for `Robot.fk`'s warning, rad or m: a value
/// this close to a limit is at it (rounding in a logged value).
const LIMIT_SLACK: f64 = 1e-9;

/// A serial chain of a URDF as robocal models it: the exact DH/Hayati
/// model with base and tool.
#[pyclass(module = "robocal._robocal", frozen)]
struct Robot {
    model: KinematicModel,
}

#[pymethods]
impl Robot {
    /// The chain `base` → `tip` of the URDF at `path` (defaults: the root,
    /// and the only leaf below it).
    #[staticmethod]
    #[pyo3(signature = (path, base=None, tip=None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        base: Option<String>,
        tip: Option<String>,
    ) -> PyResult<Robot> {
        guarded(py, || {
            let chain = robocal_model::load_chain(&path, base.as_deref(), tip.as_deref()).map_err(
                |cause| {
                    let kind = match &cause {
                        robocal_model::ModelError::Io { source, .. } => Some(source.kind()),
                        _ => None,
                    };
                    let message = format!("{}: {cause}", path.display());
                    match kind {
                        Some(ErrorKind::NotFound) => PyFileNotFoundError::new_err(message),
                        Some(ErrorKind::PermissionDenied) => PyPermissionError::new_err(message),
                        Some(_) => PyOSError::new_err(message),
                        None => PyValueError::new_err(message),
                    }
                },
            )?;
            Ok(Robot {
                model: KinematicModel::from_chain(&chain),
            })
        })
    }

    /// The moving joints' URDF names, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.rows.iter().map(|r| r.joint.clone()).collect()
    }

    /// The model as `robocal dh --json` prints it (SI units).
    fn dh_table_json(&self) -> PyResult<String> {
        serde_json::to_string(&DhTable::of(&self.model))
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// Tip poses at the configurations in `q` (rows of n float64): positions
    /// (rows of 3, m) and unit quaternions (rows of w, x, y, z, w ≥ 0).
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &[u8],
    ) -> PyResult<(Bound<'py, PyByteArray>, Bound<'py, PyByteArray>)> {
        let n = self.model.dof();
        let q = values(q, n, "q")?;
        let (positions, quaternions) = guarded(py, || {
            let rows = q.len() / n;
            let (mut p, mut r) = (Vec::with_capacity(3 * rows), Vec::with_capacity(4 * rows));
            let mut ws = Workspace::new(&self.model);
            for qi in q.chunks_exact(n) {
                let pose = tip_pose(&self.model, qi, &mut ws);
                p.extend_from_slice(pose.translation.vector.as_slice());
                let h = pose.rotation.quaternion();
                let s = if h.w < 0.0 { -1.0 } else { 1.0 };
                r.extend_from_slice(&[s * h.w, s * h.i, s * h.j, s * h.k]);
            }
            Ok((to_bytes(&p), to_bytes(&r)))
        })?;
        Ok((
            PyByteArray::new(py, &positions),
            PyByteArray::new(py, &quaternions),
        ))
    }

    /// Why the configurations in `q` (rows of n float64) fall outside the
    /// URDF's joint limits, if any does: a warning's text, naming the rows,
    /// the first joint outside and, when the values look written in another
    /// unit (robocal-model's `units` rule), that unit.
    fn limits_warning(&self, q: &[u8]) -> PyResult<Option<String>> {
        let n = self.model.dof();
        let q = values(q, n, "q")?;
        let rows = &self.model.rows;
        let outside = |v: f64, r: &robocal_model::DhRow| {
            r.lower.is_some_and(|lo| v < lo - LIMIT_SLACK)
                || r.upper.is_some_and(|hi| v > hi + LIMIT_SLACK)
        };
        let mut count = 0;
        let mut first = None;
        for (k, qi) in q.chunks_exact(n).enumerate() {
            if let Some(j) = qi.iter().zip(rows).position(|(&v, r)| outside(v, r)) {
                count += 1;
                first.get_or_insert((k, j, qi[j]));
            }
        }
        let Some((k, j, v)) = first else {
            return Ok(None);
        };
        let r = &rows[j];
        let unit = match r.kind {
            robocal_model::JointKind::Revolute => "rad",
            robocal_model::JointKind::Prismatic => "m",
        };
        let bound = |b: Option<f64>| b.map_or("none".to_string(), |b| format!("{b:.4}"));
        let mut text = format!(
            "{count} of {} configurations are outside the URDF joint limits (first: row {k}, \
             joint '{}' = {v:.4} {unit}, limits [{}, {}] {unit}); the poses are computed anyway",
            q.len() / n,
            r.joint,
            bound(r.lower),
            bound(r.upper)
        );
        let ranges = JointRange::of_model(&self.model);
        for slip in unit_slips(&ranges, q.chunks_exact(n)) {
            text += &format!(
                "; the {} joint values look like {}, not {} (numpy.radians, or / 1000)",
                match slip.kind {
                    robocal_model::JointKind::Revolute => "revolute",
                    robocal_model::JointKind::Prismatic => "prismatic",
                },
                slip.looks_like(),
                slip.read_as()
            );
        }
        Ok(Some(text))
    }

    /// Geometric Jacobians of the tip link's origin at the configurations in
    /// `q`: for each, 6 rows (linear m/rad or m/m, then angular) of n.
    fn joint_jacobian<'py>(&self, py: Python<'py>, q: &[u8]) -> PyResult<Bound<'py, PyByteArray>> {
        let n = self.model.dof();
        let q = values(q, n, "q")?;
        let out = guarded(py, || {
            let mut out = Vec::with_capacity(6 * q.len());
            let mut ws = Workspace::new(&self.model);
            let mut j = nalgebra::DMatrix::zeros(6, n);
            for qi in q.chunks_exact(n) {
                joint_jacobian(
                    &self.model,
                    qi,
                    &nalgebra::Vector3::zeros(),
                    &mut ws,
                    &mut j,
                );
                for r in 0..6 {
                    for c in 0..n {
                        out.push(j[(r, c)]);
                    }
                }
            }
            Ok(to_bytes(&out))
        })?;
        Ok(PyByteArray::new(py, &out))
    }
}

/// The set-up of a configuration: the file at `path`, or `text` (YAML or
/// JSON) whose relative paths are relative to `dir`.
fn setup_of(path: &Path, text: Option<&str>, dir: Option<&Path>) -> PyResult<Setup> {
    let file = match text {
        Some(t) => ConfigFile::parse(t, path, dir.unwrap_or(Path::new("."))),
        None => ConfigFile::read(path),
    };
    file.and_then(Setup::new).map_err(py_error)
}

/// The whole calibration of a configuration: report.json's text, the
/// calibrated URDF's and calibration.json's.
#[pyfunction]
#[pyo3(signature = (path, text=None, dir=None))]
fn run(
    py: Python<'_>,
    path: PathBuf,
    text: Option<String>,
    dir: Option<PathBuf>,
) -> PyResult<(String, String, String)> {
    guarded(py, || {
        let setup = setup_of(&path, text.as_deref(), dir.as_deref())?;
        let run = robocal_pipeline::run_setup(setup, &Silent).map_err(py_error)?;
        Ok((
            run.report.to_json(),
            run.calibrated_urdf,
            run.calibration.to_json(),
        ))
    })
}

/// A configuration's simulated campaign: the measurement file's text and
/// the truth as JSON.
#[pyfunction]
#[pyo3(signature = (path, text=None, dir=None))]
fn simulate(
    py: Python<'_>,
    path: PathBuf,
    text: Option<String>,
    dir: Option<PathBuf>,
) -> PyResult<(String, String)> {
    guarded(py, || {
        let setup = setup_of(&path, text.as_deref(), dir.as_deref())?;
        let sim = setup.simulation().ok_or_else(|| {
            PyValueError::new_err(format!(
                "{}: simulate needs a `simulate:` source, not a file",
                path.display()
            ))
        })?;
        let c = robocal_pipeline::run::campaign::campaign(&setup, sim);
        let truth =
            serde_json::to_string(&c.truth).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((c.csv, truth))
    })
}

/// The poses to measure for a configuration's calibration: plan.json's text
/// and the chosen configurations (rad, m), in the order chosen.
#[pyfunction]
#[pyo3(signature = (path, text=None, dir=None, poses=None, target_rms_m=None, candidates=None, seed=1))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    path: PathBuf,
    text: Option<String>,
    dir: Option<PathBuf>,
    poses: Option<usize>,
    target_rms_m: Option<f64>,
    candidates: Option<usize>,
    seed: u64,
) -> PyResult<(String, Vec<Vec<f64>>)> {
    let size = match (poses, target_rms_m) {
        (Some(k), None) => PlanSize::Poses(k),
        (None, Some(t)) if t.is_finite() && t > 0.0 => PlanSize::TargetRms(t),
        (None, Some(t)) => {
            return Err(PyValueError::new_err(format!(
                "target_rms_m = {t}: a positive length in m"
            )))
        }
        _ => return Err(PyValueError::new_err("give one of poses and target_rms_m")),
    };
    guarded(py, || {
        let setup = setup_of(&path, text.as_deref(), dir.as_deref())?;
        let request = PlanRequest {
            size,
            candidates,
            seed,
        };
        let planned = planning::plan(&setup, &request).map_err(py_error)?;
        let json = serde_json::to_string(&planned.report)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((json, planned.configurations))
    })
}

/// Compensates a program with the calibration saved at `calibration` (a
/// run's folder, its calibration.json or its report.json): the CSV file at `path`, or `text`
/// (named `name` in messages). Returns the output CSV, the notes and the
/// chain's joint names. A calibration its run judged poor is refused unless
/// `allow_poor`.
#[pyfunction]
#[pyo3(signature = (calibration, path=None, text=None, name=None, trajectory=false, frame=None, tool=None, joints=None, seed_joints=None, allow_poor=false))]
#[allow(clippy::too_many_arguments)]
fn compensate(
    py: Python<'_>,
    calibration: PathBuf,
    path: Option<PathBuf>,
    text: Option<String>,
    name: Option<String>,
    trajectory: bool,
    frame: Option<String>,
    tool: Option<usize>,
    joints: Option<Vec<String>>,
    seed_joints: Option<Vec<f64>>,
    allow_poor: bool,
) -> PyResult<(String, Vec<String>, Vec<String>)> {
    let frame = match frame.as_deref() {
        None => None,
        Some("base") => Some(TargetFrame::Base),
        Some("measurement") => Some(TargetFrame::Measurement),
        Some(f) => {
            return Err(PyValueError::new_err(format!(
                "frame '{f}': 'base' or 'measurement'"
            )))
        }
    };
    let settings = Settings {
        units: InputUnits::SI,
        input: if trajectory {
            Input::Trajectory
        } else {
            Input::Targets
        },
        frame,
        // 0 is the tip link's frame, k ≥ 1 marker k.
        controlled: match tool {
            Some(0) => Controlled::Tip,
            Some(k) => Controlled::Marker(k - 1),
            None => Controlled::Marker(0),
        },
        joints,
        seed: seed_joints,
    };
    guarded(py, || {
        let saved = Saved::read(&calibration).map_err(py_error)?;
        if let Some(why) = saved.poor().filter(|_| !allow_poor) {
            return Err(CalibrationError::new_err(format!(
                "{}: the run judged this calibration poor: {why}; allow_poor=True uses it anyway",
                saved.path.display()
            )));
        }
        let (text, name) = match (path, text) {
            (Some(p), _) => {
                let input = read_text(&p, MAX_MEASUREMENT_BYTES, None).map_err(py_error)?;
                (input.text, p)
            }
            (None, Some(t)) => (t, PathBuf::from(name.unwrap_or_else(|| "<array>".into()))),
            (None, None) => return Err(PyValueError::new_err("give a program: a path or a text")),
        };
        let program = program::compensate(&saved, &text, &name, &settings).map_err(py_error)?;
        let names = saved
            .calibrated
            .model
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let notes = saved
            .findings
            .iter()
            .chain(&program.findings)
            .map(ToString::to_string)
            .collect();
        Ok((program.csv(), notes, names))
    })
}

/// The moving joints of the calibration saved at `calibration`.
#[pyfunction]
fn joint_names(py: Python<'_>, calibration: PathBuf) -> PyResult<Vec<String>> {
    guarded(py, || {
        let saved = Saved::read(&calibration).map_err(py_error)?;
        Ok(saved.file.chain.joints.clone())
    })
}

/// The extension module.
#[pymodule]
fn _robocal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Robot>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(compensate, m)?)?;
    m.add_function(wrap_pyfunction!(joint_names, m)?)?;
    m.add("CalibrationError", m.py().get_type::<CalibrationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
