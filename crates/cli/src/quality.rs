//! Whether a finished calibration is good enough to use. A calibration is
//! *poor* when any of these holds, and `robocal run` then exits with code 3
//! (writing the report, which says why, but not the calibrated URDF) unless
//! `--allow-poor` is given:
//!
//! - the solver's termination is not `converged`;
//! - the fit does not reach the noise the configuration declares: the
//!   residuals' noise estimate σ̂ (in units of the declared noise) exceeds
//!   max(1.5, √(χ²₀.₉₉₉(ν)/ν)) with ν the residual degrees of freedom, so a
//!   correct model with correctly declared noise is flagged by chance less
//!   than once in a thousand runs even with few equations;
//! - the fit has no redundancy (ν = 0), so nothing checks it;
//! - validation says the calibration generalises badly: validation RMS
//!   above 1.5 × the RMS its covariance predicts (see
//!   [`crate::report::above_prediction`]). A validation RMS merely worse
//!   than before calibration is a warning only: a robot that already
//!   matches its nominal model (a validation RMS of 0 before, in a
//!   simulation) can only gain estimation noise, within the prediction.

use robocal_solver::Termination;

use crate::run_cmd::{Outcome, Run};

/// Exit code of a poor calibration without `--allow-poor`.
pub const POOR_EXIT_CODE: u8 = 3;

/// Factor over the declared noise that a fit may reach before it is poor,
/// whatever the degrees of freedom.
pub const NOISE_FACTOR: f64 = 1.5;

/// The 99.9 % quantile of χ² with `dof` degrees of freedom, by the
/// Wilson–Hilferty approximation (within 4 % for dof ≥ 1, 0.6 % for dof ≥ 10).
pub fn chi2_quantile_999(dof: usize) -> f64 {
    const Z_999: f64 = 3.090_232_306_167_813;
    let k = dof as f64;
    let c = 2.0 / (9.0 * k);
    k * (1.0 - c + Z_999 * c.sqrt()).powi(3)
}

/// Largest acceptable σ̂ (declared-noise units) with `dof` degrees of freedom.
pub fn sigma_limit(dof: usize) -> f64 {
    NOISE_FACTOR.max((chi2_quantile_999(dof) / dof as f64).sqrt())
}

/// Why the calibration is poor; empty when it is good.
pub fn problems(run: &Run, outcome: &Outcome) -> Vec<String> {
    let cal = &outcome.calibration;
    let mut out = Vec::new();
    if cal.termination != Termination::Converged {
        out.push(format!(
            "the solver stopped by `{}`, not `converged` (solver.max_iterations, \
             solver.tolerance, or a model that does not fit the data)",
            cal.termination.as_str()
        ));
    }
    let noise_mm = run.setup.noise.position_m * 1e3;
    if cal.dof == 0 {
        out.push(
            "the fit has no redundancy (as many equations as identified parameters), \
             so nothing checks it against the noise: measure more poses"
                .into(),
        );
    } else if cal.sigma_hat.is_nan() || cal.sigma_hat > sigma_limit(cal.dof) {
        out.push(format!(
            "the fit does not reach the declared noise: the residuals are {:.2} × \
             measurements.noise ({noise_mm} mm per coordinate), above the {:.2} × a \
             correct model reaches with {} degrees of freedom (noise {:.4} mm per \
             coordinate estimated); check the noise setting, the data, or the \
             parameters identified",
            cal.sigma_hat,
            sigma_limit(cal.dof),
            cal.dof,
            cal.sigma_hat * noise_mm
        ));
    }
    out.extend(crate::report::above_prediction(outcome));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_quantile_matches_tables() {
        // χ²₀.₉₉₉ from standard tables (NIST/SEMATECH e-Handbook 1.3.6.7.4).
        for (dof, table) in [
            (1, 10.828),
            (5, 20.515),
            (10, 29.588),
            (30, 59.703),
            (100, 149.449),
        ] {
            let q = chi2_quantile_999(dof);
            let tol = if dof >= 10 { 0.006 } else { 0.04 };
            assert!((q / table - 1.0).abs() < tol, "dof {dof}: {q} vs {table}");
        }
        assert!((sigma_limit(5) - (20.515_f64 / 5.0).sqrt()).abs() < 0.05);
        assert_eq!(sigma_limit(1000), NOISE_FACTOR);
    }
}
