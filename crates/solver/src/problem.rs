//! The identification problem: weighted residuals and their Jacobian w.r.t.
//! the selected parameters.
//!
//! For observation k with predicted measured frame (p_k, R_k):
//!
//! ```text
//! e_k = [ (p_meas − p_k) / σ_p ;  log(R_meas · R_kᵀ) / σ_r ]    (pose rows only for pose data)
//! J_k = [  ∂p_k/∂ζ / σ_p       ;  ω_k(ζ) / σ_r           ]
//! ```
//!
//! so that e(ζ + δ) ≈ e(ζ) − J δ (paper eq. 7 with instrument weights), and
//! the Gauss–Newton step solves J δ ≈ e in the least-squares sense (eq. 9).

use nalgebra::{DMatrix, DVector, Point3};
use robocal_model::{parameter_jacobian, KinematicModel, Param, Workspace};

use crate::measurement::{predict, MeasurementKind, MeasurementSetup, Observation};

/// Weighted residuals and Jacobian at one parameter point.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Weighted residuals (dimensionless), m entries.
    pub residuals: DVector<f64>,
    /// Weighted Jacobian, m × selected parameters.
    pub jacobian: DMatrix<f64>,
}

/// Weighted residuals only (cheap: no Jacobian).
pub fn residuals(
    model: &KinematicModel,
    setup: &MeasurementSetup,
    observations: &[Observation],
) -> DVector<f64> {
    let rows = setup.kind.equations();
    let mut ws = Workspace::new(model);
    let mut e = DVector::zeros(rows * observations.len());
    for (k, o) in observations.iter().enumerate() {
        let pose = predict(model, setup, &o.q, &mut ws);
        fill_residual(&mut e, k * rows, setup, o, &pose);
    }
    e
}

fn fill_residual(
    e: &mut DVector<f64>,
    start: usize,
    setup: &MeasurementSetup,
    o: &Observation,
    pose: &nalgebra::Isometry3<f64>,
) {
    let p = (pose * Point3::origin()).coords;
    let dp = (o.position - p) / setup.noise.position_m;
    e.fixed_rows_mut::<3>(start).copy_from(&dp);
    if setup.kind == MeasurementKind::Pose {
        let dr = match &o.orientation {
            Some(r) => (r * pose.rotation.inverse()).scaled_axis() / setup.noise.orientation_rad,
            None => nalgebra::Vector3::zeros(),
        };
        e.fixed_rows_mut::<3>(start + 3).copy_from(&dr);
    }
}

/// Weighted residuals and Jacobian w.r.t. `params` (columns in that order).
pub fn linearize(
    model: &KinematicModel,
    setup: &MeasurementSetup,
    observations: &[Observation],
    params: &[Param],
) -> Linearization {
    let rows = setup.kind.equations();
    let m = rows * observations.len();
    let mut ws = Workspace::new(model);
    let mut full = DMatrix::zeros(6, model.n_params());
    let columns: Vec<Option<usize>> = params.iter().map(|&p| model.param_index(p)).collect();
    let mut e = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, params.len());
    // The marker is rigid on the tip link: its origin's velocity is the
    // point's, its angular velocity the tip's.
    let point = setup.marker.translation.vector;
    for (k, o) in observations.iter().enumerate() {
        parameter_jacobian(model, &o.q, &point, &mut ws, &mut full);
        let pose = predict(model, setup, &o.q, &mut ws);
        fill_residual(&mut e, k * rows, setup, o, &pose);
        for (c, col) in columns.iter().enumerate() {
            let Some(col) = *col else { continue };
            for r in 0..3 {
                jac[(k * rows + r, c)] = full[(r, col)] / setup.noise.position_m;
            }
            if rows == 6 {
                for r in 0..3 {
                    jac[(k * rows + 3 + r, c)] = full[(3 + r, col)] / setup.noise.orientation_rad;
                }
            }
        }
    }
    Linearization {
        residuals: e,
        jacobian: jac,
    }
}
