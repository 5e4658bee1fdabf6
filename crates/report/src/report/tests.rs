//! The report of a run against the run itself and second routes: the
//! covariance's diagonal against each parameter's σ, the residual degrees
//! of freedom against the equations and estimated parameters counted, the
//! input hashes against the files' bytes, JSON read back as written, and
//! the saved calibration against the report it sits beside.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use robocal_common::sha256_hex;
use robocal_saved::records::SourceReport;
use robocal_solver::Status;

use super::*;
use crate::fixture::{puma_tool, repo, ur10};

fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(repo(name)).unwrap()
}

#[test]
fn the_report_restates_the_run_by_id() {
    let (setup, judged) = puma_tool();
    let r = Report::new(setup, judged);
    let cal = &judged.outcome.fit.calibration;
    assert_eq!(r.parameters.len(), cal.parameters.len());
    for (row, p) in r.parameters.iter().zip(&cal.parameters) {
        assert_eq!(row.id, p.id);
        assert_eq!(row.estimate.to_bits(), p.estimate.to_bits(), "{}", p.id);
        assert!(
            row.truth.is_some(),
            "{}: a simulation knows its truth",
            p.id
        );
    }
    // 4 cumulative batches of 10 poses: the last fit has 40, 3 equations each.
    let estimated = r
        .parameters
        .iter()
        .filter(|p| p.status != Status::Unidentifiable)
        .count();
    assert_eq!(r.fit.poses, 40);
    assert_eq!(r.residual_dof, 3 * 40 - estimated);
    assert_eq!(r.identifiability.rank, estimated);
    // σ of each estimate is the root of its covariance diagonal.
    let c = r.covariance.as_ref().unwrap();
    assert_eq!(c.ids.len(), estimated);
    for (i, id) in c.ids.iter().enumerate() {
        let sd = r.parameter(id).unwrap().std.unwrap();
        assert!((c.matrix[i][i].sqrt() - sd).abs() <= 1e-12 * sd, "{id}");
        for j in 0..c.ids.len() {
            assert_eq!(c.matrix[i][j], c.matrix[j][i]);
        }
    }
    let sigma = r.sigma_hat.unwrap();
    assert!((r.noise_estimate.position_m.unwrap() - sigma * 1e-5).abs() < 1e-18);
    assert_eq!(
        r.inputs.config.sha256,
        sha256_hex(&bytes("configs/puma-tool.yaml"))
    );
    assert_eq!(
        r.inputs.urdf.sha256,
        sha256_hex(&bytes("robots/puma560.urdf"))
    );
    assert_eq!(r.quality.poor, !judged.problems.is_empty());
    assert!(!r.frames.estimated);
    assert_eq!(r.chain.joints.len(), 6);
}

#[test]
fn a_measurement_file_is_described_with_its_hash_and_markers() {
    let (setup, judged) = ur10();
    let r = Report::new(setup, judged);
    let csv = "tests/data/mocap/ur10_measurements.csv";
    match &r.measurement.source {
        SourceReport::File {
            sha256,
            rows,
            markers,
            ..
        } => {
            assert_eq!(*sha256, sha256_hex(&bytes(csv)));
            assert_eq!(*rows, 23);
            assert_eq!(markers, &[1]);
        }
        other => panic!("{other:?}"),
    }
    assert!(r.frames.estimated);
    assert_eq!(r.frames.marker_numbers, [1]);
    assert!(r.parameter("frame.x").is_some() && r.parameter("marker1.rz").is_some());
    assert!(
        r.parameters.iter().all(|p| p.truth.is_none()),
        "real data have no truth"
    );
    // Pose data: the orientation noise is estimated too, from its own
    // residuals: its ratio to the declared 10 mrad is σ̂ times the weight
    // the fit settled on (the variance components' fixed point).
    let sigma = r.sigma_hat.unwrap();
    let o = r
        .noise_estimate
        .kinds
        .iter()
        .find(|k| k.kind == robocal_solver::identify::components::NoiseKind::Orientation)
        .unwrap();
    assert!((r.noise_estimate.orientation_rad.unwrap() - o.ratio.unwrap() * 10e-3).abs() < 1e-15);
    assert_eq!(o.declared, 10e-3);
    assert!(o.ratio.unwrap() > 0.0 && sigma > 0.0);
}

#[test]
fn the_report_reads_back_as_it_was_written() {
    for (setup, judged) in [puma_tool(), ur10()] {
        let r = Report::new(setup, judged);
        let back: Report = serde_json::from_str(&r.to_json()).unwrap();
        assert_eq!(back, r);
        assert_eq!(back.to_json(), r.to_json());
    }
}

#[test]
fn the_saved_calibration_restates_the_report() {
    for (setup, judged) in [puma_tool(), ur10()] {
        let r = Report::new(setup, judged);
        let c = crate::calibration_file(setup, judged);
        assert_eq!(c.schema_version, robocal_saved::file::SCHEMA_VERSION);
        let rows: Vec<_> = r.parameters.iter().map(|p| p.parameter.clone()).collect();
        assert_eq!(c.parameters, rows);
        assert_eq!(Some(&c.models), r.models.as_ref());
        assert_eq!(c.chain, r.chain);
        assert_eq!(c.covariance, r.covariance);
        assert_eq!(c.quality, r.quality);
        assert_eq!(c.frames_estimated, r.frames.estimated);
        assert_eq!(c.marker_numbers, r.frames.marker_numbers);
        assert_eq!(c.inputs.config, r.inputs.config);
    }
}

/// With identified base and tool transforms, the physical frames compose
/// them with the measurement frame and the marker: the drawn robot seen
/// through them predicts what the calibrated one does (a second route,
/// through the nominal model's own FK).
#[test]
fn physical_frames_compose_the_identified_base_and_tool() {
    use robocal_model::{tip_pose, Workspace, XyzRpy};
    let (setup, judged) = puma_tool();
    let mut judged = judged.clone();
    let nominal = setup.nominal().clone();
    let cal = &mut judged.outcome.fit.calibration;
    cal.estimate.model = nominal.clone();
    cal.estimate.model.base = XyzRpy {
        xyz: [0.004, -0.002, 0.03],
        rpy: [0.01, -0.02, 0.3],
    };
    cal.estimate.model.tool = XyzRpy {
        xyz: [0.0, 0.0, 0.034],
        rpy: [0.0, 0.05, 0.0],
    };
    let r = Report::new(setup, &judged);
    let pose = |p: &PoseReport| {
        XyzRpy {
            xyz: p.xyz_m,
            rpy: p.rpy_rad,
        }
        .to_isometry()
    };
    let base = pose(
        r.frames
            .physical_base_in_measurement_frame
            .as_ref()
            .unwrap(),
    );
    let marker = pose(&r.frames.physical_markers_in_tip[0]);
    let cal = &judged.outcome.fit.calibration;
    let mut ws = Workspace::new(&nominal);
    for q in [
        [0.1, -0.4, 0.3, 0.2, -0.5, 0.7],
        [1.0, 0.2, -0.6, -1.1, 0.4, 0.0],
    ] {
        let drawn = base * tip_pose(&nominal, &q, &mut ws) * marker;
        let calibrated = robocal_solver::measurement::predict(
            &cal.estimate.model,
            &cal.estimate.frames,
            0,
            &q,
            &mut Workspace::new(&cal.estimate.model),
        );
        assert!((drawn.translation.vector - calibrated.translation.vector).norm() < 1e-12);
        assert!(drawn.rotation.angle_to(&calibrated.rotation) < 1e-12);
    }
    // The marker physically sits 34 mm further out than its offset says.
    let offset = r.frames.markers_in_tip[0].xyz_m;
    let physical = r.frames.physical_markers_in_tip[0].xyz_m;
    assert!(physical != offset);
}
