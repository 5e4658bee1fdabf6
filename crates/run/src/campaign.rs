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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use robocal_config::{ConfigFile, Setup};
    use robocal_solver::csv::Table;

    use super::*;
    use crate::fixture::repo;

    /// The PUMA measured by `kind` (`position` or `pose`) at the tool
    /// point, two batches of six poses, two deviations; `source` replaces
    /// the simulation (a measurement file) when given. Paths are absolute,
    /// so the set-up may sit in any folder `dir`.
    fn setup(dir: &std::path::Path, kind: &str, source: Option<&str>) -> Setup {
        let orientation = if kind == "pose" {
            ", orientation: 0.1 mrad"
        } else {
            ""
        };
        let simulate = "{simulate: {seed: 4, poses: 6, batches: 2, validation_poses: 0,
              deviations: {joint_1.theta: 3.148 mrad, joint_2.a: 2.5 mm}}}";
        let text = format!(
            "robot: {{urdf: {}}}
parameters: {{identify: [joints.theta, joints.a]}}
measurements:
  type: {kind}
  point: 50 0 100 mm
  frames: known
  noise: {{position: 0.01 mm{orientation}}}
  source: {}
",
            repo("robots/puma560.urdf").display(),
            source.unwrap_or(simulate)
        );
        Setup::new(ConfigFile::parse(&text, &dir.join("t.yaml"), dir).unwrap()).unwrap()
    }

    fn campaign_of(s: &Setup) -> Campaign {
        campaign(s, s.simulation().unwrap())
    }

    #[test]
    fn the_file_has_the_documented_columns_and_every_simulated_pose() {
        let s = setup(&repo("configs"), "position", None);
        let c = campaign_of(&s);
        assert_eq!((c.poses, c.markers), (12, 1));
        let mut table = Table::new(&c.csv).unwrap();
        let header: Vec<&str> = table.header().iter().map(String::as_str).collect();
        assert_eq!(
            header,
            ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "x1", "y1", "z1"]
        );
        // Round trip: the rows are the simulation's observations, batch
        // after batch, every number as it was.
        let sim = s.simulation().unwrap();
        let run = simulate(s.nominal(), &sim.frames, s.setup(), &sim.spec);
        let observations: Vec<_> = run.batches.iter().flatten().collect();
        let rows: Vec<_> = table.rows().map(Result::unwrap).collect();
        assert_eq!(rows.len(), observations.len());
        for (row, o) in rows.iter().zip(observations) {
            let cells: Vec<f64> = (0..9).map(|c| row.text(c).parse().unwrap()).collect();
            assert_eq!(cells[..6], o.q[..]);
            assert_eq!(cells[6..], o.readings[0].position.as_slice()[..]);
        }
    }

    #[test]
    fn the_truth_is_the_configured_robot_noise_and_seed() {
        let s = setup(&repo("configs"), "position", None);
        let t = campaign_of(&s).truth;
        let nominal = |id: &str| s.nominal().get(s.nominal().param_by_id(id).unwrap());
        assert_eq!(t.units, "m, rad");
        assert!(
            (t.parameters["joint_1.theta"] - nominal("joint_1.theta") - 3.148e-3).abs() < 1e-15
        );
        assert!((t.parameters["joint_2.a"] - nominal("joint_2.a") - 2.5e-3).abs() < 1e-15);
        assert_eq!(t.parameters["joint_3.a"], nominal("joint_3.a"));
        assert_eq!(t.parameters.len(), s.nominal().parameters().len());
        assert_eq!(t.markers_in_tip_m.len(), 1);
        let m = t.markers_in_tip_m[0];
        assert!((m[0] - 0.05).abs() < 1e-15 && m[1] == 0.0 && (m[2] - 0.1).abs() < 1e-15);
        assert_eq!(t.base_in_measurement_frame.xyz_m, [0.0; 3]);
        assert_eq!(t.base_in_measurement_frame.rpy_rad, [0.0; 3]);
        assert!((t.noise.position_m - 1e-5).abs() < 1e-20);
        assert_eq!(t.noise.orientation_rad, None);
        assert_eq!(t.seed, 4);
        let json = serde_json::to_value(&t).unwrap();
        assert_eq!(json["seed"], 4);
    }

    #[test]
    fn pose_data_write_each_orientation_as_urdf_angles() {
        let s = setup(&repo("configs"), "pose", None);
        let c = campaign_of(&s);
        assert!((c.truth.noise.orientation_rad.unwrap() - 1e-4).abs() < 1e-18);
        let mut table = Table::new(&c.csv).unwrap();
        assert_eq!(
            table.header()[6..],
            ["x1", "y1", "z1", "phix1", "phiy1", "phiz1"]
        );
        let sim = s.simulation().unwrap();
        let run = simulate(s.nominal(), &sim.frames, s.setup(), &sim.spec);
        let rows: Vec<_> = table.rows().map(Result::unwrap).collect();
        for (row, o) in rows.iter().zip(run.batches.iter().flatten()) {
            let a: Vec<f64> = (9..12).map(|c| row.text(c).parse().unwrap()).collect();
            let r = nalgebra::UnitQuaternion::from_euler_angles(a[0], a[1], a[2]);
            let measured = o.readings[0].orientation.unwrap();
            assert!(r.angle_to(&measured) < 1e-12);
        }
    }

    #[test]
    fn a_campaign_replayed_as_a_file_is_the_same_measurements() {
        let dir = tempfile::tempdir().unwrap();
        let simulated = setup(dir.path(), "position", None);
        let c = campaign_of(&simulated);
        std::fs::write(dir.path().join("m.csv"), &c.csv).unwrap();
        let file = setup(
            dir.path(),
            "position",
            Some("{file: {path: m.csv, units: {length: m, angle: rad}}}"),
        );
        let read = crate::measure::measure(&file);
        let sim = crate::measure::measure(&simulated);
        assert!(read.truth.is_none());
        let (a, b) = (read.all(), sim.all());
        assert_eq!(a.len(), b.len());
        for (r, s) in a.iter().zip(&b) {
            assert_eq!(r.q, s.q);
            assert_eq!(r.readings, s.readings);
        }
    }
}
