//! The measurements of a run: a simulated campaign (with its true robot)
//! or a measurement file's rows. The true robot is kept beside the data,
//! not inside it, so that everything downstream works the same on real
//! data and the truth can only be used where a simulation has one.

use robocal_model::KinematicModel;
use robocal_solver::simulate::simulate;
use robocal_solver::{Frames, Observation};

use robocal_config::sources::Source;
use robocal_config::Setup;

/// The true robot of a simulation.
#[derive(Clone, Debug)]
pub struct Truth {
    /// Its kinematic model.
    pub model: KinematicModel,
    /// The true frames between it and the instrument.
    pub frames: Frames,
    /// Noise-free readings of it at fresh validation poses.
    pub validation: Vec<Observation>,
}

/// The measurements a run used.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The data, batch by batch (one batch for a file).
    pub batches: Vec<Vec<Observation>>,
    /// The true robot, when simulated.
    pub truth: Option<Truth>,
}

impl Measured {
    /// Every pose, batch after batch.
    pub fn all(&self) -> Vec<Observation> {
        self.batches.iter().flatten().cloned().collect()
    }
}

/// Simulates the campaign, or takes the file's rows.
pub fn measure(setup: &Setup) -> Measured {
    match &setup.source {
        Source::File(f) => Measured {
            batches: vec![f.data.observations.clone()],
            truth: None,
        },
        Source::Simulated(s) => {
            let sim = simulate(setup.nominal(), &s.frames, setup.setup(), &s.spec);
            Measured {
                batches: sim.batches,
                truth: Some(Truth {
                    model: sim.truth,
                    frames: s.frames.clone(),
                    validation: sim.validation,
                }),
            }
        }
    }
}
