//! A simulated campaign written as a measurement file, and its truth. The
//! file has the layout `measurements.source.file` reads, so a simulated
//! campaign can be replayed as a file-based run: the way to test the file
//! path (unknown frames, marker offsets) against a known truth.

use robocal_common::text::{number, CsvText};
use robocal_config::sources::Simulated;
use robocal_config::Setup;
use robocal_saved::records::PoseReport;
use robocal_solver::simulate::simulate;
use robocal_solver::MeasurementKind;
use serde::Serialize;

/// The truth behind a simulated campaign (FILE.truth.json).
#[derive(Clone, Debug, Serialize)]
pub struct CampaignTruth {
    /// "m, rad".
    pub units: &'static str,
    /// Every parameter of the true robot, by id.
    pub parameters: std::collections::BTreeMap<String, f64>,
    /// The base link's pose in the measurement frame.
    pub base_in_measurement_frame: PoseReport,
    /// Each marker's position on the tip link, m.
    pub markers_in_tip_m: Vec<[f64; 3]>,
    /// The noise.
    pub noise: Noise,
    /// The seed.
    pub seed: u64,
}

/// The simulated noise.
#[derive(Clone, Debug, Serialize)]
pub struct Noise {
    /// σ per position axis, m.
    pub position_m: f64,
    /// σ per orientation axis, rad (pose data).
    pub orientation_rad: Option<f64>,
}

/// A campaign: the measurement file's text and its truth.
#[derive(Clone, Debug)]
pub struct Campaign {
    /// The CSV: joint columns (rad, m), then for each marker k
    /// `x<k>,y<k>,z<k>` (m) and, for pose data, `phix<k>,phiy<k>,phiz<k>`
    /// (rad), one row a pose, every batch in order.
    pub csv: String,
    /// Poses written.
    pub poses: usize,
    /// Markers a pose.
    pub markers: usize,
    /// The truth.
    pub truth: CampaignTruth,
}

/// The campaign `sim` of `setup`, as a measurement file.
pub fn campaign(setup: &Setup, sim: &Simulated) -> Campaign {
    let nominal = setup.nominal();
    let setup = setup.setup();
    let run = simulate(nominal, &sim.frames, setup, &sim.spec);
    let pose = setup.kind == MeasurementKind::Pose;
    let mut header: Vec<String> = nominal
        .joint_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    for k in 1..=sim.frames.markers.len() {
        header.extend(["x", "y", "z"].iter().map(|c| format!("{c}{k}")));
        if pose {
            header.extend(["phix", "phiy", "phiz"].iter().map(|c| format!("{c}{k}")));
        }
    }
    let mut csv = CsvText::new();
    csv.record(&header);
    for o in run.batches.iter().flatten() {
        let mut cells: Vec<String> = o.q.iter().map(|&v| number(v)).collect();
        for r in &o.readings {
            cells.extend(r.position.iter().map(|&v| number(v)));
            if pose {
                let rpy = robocal_model::frame::rotation_rpy(&r.orientation.unwrap_or_default());
                cells.extend(rpy.iter().map(|&v| number(v)));
            }
        }
        csv.record(&cells);
    }
    let csv = csv.finish();
    let truth = CampaignTruth {
        units: "m, rad",
        parameters: run
            .truth
            .parameters()
            .into_iter()
            .map(|p| (run.truth.param_id(p), run.truth.get(p)))
            .collect(),
        base_in_measurement_frame: PoseReport::of(&sim.frames.measurement_from_base),
        markers_in_tip_m: sim
            .frames
            .markers
            .iter()
            .map(|m| m.translation.vector.into())
            .collect(),
        noise: Noise {
            position_m: setup.noise.position_m,
            orientation_rad: pose.then_some(setup.noise.orientation_rad),
        },
        seed: sim.spec.seed,
    };
    Campaign {
        csv,
        poses: run.batches.iter().map(Vec::len).sum(),
        markers: sim.frames.markers.len(),
        truth,
    }
}
