//! Re-registration of a later campaign: trackers and motion-capture rigs
//! are moved between campaigns, so a validation file recorded on another
//! day sees the robot through another measurement frame (and, when the
//! markers were re-glued, other marker offsets). The robot's calibrated
//! parameters are kept fixed and only those frames are re-fitted on the
//! new campaign's data.
//!
//! The held-out error is cross-validated over the new data, so that the
//! re-fitted frames do not flatter themselves: the poses are split into
//! [`REREGISTER_FOLDS`] folds (leave-one-out below that many poses), and
//! each fold is predicted through frames fitted to the other folds, for the
//! calibrated model ("after") and for the nominal one ("before") alike.

use rayon::prelude::*;
use robocal_model::FrameCoord;

use crate::identify::{identify, IdentifyError, IdentifyOptions};
use crate::measurement::{Frames, MeasurementSetup, Observation};
use crate::problem::{Estimate, Problem, Unknown};
use crate::registration::{initial_frames, register};

use super::folds::{held_out_readings, kfold, HeldOut};

/// Folds of a re-registered validation.
pub const REREGISTER_FOLDS: usize = 10;

/// What a re-registration re-fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reregister {
    /// The measurement frame; the markers kept as calibrated.
    Frame,
    /// The measurement frame and the markers' offsets.
    FrameAndMarkers,
}

impl Reregister {
    /// `frame` or `frame_and_markers`, as configurations write it.
    pub fn as_str(self) -> &'static str {
        match self {
            Reregister::Frame => "frame",
            Reregister::FrameAndMarkers => "frame_and_markers",
        }
    }
}

/// `estimate`'s robot seen on `data` through frames re-fitted to `data`
/// (the model fixed), with the `setup`'s weighting.
pub fn reregistered(
    estimate: &Estimate,
    setup: &MeasurementSetup,
    options: &IdentifyOptions,
    data: &[Observation],
    what: Reregister,
) -> Result<Estimate, IdentifyError> {
    let model = &estimate.model;
    let markers = estimate.frames.markers.len();
    let (start, unknowns) = match what {
        Reregister::FrameAndMarkers => (
            initial_frames(model, data, markers),
            super::frame_unknowns(markers, setup.kind),
        ),
        Reregister::Frame => {
            // The predicted marker points registered to the measured ones.
            let mut ws = robocal_model::Workspace::new(model);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for o in data {
                let tip = robocal_model::tip_pose(model, &o.q, &mut ws);
                for r in &o.readings {
                    a.push((tip * estimate.frames.markers[r.marker]).translation.vector);
                    b.push(r.position);
                }
            }
            let frames = Frames {
                measurement_from_base: register(&a, &b),
                markers: estimate.frames.markers.clone(),
            };
            let unknowns = FrameCoord::ALL.iter().map(|&c| Unknown::Frame(c)).collect();
            (frames, unknowns)
        }
    };
    let problem = Problem {
        start: Estimate {
            model: model.clone(),
            frames: start,
        },
        unknowns,
        setup: setup.clone(),
    };
    // The calibration's solver settings (robust loss, tolerances); no
    // prior: only the frames are fitted.
    let options = IdentifyOptions {
        prior: None,
        ..options.clone()
    };
    let fit = identify(&problem, &[data.to_vec()], &options)?;
    Ok(fit.estimate)
}

/// The held-out readings of `data` predicted by `before` and `after`, each
/// through frames re-fitted to the other folds (see the module
/// documentation).
pub fn reregistered_held_out(
    before: &Estimate,
    after: &Estimate,
    setup: &MeasurementSetup,
    options: &IdentifyOptions,
    data: &[Observation],
    what: Reregister,
) -> Result<Vec<HeldOut>, IdentifyError> {
    let folds = kfold(data.len(), REREGISTER_FOLDS.min(data.len()), 0x7e9);
    let results: Vec<Result<Vec<HeldOut>, IdentifyError>> = folds
        .par_iter()
        .enumerate()
        .map(|(fold, test)| {
            let train: Vec<Observation> = (0..data.len())
                .filter(|i| !test.contains(i))
                .map(|i| data[i].clone())
                .collect();
            let held: Vec<Observation> = test.iter().map(|&i| data[i].clone()).collect();
            let b = reregistered(before, setup, options, &train, what)?;
            let a = reregistered(after, setup, options, &train, what)?;
            Ok(held_out_readings(fold, test, &held, &b, &a))
        })
        .collect();
    let mut out = Vec::new();
    for r in results {
        out.extend(r?);
    }
    Ok(out)
}
