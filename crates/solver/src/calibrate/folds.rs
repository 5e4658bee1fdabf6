//! Validation folds: cross-validation of a [`Calibrator`] whose every
//! fold re-makes every choice, the fold index sets (leave-one-out, k-fold,
//! hold-out), and predictions of held-out readings.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::identify::IdentifyError;
use crate::measurement::Observation;
use crate::problem::Estimate;
use crate::progress::Progress;

use super::{Calibrator, Candidate};

impl Calibrator {
    /// Cross-validation over `folds` (held-out indices into `data`): the
    /// held-out readings predicted by the frames-only fit ("before") and by
    /// the full plan ("after"), each fitted without them; one step of
    /// `progress` a fold.
    pub fn cross_validate(
        &self,
        data: &[Observation],
        folds: &[Vec<usize>],
        progress: &dyn Progress,
    ) -> Result<CrossValidation, IdentifyError> {
        let frames_only = self.frames_only();
        // The folds in parallel, each its own fit; gathered in fold order,
        // and the first failing fold's error, so the outcome does not
        // depend on the threads.
        let fold = |(fold, test): (usize, &Vec<usize>)| {
            let mut held_out = vec![false; data.len()];
            for &i in test {
                held_out[i] = true;
            }
            let train: Vec<Observation> = data
                .iter()
                .zip(&held_out)
                .filter(|(_, &h)| !h)
                .map(|(o, _)| o.clone())
                .collect();
            let held: Vec<Observation> = test.iter().map(|&i| data[i].clone()).collect();
            let train = [train];
            let before = self.baseline_with(&frames_only, &train)?;
            let after = self.fit(&train)?;
            let held_out =
                held_out_readings(fold, test, &held, &before, &after.calibration.estimate);
            progress.advance();
            let chosen = after
                .evidence
                .iter()
                .find(|e| e.chosen)
                .map(|e| e.candidate);
            Ok((held_out, after.model_size, chosen))
        };
        type FoldResult = Result<(Vec<HeldOut>, usize, Option<Candidate>), IdentifyError>;
        let results: Vec<FoldResult> = folds.par_iter().enumerate().map(fold).collect();
        let mut out = CrossValidation::default();
        for result in results {
            let (held_out, size, chosen) = result?;
            out.readings.extend(held_out);
            out.model_sizes.push(size);
            out.candidates.extend(chosen);
        }
        Ok(out)
    }
}

/// One held-out reading of a cross-validation.
#[derive(Clone, Debug, PartialEq)]
pub struct HeldOut {
    /// The fold (0-based) that held it out.
    pub fold: usize,
    /// Index of its pose in the data.
    pub pose: usize,
    /// Index of its marker.
    pub marker: usize,
    /// Measured position (m).
    pub measured: Vector3<f64>,
    /// Predicted by the frames-only fit of the other poses (m).
    pub before: Vector3<f64>,
    /// Predicted by the calibration of the other poses (m).
    pub after: Vector3<f64>,
    /// Its orientation errors, when the reading has an orientation.
    pub orientation: Option<OrientationErrors>,
}

/// A held-out reading's orientation errors (the angle of the rotation
/// between measured and predicted), rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationErrors {
    /// Of the frames-only fit (rad).
    pub before_rad: f64,
    /// Of the calibration (rad).
    pub after_rad: f64,
}

/// The readings of `held` (the poses `poses` of the data, held out by fold
/// `fold`) predicted by `before` and `after`: positions, and orientations
/// where a reading has one.
pub fn held_out_readings(
    fold: usize,
    poses: &[usize],
    held: &[Observation],
    before: &Estimate,
    after: &Estimate,
) -> Vec<HeldOut> {
    let b = predicted_positions(before, held);
    let a = predicted_positions(after, held);
    let ob = reading_orientation_errors(before, held);
    let oa = reading_orientation_errors(after, held);
    let readings = poses
        .iter()
        .zip(held)
        .flat_map(|(&pose, o)| o.readings.iter().map(move |r| (pose, r)));
    readings
        .zip(b.into_iter().zip(a))
        .zip(ob.into_iter().zip(oa))
        .map(|(((pose, r), (before, after)), (ob, oa))| HeldOut {
            fold,
            pose,
            marker: r.marker,
            measured: r.position,
            before,
            after,
            orientation: ob.zip(oa).map(|(before_rad, after_rad)| OrientationErrors {
                before_rad,
                after_rad,
            }),
        })
        .collect()
}

/// Each reading's orientation error (rad) under an estimate, `None` for a
/// reading without an orientation; observation by observation, reading by
/// reading.
pub fn reading_orientation_errors(e: &Estimate, data: &[Observation]) -> Vec<Option<f64>> {
    if !data
        .iter()
        .any(|o| o.readings.iter().any(|r| r.orientation.is_some()))
    {
        return data
            .iter()
            .flat_map(|o| o.readings.iter().map(|_| None))
            .collect();
    }
    per_reading(e, data, |o, r, ws| {
        r.orientation.as_ref().map(|measured| {
            let pose = crate::measurement::predict(&e.model, &e.frames, r.marker, &o.q, ws);
            robocal_model::frame::rotation_distance(measured, &pose.rotation)
        })
    })
}

/// Held-out predictions of a cross-validation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrossValidation {
    /// Every held-out reading, fold by fold.
    pub readings: Vec<HeldOut>,
    /// The number of robot unknowns each fold's model selection kept.
    pub model_sizes: Vec<usize>,
    /// The candidate each fold's evidence selection chose (empty for other selections).
    pub candidates: Vec<Candidate>,
}

impl CrossValidation {
    /// Position errors (m) of the frames-only fits.
    pub fn before_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .map(|r| (r.measured - r.before).norm())
            .collect()
    }

    /// Position errors (m) of the calibrations.
    pub fn after_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .map(|r| (r.measured - r.after).norm())
            .collect()
    }

    /// Orientation errors (rad) of the frames-only fits, of the readings
    /// that have an orientation (none for position data).
    pub fn orientation_before_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .filter_map(|r| r.orientation.map(|o| o.before_rad))
            .collect()
    }

    /// Orientation errors (rad) of the calibrations, likewise.
    pub fn orientation_after_errors(&self) -> Vec<f64> {
        self.readings
            .iter()
            .filter_map(|r| r.orientation.map(|o| o.after_rad))
            .collect()
    }
}

/// Leave-one-out folds.
pub fn loo(n: usize) -> Vec<Vec<usize>> {
    (0..n).map(|i| vec![i]).collect()
}

/// K folds of a seeded random permutation.
pub fn kfold(n: usize, k: usize, seed: u64) -> Vec<Vec<usize>> {
    let order = permutation(n, seed);
    let k = k.clamp(1, n.max(1));
    (0..k)
        .map(|f| order.iter().copied().skip(f).step_by(k).collect())
        .collect()
}

/// One hold-out fold of `fraction` of the poses (at least one).
pub fn holdout(n: usize, fraction: f64, seed: u64) -> Vec<Vec<usize>> {
    let order = permutation(n, seed);
    let count = ((n as f64 * fraction).round() as usize).clamp(1, n.saturating_sub(1).max(1));
    vec![order.into_iter().take(count).collect()]
}

fn permutation(n: usize, seed: u64) -> Vec<usize> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    order
}

/// Position (m) of every reading predicted by an estimate, observation by
/// observation, reading by reading.
pub fn predicted_positions(e: &Estimate, data: &[Observation]) -> Vec<Vector3<f64>> {
    per_reading(e, data, |o, r, ws| {
        crate::measurement::predict_position(&e.model, &e.frames, r.marker, &o.q, ws)
    })
}

/// `f` of every reading of `data` under estimate `e` (in parallel, one
/// workspace a chunk), observation by observation, reading by reading.
fn per_reading<T: Send>(
    e: &Estimate,
    data: &[Observation],
    f: impl Fn(&Observation, &crate::measurement::MarkerReading, &mut robocal_model::Workspace) -> T
        + Sync,
) -> Vec<T> {
    crate::measurement::par_chunks(data, |_, chunk| {
        let mut ws = robocal_model::Workspace::new(&e.model);
        chunk
            .iter()
            .flat_map(|o| o.readings.iter().map(move |r| (o, r)))
            .map(|(o, r)| f(o, r, &mut ws))
            .collect()
    })
}
