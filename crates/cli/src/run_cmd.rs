//! `robocal run`: the whole calibration described by a configuration file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robocal_model::export::{calibrated_urdf, non_exportable};
use robocal_model::{urdf, KinematicModel, Param, RowParam, SerialChain};
use robocal_solver::compensate::{compensate, target_error, IkOptions, Target};
use robocal_solver::identify::describe_unidentified;
use robocal_solver::measurement::{position_errors, rms_max};
use robocal_solver::simulate::{simulate, RandomDeviations, Simulation, SimulationSpec};
use robocal_solver::{
    identify, Calibration, Estimate, ExpectedSize, Frames, IdentifyOptions, MeasurementKind,
    MeasurementSetup, Method, Noise, Problem, Scheme, Select, Status, Unknown,
};

use crate::config::{self, Config, KindConfig, SourceConfig};
use crate::units::Dimension;
use crate::{FailExt, Failure};

/// Arguments of `robocal run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Configuration file (YAML; see configs/README.md).
    config: PathBuf,
    /// Output folder (default: the config's output.dir, else `out/<config name>`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Everything a run decided and computed.
pub struct Run {
    /// The configuration as read.
    pub config: Config,
    /// Folder of the configuration file.
    pub config_dir: PathBuf,
    /// URDF path and text.
    pub urdf_path: PathBuf,
    /// The URDF text.
    pub urdf_text: String,
    /// The parsed tree.
    pub tree: robocal_model::RobotTree,
    /// The chain calibrated.
    pub chain: SerialChain,
    /// Its nominal model.
    pub nominal: KinematicModel,
    /// Unknowns to identify, canonical order.
    pub params: Vec<Unknown>,
    /// Notes for the user (parameters left out, ...).
    pub notes: Vec<String>,
    /// The measurement setup.
    pub setup: MeasurementSetup,
    /// The frames between robot and instrument: the truth of a simulation
    /// and the start of identification.
    pub frames: Frames,
    /// Simulation specification.
    pub spec: SimulationSpec,
    /// Identification options.
    pub options: IdentifyOptions,
}

fn param_set(model: &KinematicModel, word: &str) -> Result<Vec<Param>, String> {
    let all = model.parameters();
    let row = |p: RowParam| -> Vec<Param> {
        all.iter()
            .copied()
            .filter(|q| matches!(q, Param::Row(_, r) if *r == p))
            .collect()
    };
    Ok(match word {
        "all" | "complete" => all,
        "base" => all.iter().copied().filter(|p| matches!(p, Param::Base(_))).collect(),
        "tool" => all.iter().copied().filter(|p| matches!(p, Param::Tool(_))).collect(),
        "joints" => all.iter().copied().filter(|p| matches!(p, Param::Row(..))).collect(),
        "joints.theta" => row(RowParam::Theta),
        "joints.d" => row(RowParam::D),
        "joints.a" => row(RowParam::A),
        "joints.alpha" => row(RowParam::Alpha),
        "joints.beta" => row(RowParam::Beta),
        id => vec![model.param_by_id(id).map_err(|e| {
            format!("{e} (shorthands: all, base, tool, joints, joints.theta, joints.d, joints.a, joints.alpha, joints.beta)")
        })?],
    })
}

fn is_shorthand(word: &str) -> bool {
    matches!(
        word,
        "all"
            | "complete"
            | "base"
            | "tool"
            | "joints"
            | "joints.theta"
            | "joints.d"
            | "joints.a"
            | "joints.alpha"
            | "joints.beta"
    )
}

/// Reads the configuration and everything it names; no computation yet.
pub fn prepare(config_path: &Path) -> anyhow::Result<Run> {
    let (config, config_dir) = config::load(config_path)?;
    let cfg = config_path.display();
    let urdf_path = config_dir.join(&config.robot.urdf);
    let bytes = std::fs::read(&urdf_path)
        .with_context(|| format!("{cfg}: robot.urdf: cannot read {}", urdf_path.display()))?;
    let tree = urdf::parse_bytes(&bytes).with_context(|| format!("{}", urdf_path.display()))?;
    let urdf_text = String::from_utf8_lossy(&bytes).into_owned();
    let chain = SerialChain::from_tree(
        &tree,
        config.robot.base.as_deref(),
        config.robot.tip.as_deref(),
    )
    .with_context(|| format!("{}", urdf_path.display()))?;
    let nominal = KinematicModel::from_chain(&chain);

    // Parameters: the union of `identify`, minus `exclude`, canonical order.
    let mut notes = Vec::new();
    let blocked: BTreeSet<Param> = non_exportable(&chain, &nominal).into_iter().collect();
    let mut chosen = BTreeSet::new();
    for word in &config.parameters.identify {
        let set =
            param_set(&nominal, word).map_err(|e| anyhow!("{cfg}: parameters.identify: {e}"))?;
        for p in set {
            if blocked.contains(&p) {
                if !is_shorthand(word) {
                    bail!(
                        "{cfg}: parameters.identify: {} cannot be written to the calibrated URDF: the tip link '{}' is the child of moving joint '{}'; choose a tip link below a fixed joint",
                        nominal.param_id(p),
                        chain.tip_link,
                        chain.path.last().cloned().unwrap_or_default()
                    );
                }
                continue;
            }
            chosen.insert(p);
        }
    }
    let left_out: Vec<String> = blocked
        .iter()
        .filter(|p| {
            config
                .parameters
                .identify
                .iter()
                .any(|w| is_shorthand(w) && param_set(&nominal, w).is_ok_and(|s| s.contains(p)))
        })
        .map(|&p| nominal.param_id(p))
        .collect();
    if !left_out.is_empty() {
        notes.push(format!(
            "left out {}: the tip link '{}' is the child of the last moving joint, so the calibrated URDF could not hold them",
            left_out.join(", "),
            chain.tip_link
        ));
    }
    for word in &config.parameters.exclude {
        let set =
            param_set(&nominal, word).map_err(|e| anyhow!("{cfg}: parameters.exclude: {e}"))?;
        for p in set {
            chosen.remove(&p);
        }
    }
    let order = nominal.parameters();
    let params: Vec<Param> = order
        .iter()
        .copied()
        .filter(|p| chosen.contains(p))
        .collect();
    let unknowns: Vec<Unknown> = params.iter().map(|&p| Unknown::Model(p)).collect();
    if params.is_empty() {
        bail!("{cfg}: parameters.identify: no parameter selected");
    }

    // Measurement setup.
    let m = &config.measurements;
    let point = match &m.point {
        Some(v) => v.get(Dimension::Length, &format!("{cfg}: measurements.point"))?,
        None => [0.0; 3],
    };
    let position_m = m.noise.position.get(
        Dimension::Length,
        &format!("{cfg}: measurements.noise.position"),
    )?;
    if position_m <= 0.0 {
        bail!("{cfg}: measurements.noise.position must be positive, got {} (a noise-free instrument does not exist; use e.g. 0.01 mm)", m.noise.position.written);
    }
    let kind = match m.kind {
        KindConfig::Position => MeasurementKind::Position,
        KindConfig::Pose => MeasurementKind::Pose,
    };
    let orientation_rad = match (&m.noise.orientation, kind) {
        (Some(q), _) => {
            let v = q.get(
                Dimension::Angle,
                &format!("{cfg}: measurements.noise.orientation"),
            )?;
            if v <= 0.0 {
                bail!(
                    "{cfg}: measurements.noise.orientation must be positive, got {}",
                    q.written
                );
            }
            v
        }
        (None, MeasurementKind::Pose) => {
            bail!("{cfg}: measurements.noise.orientation is required for pose measurements")
        }
        (None, MeasurementKind::Position) => 1.0,
    };
    let setup = MeasurementSetup {
        kind,
        noise: Noise {
            position_m,
            orientation_rad,
        },
    };
    let frames = Frames::single_point(Vector3::new(point[0], point[1], point[2]));

    // Simulation.
    let SourceConfig {
        simulate: Some(sim),
    } = &m.source
    else {
        bail!("{cfg}: measurements.source: give one source, `simulate:`");
    };
    if sim.poses == 0 || sim.batches == 0 {
        bail!("{cfg}: measurements.source.simulate: poses and batches must be at least 1 (got {} poses, {} batches)", sim.poses, sim.batches);
    }
    let mut deviations = Vec::new();
    for (id, q) in &sim.deviations {
        let p = nominal
            .param_by_id(id)
            .map_err(|e| anyhow!("{cfg}: measurements.source.simulate.deviations: {e}"))?;
        let dim = if p.is_angle() {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        deviations.push((p, q.get(dim, &format!("{cfg}: deviation of {id}"))?));
    }
    let random = match &sim.random {
        Some(r) => {
            let params = match &r.parameters {
                Some(words) => {
                    let mut out = Vec::new();
                    for w in words {
                        out.extend(
                            param_set(&nominal, w)
                                .map_err(|e| anyhow!("{cfg}: simulate.random.parameters: {e}"))?,
                        );
                    }
                    out
                }
                None => params.clone(),
            };
            Some(RandomDeviations {
                params,
                length_m: r
                    .length
                    .get(Dimension::Length, &format!("{cfg}: simulate.random.length"))?,
                angle_rad: r
                    .angle
                    .get(Dimension::Angle, &format!("{cfg}: simulate.random.angle"))?,
            })
        }
        None => None,
    };
    let spec = SimulationSpec {
        deviations,
        random,
        seed: sim.seed,
        noise_seed: None,
        batches: sim.batches,
        poses_per_batch: sim.poses,
        validation_poses: sim.validation_poses,
    };

    // Solver.
    let s = &config.solver;
    let mut options = IdentifyOptions {
        method: match s.method {
            config::MethodConfig::GaussNewton => Method::GaussNewton,
            config::MethodConfig::LevenbergMarquardt => Method::LevenbergMarquardt,
        },
        select: match s.select {
            config::SelectConfig::Auto => Select::Auto,
            config::SelectConfig::Strict => Select::Strict,
        },
        scheme: match sim.fit {
            config::FitConfig::Cumulative => Scheme::Cumulative,
            config::FitConfig::Newest => Scheme::Newest,
        },
        ..IdentifyOptions::default()
    };
    if let Some(v) = s.max_iterations {
        if v == 0 {
            bail!("{cfg}: solver.max_iterations must be at least 1");
        }
        options.max_iterations = v;
    }
    for (name, value, slot) in [
        ("tolerance", s.tolerance, &mut options.tolerance),
        (
            "rank_tolerance",
            s.rank_tolerance,
            &mut options.rank_tolerance,
        ),
        ("weak_ratio", s.weak_ratio, &mut options.weak_ratio),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > 0.0) {
                bail!("{cfg}: solver.{name} must be a positive number, got {v}");
            }
            *slot = v;
        }
    }
    if let Some(e) = &s.expected {
        options.expected = ExpectedSize {
            length_m: e
                .length
                .get(Dimension::Length, &format!("{cfg}: solver.expected.length"))?,
            angle_rad: e
                .angle
                .get(Dimension::Angle, &format!("{cfg}: solver.expected.angle"))?,
        };
        if options.expected.length_m <= 0.0 || options.expected.angle_rad <= 0.0 {
            bail!("{cfg}: solver.expected sizes must be positive");
        }
    }
    if options.scheme == Scheme::Newest
        && sim.batches > 1
        && sim.poses * kind.equations() < params.len()
    {
        bail!(
            "{cfg}: fit: newest uses one batch of {} poses ({} equations) for {} parameters: use at least {} poses per batch",
            sim.poses,
            sim.poses * kind.equations(),
            unknowns.len(),
            unknowns.len().div_ceil(kind.equations())
        );
    }
    Ok(Run {
        config,
        config_dir,
        urdf_path,
        urdf_text,
        tree,
        chain,
        nominal,
        params: unknowns,
        notes,
        setup,
        frames,
        spec,
        options,
    })
}

impl Run {
    /// The identification problem: start at the nominal model and known frames.
    pub fn problem(&self) -> Problem {
        Problem {
            start: Estimate {
                model: self.nominal.clone(),
                frames: self.frames.clone(),
            },
            unknowns: self.params.clone(),
            setup: self.setup.clone(),
        }
    }

    /// The controlled point for compensation: the first marker.
    pub fn marker(&self) -> Isometry3<f64> {
        self.frames
            .markers
            .first()
            .copied()
            .unwrap_or_else(Isometry3::identity)
    }
}

/// Compensation targets and joints, resolved against the model.
fn compensation_plan(run: &Run, cfg: &str) -> anyhow::Result<(Vec<Target>, Vec<usize>)> {
    let Some(c) = &run.config.compensation else {
        return Ok((Vec::new(), Vec::new()));
    };
    let names = run.nominal.joint_names();
    let joints = match &c.joints {
        Some(list) => list
            .iter()
            .map(|j| {
                names.iter().position(|n| n == j).ok_or_else(|| {
                    anyhow!(
                        "{cfg}: compensation.joints: '{j}' is not a moving joint of the chain ({})",
                        names.join(", ")
                    )
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()?,
        None => (0..names.len()).collect(),
    };
    let mut targets = Vec::new();
    for (i, t) in c.targets.iter().enumerate() {
        let p = t.position.get(
            Dimension::Length,
            &format!("{cfg}: compensation.targets[{i}].position"),
        )?;
        let p = Vector3::new(p[0], p[1], p[2]);
        targets.push(match &t.rpy {
            Some(rpy) => {
                let r = rpy.get(
                    Dimension::Angle,
                    &format!("{cfg}: compensation.targets[{i}].rpy"),
                )?;
                Target::Pose(Isometry3::from_parts(
                    Translation3::from(p),
                    UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
                ))
            }
            None => Target::Position(p),
        });
    }
    Ok((targets, joints))
}

/// One compensated target, with errors on the true robot.
pub struct TargetResult {
    /// The target.
    pub target: Target,
    /// Joint corrections (rad, m), every joint.
    pub correction: Vec<f64>,
    /// Error (m, rad) of the true robot at the nominal IK solution.
    pub before: (f64, f64),
    /// Error (m, rad) of the true robot at the corrected joints.
    pub after: (f64, f64),
    /// Remaining error (m) of the identified model.
    pub residual_m: f64,
}

/// What a run produced.
pub struct Outcome {
    /// The simulated campaign.
    pub simulation: Simulation,
    /// The calibration.
    pub calibration: Calibration,
    /// Compensation results.
    pub compensation: Vec<TargetResult>,
    /// Joints used for compensation.
    pub compensation_joints: Vec<usize>,
    /// The calibrated URDF text.
    pub calibrated_urdf: String,
    /// Seconds spent identifying.
    pub identify_s: f64,
}

/// Simulates, identifies, compensates and exports.
pub fn execute(run: &Run, cfg: &str) -> Result<Outcome, Failure> {
    let (targets, joints) = compensation_plan(run, cfg).input()?;
    let simulation = simulate(&run.nominal, &run.frames, &run.setup, &run.spec);
    let t0 = Instant::now();
    let calibration =
        identify(&run.problem(), &simulation.batches, &run.options).map_err(|e| match e {
            robocal_solver::IdentifyError::TooFewEquations { .. }
            | robocal_solver::IdentifyError::NoParameters => Failure::input(anyhow!("{cfg}: {e}")),
            e => Failure::calibration(anyhow!("{cfg}: calibration failed: {e}")),
        })?;
    let identify_s = t0.elapsed().as_secs_f64();
    let marker = run.marker();
    let mut compensation = Vec::new();
    for target in &targets {
        let c = compensate(
            &run.nominal,
            &calibration.model,
            &marker,
            target,
            &joints,
            &IkOptions::default(),
        )
        .map_err(|e| {
            let t = target.position() * 1e3;
            Failure::calibration(anyhow!(
                "{cfg}: compensation target ({:.3}, {:.3}, {:.3}) mm: {e}",
                t.x,
                t.y,
                t.z
            ))
        })?;
        compensation.push(TargetResult {
            target: *target,
            correction: c.correction(),
            before: target_error(&simulation.truth, &marker, target, &c.q_nominal),
            after: target_error(&simulation.truth, &marker, target, &c.q_corrected),
            residual_m: c.residual_m,
        });
    }
    let calibrated_urdf = calibrated_urdf(
        &run.urdf_text,
        &run.tree,
        &run.chain,
        &run.nominal,
        &calibration.model,
    )
    .map_err(|e| Failure::calibration(anyhow!("{}: {e}", run.urdf_path.display())))?;
    Ok(Outcome {
        simulation,
        calibration,
        compensation,
        compensation_joints: joints,
        calibrated_urdf,
        identify_s,
    })
}

/// Runs `robocal run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let t0 = Instant::now();
    let cfg = args.config.display().to_string();
    let run = prepare(&args.config).input()?;
    let outcome = execute(&run, &cfg)?;
    let out_dir = match (&args.out, &run.config.output.dir) {
        (Some(d), _) => d.clone(),
        (None, Some(d)) => run.config_dir.join(d),
        (None, None) => PathBuf::from("out").join(
            args.config
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into()),
        ),
    };
    let report_path = out_dir.join(
        run.config
            .output
            .report
            .clone()
            .unwrap_or_else(|| "report.json".into()),
    );
    let urdf_name = run
        .config
        .output
        .urdf
        .clone()
        .unwrap_or_else(|| format!("{}_calibrated.urdf", run.chain.robot));
    let urdf_out = out_dir.join(urdf_name);
    for (out, what) in [(&report_path, "report"), (&urdf_out, "calibrated URDF")] {
        for input in [&args.config, &run.urdf_path] {
            if files_collide(out, input) {
                return Err(Failure::input(anyhow!(
                    "the {what} would be written to {}, which is an input file; choose another --out",
                    out.display()
                )));
            }
        }
    }
    let total_s = t0.elapsed().as_secs_f64();
    let report = crate::report::report(&run, &outcome, &urdf_out, total_s);
    let mut json =
        serde_json::to_string_pretty(&report).map_err(|e| Failure::calibration(e.into()))?;
    json.push('\n');
    crate::files::write_all_atomic(&[
        (
            urdf_out.clone(),
            outcome.calibrated_urdf.clone().into_bytes(),
        ),
        (report_path.clone(), json.into_bytes()),
    ])
    .input()?;
    print!(
        "{}",
        crate::report::summary(&run, &outcome, &[&report_path, &urdf_out])
    );
    Ok(())
}

fn files_collide(out: &Path, input: &Path) -> bool {
    crate::files::same_file(out, input)
        || (out.file_name() == input.file_name()
            && out.parent().zip(input.parent()).is_some_and(|(a, b)| {
                crate::files::same_file(
                    if a.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        a
                    },
                    if b.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        b
                    },
                )
            }))
}

/// Ids of parameters with `status`.
pub fn ids_with(run: &Run, cal: &Calibration, status: Status) -> Vec<String> {
    cal.params
        .iter()
        .zip(&cal.status)
        .filter(|(_, s)| **s == status)
        .map(|(&u, _)| u.id(&run.nominal))
        .collect()
}

/// Descriptions of unidentifiable parameters.
pub fn unidentified_details(run: &Run, cal: &Calibration) -> Vec<String> {
    cal.identifiability
        .unidentified
        .iter()
        .map(|u| describe_unidentified(&run.nominal, &cal.params, u))
        .collect()
}

/// Fit and validation position errors (m): (fit before, fit after, validation before, validation after).
pub fn error_sets(run: &Run, outcome: &Outcome) -> [Vec<f64>; 4] {
    let fitted: Vec<_> = match run.options.scheme {
        Scheme::Cumulative => outcome
            .simulation
            .batches
            .iter()
            .flatten()
            .cloned()
            .collect(),
        Scheme::Newest => outcome
            .simulation
            .batches
            .last()
            .cloned()
            .unwrap_or_default(),
    };
    let v = &outcome.simulation.validation;
    let after = &outcome.calibration.estimate;
    [
        position_errors(&run.nominal, &run.frames, &fitted),
        position_errors(&after.model, &after.frames, &fitted),
        position_errors(&run.nominal, &run.frames, v),
        position_errors(&after.model, &after.frames, v),
    ]
}

/// The paper's stopping rule (dζ < tolerance in mm and mrad), applied to the
/// parameters that end identifiable and not weak.
pub struct PaperCheck {
    /// Largest step (mm or mrad) of those parameters, per iteration.
    pub steps: Vec<f64>,
    /// The tolerance (mm, mrad).
    pub tolerance: f64,
    /// First 1-based iteration whose step is below the tolerance.
    pub first_below: Option<usize>,
    /// Largest step at the last batch iteration.
    pub last_batch_step: f64,
}

/// The paper's rule, for multi-batch campaigns.
pub fn paper_check(run: &Run, cal: &Calibration) -> Option<PaperCheck> {
    let n = run.spec.batches;
    if n < 2 {
        return None;
    }
    let tolerance = run.config.solver.paper_tolerance.unwrap_or(0.01);
    let steps: Vec<f64> = cal
        .iterations
        .iter()
        .map(|it| {
            it.step
                .iter()
                .zip(&cal.status)
                .filter(|(_, s)| **s == Status::Identifiable)
                .map(|(d, _)| d.abs() * 1e3)
                .fold(0.0, f64::max)
        })
        .collect();
    let last_batch = cal.iterations.iter().rposition(|i| i.batch == Some(n))?;
    Some(PaperCheck {
        first_below: steps.iter().position(|&s| s < tolerance).map(|k| k + 1),
        last_batch_step: steps[last_batch],
        steps,
        tolerance,
    })
}

/// (RMS, max) of errors.
pub fn stats(errors: &[f64]) -> (f64, f64) {
    rms_max(errors)
}
