//! Pose planning from configuration text: requests refused before any
//! design with the numbers that decide them, the frames planned at, and a
//! plan of the size asked, chosen from its candidates, by its seed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use robocal_config::fixtures::puma_sim;

use super::*;

fn setup(text: &str) -> Setup {
    robocal_config::fixtures::setup(text).unwrap()
}

fn request(size: PlanSize, candidates: usize, seed: u64) -> PlanRequest {
    PlanRequest {
        size,
        candidates: Some(candidates),
        seed,
    }
}

fn problem(e: PlanError) -> PlanProblem {
    match e {
        PlanError::Request { problem, .. } => *problem,
        other => panic!("{other}"),
    }
}

#[test]
fn requests_that_cannot_be_planned_are_refused_with_their_numbers() {
    let s = setup(&puma_sim());
    // Frames known: the unknowns are the robot's, 3 equations a pose.
    let n = s.parameters().len();
    let least = n.div_ceil(3);
    for count in [0, MAX_CANDIDATES + 1] {
        assert!(matches!(
            problem(check_candidates(&s, count).unwrap_err()),
            PlanProblem::CandidateCount { count: c, max: MAX_CANDIDATES } if c == count
        ));
    }
    match problem(plan(&s, &request(PlanSize::Poses(least - 1), 100, 1)).unwrap_err()) {
        PlanProblem::TooFewPoses {
            poses,
            equations,
            unknowns,
            least: l,
        } => {
            assert_eq!(
                (poses, equations, unknowns, l),
                (least - 1, 3 * (least - 1), n, least)
            );
        }
        other => panic!("{other}"),
    }
    assert!(matches!(
        problem(plan(&s, &request(PlanSize::Poses(MAX_POSES + 1), 100, 1)).unwrap_err()),
        PlanProblem::TooManyPoses { max: MAX_POSES, .. }
    ));
    assert!(matches!(
        problem(plan(&s, &request(PlanSize::Poses(60), 50, 1)).unwrap_err()),
        PlanProblem::FewCandidates {
            poses: 60,
            candidates: 50
        }
    ));
}

#[test]
fn the_plan_linearises_at_the_simulations_frames_or_plan_frame() {
    let s = setup(&puma_sim());
    let frames = plan_frames(&s, &pose_planning::settings(&s).unwrap());
    let sim = &s.simulation().unwrap().frames;
    assert_eq!(frames.measurement_from_base, sim.measurement_from_base);
    assert_eq!(frames.markers, sim.markers);
    let moved = setup(&format!(
        "{}plan: {{frame: {{xyz: 1 2 3, rpy: 0 0 90 deg}}}}\n",
        puma_sim()
    ));
    let frames = plan_frames(&moved, &pose_planning::settings(&moved).unwrap());
    let t = frames.measurement_from_base.translation.vector;
    assert!((t - nalgebra::Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-15);
    let x = frames.measurement_from_base.rotation * nalgebra::Vector3::x();
    assert!((x - nalgebra::Vector3::y()).norm() < 1e-15, "{x}");
    assert_eq!(
        frames.markers, sim.markers,
        "the marker stays the configuration's"
    );
}

#[test]
fn a_plan_has_the_size_asked_from_its_candidates_by_its_seed() {
    let s = setup(&puma_sim());
    let ask = request(PlanSize::Poses(8), 200, 3);
    let prepared = prepare(&s, &ask).unwrap();
    assert_eq!(
        prepared.configurations().len(),
        200,
        "no constraints: every candidate kept"
    );
    assert_eq!(prepared.unknowns, s.parameters());
    let planned = plan(&s, &ask).unwrap();
    assert_eq!(planned.configurations.len(), 8);
    assert_eq!(planned.report.poses, 8);
    for q in &planned.configurations {
        assert!(
            prepared.configurations().contains(q),
            "{q:?} is not a candidate"
        );
        for (v, j) in q.iter().zip(&s.robot.chain.joints) {
            assert!(j.lower.unwrap() <= *v && *v <= j.upper.unwrap());
        }
    }
    let mut distinct = planned.configurations.clone();
    distinct.sort_by(|a, b| a.partial_cmp(b).unwrap());
    distinct.dedup();
    assert_eq!(distinct.len(), 8);
    assert_eq!(
        plan(&s, &ask).unwrap().configurations,
        planned.configurations,
        "deterministic"
    );
    let other = plan(&s, &request(PlanSize::Poses(8), 200, 4)).unwrap();
    assert_ne!(
        other.configurations, planned.configurations,
        "the seed draws other candidates"
    );
    // The poses file has a header of the joints and one row a pose.
    let csv = planned.poses_csv();
    assert!(
        csv.starts_with("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6"),
        "{csv}"
    );
    assert_eq!(
        csv.lines().filter(|l| !l.starts_with('#')).count(),
        9,
        "{csv}"
    );
}

#[test]
fn a_plan_under_a_prior_is_made_for_the_posterior_and_says_so() {
    let s = setup(&puma_sim().replace(
        "identify: [joints.theta, joints.a]}",
        "identify: [joints.theta, joints.a], prior: {length: 1 mm, angle: 1 mrad}}",
    ));
    let planned = plan(&s, &request(PlanSize::Poses(8), 100, 1)).unwrap();
    let p = planned
        .report
        .prior
        .as_ref()
        .expect("plan.json names the prior");
    assert_eq!(
        (p.length_m, p.angle_rad, p.empirical),
        (Some(1e-3), Some(1e-3), false)
    );
    // The posterior σ of every robot parameter is below its prior σ.
    let robot = planned
        .report
        .parameters
        .iter()
        .filter(|q| !q.id.starts_with("frame") && !q.id.starts_with("marker"));
    for q in robot {
        let v = q.sigma_planned.unwrap();
        assert!(v < 1e-3, "{}: {v}", q.id);
    }
    let plain = plan(&setup(&puma_sim()), &request(PlanSize::Poses(8), 100, 1)).unwrap();
    assert!(plain.report.prior.is_none());
}
