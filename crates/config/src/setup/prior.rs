//! `parameters.prior` resolved: the σ of each kind and parameter (see
//! [`robocal_solver::prior`]), checked against the expected deviation
//! sizes, and the prior mean from an earlier calibration of the same chain
//! and nominal model.

use std::path::Path;

use robocal_common::input::tidy;
use robocal_model::{KinematicModel, Param, SerialChain};
use robocal_saved::Saved;
use robocal_solver::prior::{Prior, Sigma};
use robocal_solver::{ExpectedSize, Unknown};

use super::PriorMean;
use crate::error::{ConfigError, Setting};
use crate::params::is_shorthand;
use crate::resolve::Resolver;
use crate::schema::{self as config, Config, PriorConfig};
use crate::units::{Dimension, Quantity};

/// `parameters.prior`, resolved against the identified parameters `params`.
pub(super) fn prior(
    r: &mut Resolver,
    config: &Config,
    dir: &Path,
    chain: &SerialChain,
    nominal: &KinematicModel,
    params: &[Param],
    expected: ExpectedSize,
) -> Result<(Option<Prior>, Option<PriorMean>), ConfigError> {
    let Some(config::PriorSetting(p)) = &config.parameters.prior else {
        return Ok((None, None));
    };
    use config::SelectModelConfig as S;
    let select = config.parameters.select_model;
    if !matches!(select, S::None | S::Evidence) {
        return Err(r.error(
            "parameters.prior",
            Setting::PriorSelection {
                select: select.as_str(),
            },
        ));
    }
    if config.solver.robust.is_some() {
        return Err(r.error("parameters.prior", Setting::PriorRobust));
    }
    let Scales {
        length,
        angle,
        sigmas,
    } = scales(r, p, nominal, params, expected)?;
    let (means, source) = match &p.mean {
        None => (Vec::new(), None),
        Some(m) if m.as_os_str().is_empty() => {
            return Err(r.error("parameters.prior.mean", Setting::PriorMeanEmpty))
        }
        Some(m) if m.to_string_lossy().eq_ignore_ascii_case("nominal") => (Vec::new(), None),
        Some(m) => {
            let (means, source) = prior_means(r, m, dir, chain, nominal, params)?;
            (means, Some(source))
        }
    };
    let prior = Prior {
        length,
        angle,
        sigmas,
        means,
    };
    Ok((Some(prior), source))
}

/// The σ of lengths and of angles (none: unpenalised), and of the
/// parameters with their own.
struct Scales {
    length: Option<Sigma>,
    angle: Option<Sigma>,
    sigmas: Vec<(Param, f64)>,
}

/// The σ of lengths and angles and of the parameters with their own.
fn scales(
    r: &mut Resolver,
    p: &PriorConfig,
    nominal: &KinematicModel,
    params: &[Param],
    expected: ExpectedSize,
) -> Result<Scales, ConfigError> {
    let mut sigma = |q: &Option<config::PriorSigma>, dim: Dimension, key: &str| match q {
        None => Ok(None),
        Some(config::PriorSigma::Empirical) => Ok(Some(Sigma::Empirical)),
        Some(config::PriorSigma::Value(q)) => {
            declared(r, q, dim, key, expected).map(|v| Some(Sigma::Declared(v)))
        }
    };
    let length = sigma(&p.length, Dimension::Length, "parameters.prior.length")?;
    let angle = sigma(&p.angle, Dimension::Angle, "parameters.prior.angle")?;
    let mut sigmas = Vec::new();
    for (id, q) in &p.parameters {
        let key = format!("parameters.prior.parameters.{id}");
        if is_shorthand(id) {
            return Err(r.error(&key, Setting::PriorShorthand));
        }
        let param = match Unknown::from_id(id, nominal) {
            Ok(Unknown::Model(param)) if params.contains(&param) => param,
            Ok(Unknown::Model(_)) => return Err(r.error(&key, Setting::PriorNotIdentified)),
            Ok(_) => return Err(r.error(&key, Setting::PriorOnFrames)),
            Err(e) => return Err(r.error(&key, e)),
        };
        let dim = if Unknown::Model(param).is_angle() {
            Dimension::Angle
        } else {
            Dimension::Length
        };
        let config::PriorSigma::Value(q) = q else {
            return Err(r.error(&key, Setting::PriorEmpiricalId));
        };
        sigmas.push((param, declared(r, q, dim, &key, expected)?));
    }
    let penalised = |p: &Param| {
        let kind = if Unknown::Model(*p).is_angle() {
            &angle
        } else {
            &length
        };
        kind.is_some() || sigmas.iter().any(|(q, _)| q == p)
    };
    if (length.is_some() || angle.is_some() || !sigmas.is_empty()) && !params.iter().any(penalised)
    {
        return Err(r.error("parameters.prior", Setting::PriorPenalisesNothing));
    }
    if length.is_none() && angle.is_none() && sigmas.is_empty() {
        return Err(r.error("parameters.prior", Setting::PriorNoSigma));
    }
    Ok(Scales {
        length,
        angle,
        sigmas,
    })
}

/// A declared σ at `key`. One far below the expected deviation fixes the
/// parameter (leave it out instead); far above it, the prior does nothing
/// (or a unit is missing: a bare number is m or rad).
fn declared(
    r: &mut Resolver,
    q: &Quantity,
    dim: Dimension,
    key: &str,
    expected: ExpectedSize,
) -> Result<f64, ConfigError> {
    let v = r.positive(q, dim, key)?;
    let (size, unit) = match dim {
        Dimension::Angle => (expected.angle_rad, "rad"),
        Dimension::Length => (expected.length_m, "m"),
    };
    if !(1e-3 * size..=1e3 * size).contains(&v) {
        return Err(r.error(
            key,
            Setting::PriorScale {
                value: v,
                unit,
                size,
                unitless: q.unitless(),
            },
        ));
    }
    Ok(v)
}

/// The prior means from an earlier calibration (`written`: its
/// calibration.json, report.json or folder, relative to `dir`): its
/// estimates of `params`, for the same chain, nominal model and an accepted
/// calibration.
fn prior_means(
    r: &Resolver,
    written: &Path,
    dir: &Path,
    chain: &SerialChain,
    nominal: &KinematicModel,
    params: &[Param],
) -> Result<(Vec<(Param, f64)>, PriorMean), ConfigError> {
    let key = "parameters.prior.mean";
    let path = tidy(&dir.join(written));
    let saved = Saved::read(&path).map_err(|e| r.error(key, Setting::PriorMean(Box::new(e))))?;
    if let Some(why) = saved.poor() {
        return Err(r.error(
            key,
            Setting::PriorMeanPoor {
                file: saved.path.clone(),
                why,
            },
        ));
    }
    if saved
        .chain
        .joints
        .iter()
        .map(|j| &j.name)
        .ne(chain.joints.iter().map(|j| &j.name))
    {
        return Err(r.error(
            key,
            Setting::PriorMeanChain {
                file: path,
                chain: saved.chain.path.clone(),
            },
        ));
    }
    // The same nominal model too: a calibration of the calibrated URDF used
    // as nominal (or of another description of the arm) holds other values.
    let same = nominal.parameters().iter().all(|&p| {
        saved.nominal.model.param_index(p).is_some()
            && (saved.nominal.model.get(p) - nominal.get(p)).abs() <= 1e-9
    });
    if !same {
        return Err(r.error(key, Setting::PriorMeanNominal { file: path }));
    }
    let mut means = Vec::new();
    for p in &saved.file.parameters {
        if let Ok(Unknown::Model(param)) = Unknown::from_id(&p.id, nominal) {
            if params.contains(&param) {
                means.push((param, p.estimate));
            }
        }
    }
    let source = PriorMean {
        written: written.to_path_buf(),
        file: saved.path.clone(),
        sha256: saved.sha256.clone(),
        read: saved.read.clone(),
    };
    Ok((means, source))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use robocal_common::{Problem, Verdict};
    use robocal_saved::CalibrationFile;
    use robocal_solver::{ParameterEstimate, Status, Unit};

    use super::*;
    use crate::setup::{ConfigFile, Setup};

    fn robots() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
    }

    /// The PUMA identifying `identify`, with `parameters.prior: prior`, as
    /// a file in `dir` (the URDF named by its absolute path).
    fn config(identify: &str, prior: &str) -> String {
        format!(
            "robot: {{urdf: {}}}
parameters:
  identify: [{identify}]
  prior: {prior}
measurements:
  type: position
  point: 50 0 100 mm
  noise: {{position: 0.01 mm}}
  source: {{simulate: {{seed: 1, poses: 10}}}}
",
            robots().join("puma560.urdf").display()
        )
    }

    fn setup_in(dir: &Path, text: &str) -> Result<Setup, ConfigError> {
        Setup::new(ConfigFile::parse(text, &dir.join("t.yaml"), dir)?)
    }

    fn setup(text: &str) -> Result<Setup, ConfigError> {
        setup_in(&robots(), text)
    }

    fn refused_in(dir: &Path, text: &str) -> (String, Setting) {
        match setup_in(dir, text) {
            Err(ConfigError::Setting { key, problem, .. }) => (key, *problem),
            Err(other) => panic!("{other}"),
            Ok(_) => panic!("accepted:\n{text}"),
        }
    }

    fn refused(text: &str) -> (String, Setting) {
        refused_in(&robots(), text)
    }

    fn param(s: &Setup, id: &str) -> Param {
        s.nominal().param_by_id(id).unwrap()
    }

    #[test]
    fn declared_sigmas_resolve_to_si_by_kind_and_by_parameter() {
        let s = setup(&config(
            "joints.theta, joints.a",
            "{length: 0.5 mm, angle: 2 mrad, parameters: {joint_2.a: 0.2 mm, joint_3.theta: 0.1 deg}}",
        ))
        .unwrap();
        let prior = s.calibrator.options.prior.as_ref().unwrap();
        assert_eq!(prior.length, Some(Sigma::Declared(0.5e-3)));
        assert_eq!(prior.angle, Some(Sigma::Declared(2e-3)));
        let deg = 0.1 * std::f64::consts::PI / 180.0;
        let sigmas = &prior.sigmas;
        assert_eq!(sigmas.len(), 2);
        assert!(sigmas.contains(&(param(&s, "joint_2.a"), 0.2e-3)));
        let theta = sigmas
            .iter()
            .find(|(p, _)| *p == param(&s, "joint_3.theta"))
            .unwrap();
        assert!((theta.1 - deg).abs() < 1e-18);
        assert!(prior.means.is_empty() && s.prior_mean.is_none());
        // `empirical` for both kinds; `mean: nominal` is the default mean.
        let e = setup(&config("joints.theta", "empirical")).unwrap();
        let p = e.calibrator.options.prior.unwrap();
        assert_eq!(
            (p.length, p.angle),
            (Some(Sigma::Empirical), Some(Sigma::Empirical))
        );
        let n = setup(&config("joints.theta", "{angle: 1 mrad, mean: nominal}")).unwrap();
        assert!(n.calibrator.options.prior.unwrap().means.is_empty() && n.prior_mean.is_none());
        assert!(setup(&config("joints.theta", "null"))
            .unwrap()
            .calibrator
            .options
            .prior
            .is_none());
    }

    #[test]
    fn a_sigma_far_from_the_expected_deviation_is_refused() {
        // Expected deviations: 1 mm and 1 mrad; a σ must lie within ×10⁻³..10³.
        for (prior, value, unit, unitless) in [
            ("{length: 0.1 um}", 1e-7, "m", false),
            ("{length: 5}", 5.0, "m", true),
            ("{angle: 2000 mrad}", 2.0, "rad", false),
        ] {
            match refused(&config("joints.theta, joints.a", prior)) {
                (
                    _,
                    Setting::PriorScale {
                        value: v,
                        unit: u,
                        size,
                        unitless: bare,
                    },
                ) => {
                    assert!((v - value).abs() < 1e-12 * value, "{prior}: {v}");
                    assert_eq!((u, bare), (unit, unitless), "{prior}");
                    assert_eq!(size, 1e-3);
                }
                (k, p) => panic!("{prior}: {k}: {p}"),
            }
        }
        assert!(setup(&config(
            "joints.theta, joints.a",
            "{length: 2 um, angle: 0.9 rad}"
        ))
        .is_ok());
    }

    #[test]
    fn priors_the_fit_cannot_use_are_refused_by_key() {
        let key = "parameters.prior";
        let id_key = |id: &str| format!("parameters.prior.parameters.{id}");
        let select = config("joints.theta", "{angle: 1 mrad}")
            .replace("  prior:", "  select_model: bic\n  prior:");
        assert!(
            matches!(refused(&select), (k, Setting::PriorSelection { select: "bic" }) if k == key)
        );
        let robust = config("joints.theta", "{angle: 1 mrad}")
            + "solver: {robust: {loss: huber, scale: 2}}\n";
        assert!(matches!(refused(&robust), (k, Setting::PriorRobust) if k == key));
        let cases = [
            ("{parameters: {joints.a: 1 mm}}", id_key("joints.a")),
            ("{parameters: {joint_1.d: 1 mm}}", id_key("joint_1.d")),
            ("{parameters: {frame.x: 1 mm}}", id_key("frame.x")),
            (
                "{parameters: {joint_1.theta: empirical}}",
                id_key("joint_1.theta"),
            ),
            ("{length: 1 mm}", key.to_string()),
            ("{}", key.to_string()),
            (
                "{angle: 1 mrad, mean: ''}",
                "parameters.prior.mean".to_string(),
            ),
        ];
        for (prior, expected_key) in cases {
            let (k, problem) = refused(&config("joints.theta", prior));
            assert_eq!(k, expected_key, "{prior}");
            let ok = match prior {
                "{parameters: {joints.a: 1 mm}}" => matches!(problem, Setting::PriorShorthand),
                "{parameters: {joint_1.d: 1 mm}}" => matches!(problem, Setting::PriorNotIdentified),
                "{parameters: {frame.x: 1 mm}}" => matches!(problem, Setting::PriorOnFrames),
                "{length: 1 mm}" => matches!(problem, Setting::PriorPenalisesNothing),
                "{}" => matches!(problem, Setting::PriorNoSigma),
                "{angle: 1 mrad, mean: ''}" => matches!(problem, Setting::PriorMeanEmpty),
                _ => matches!(problem, Setting::PriorEmpiricalId),
            };
            assert!(ok, "{prior}: {problem}");
        }
    }

    /// robots/puma560.urdf's text.
    fn puma() -> String {
        std::fs::read_to_string(robots().join("puma560.urdf")).unwrap()
    }

    /// A saved calibration of the robot of URDF text `urdf` whose
    /// calibrated model has `estimates` (id, value) and whose nominal model
    /// is moved by `nominal_shift` (id, added value).
    fn calibration(
        urdf: &str,
        estimates: &[(&str, f64)],
        nominal_shift: Option<(&str, f64)>,
        quality: Verdict,
    ) -> CalibrationFile {
        let tree = robocal_model::urdf::parse_str(urdf).unwrap();
        let chain = SerialChain::from_tree(&tree, None, None).unwrap();
        let mut nominal = KinematicModel::from_chain(&chain);
        if let Some((id, dv)) = nominal_shift {
            let p = nominal.param_by_id(id).unwrap();
            nominal.set(p, nominal.get(p) + dv);
        }
        let mut calibrated = nominal.clone();
        let mut parameters = Vec::new();
        for (id, v) in estimates {
            let p = calibrated.param_by_id(id).unwrap();
            parameters.push(ParameterEstimate {
                unknown: (),
                id: id.to_string(),
                unit: if p.is_angle() {
                    Unit::Radian
                } else {
                    Unit::Metre
                },
                nominal: nominal.get(p),
                estimate: *v,
                std: Some(1e-5),
                status: Status::Identifiable,
                absorbs: Vec::new(),
                trades_with: Vec::new(),
                no_effect: false,
                prior_std: None,
                prior_mean: None,
            });
            calibrated.set(p, *v);
        }
        let mut file = robocal_saved::fixtures::position_file(
            &tree,
            &chain,
            &nominal,
            &calibrated,
            [0.05, 0.0, 0.1],
        );
        file.parameters = parameters;
        file.quality = quality;
        file
    }

    /// `file` written as old/calibration.json in a new folder.
    fn written(file: &CalibrationFile) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old").join("calibration.json");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, file.to_json()).unwrap();
        (dir, path)
    }

    const MEAN: &str = "{length: 1 mm, angle: 1 mrad, mean: old/calibration.json}";

    #[test]
    fn the_prior_mean_is_an_earlier_calibrations_estimates_of_the_identified_parameters() {
        let tree = robocal_model::urdf::parse_str(&puma()).unwrap();
        let nominal =
            KinematicModel::from_chain(&SerialChain::from_tree(&tree, None, None).unwrap());
        let a2 = nominal.get(nominal.param_by_id("joint_2.a").unwrap()) + 1.25e-3;
        let estimates = [
            ("joint_2.a", a2),
            ("joint_1.theta", 2e-3),
            ("joint_1.d", 0.01),
        ];
        let file = calibration(&puma(), &estimates, None, Verdict::default());
        let (dir, path) = written(&file);
        let s = setup_in(dir.path(), &config("joints.theta, joints.a", MEAN)).unwrap();
        let prior = s.calibrator.options.prior.as_ref().unwrap();
        // joint_1.d is not identified: it takes no mean.
        let mut means = prior.means.clone();
        means.sort_by_key(|m| m.0);
        let mut expected = vec![
            (param(&s, "joint_2.a"), a2),
            (param(&s, "joint_1.theta"), 2e-3),
        ];
        expected.sort_by_key(|m| m.0);
        assert_eq!(means, expected);
        let source = s.prior_mean.as_ref().unwrap();
        assert_eq!(source.written, Path::new("old/calibration.json"));
        assert_eq!(
            source.sha256,
            robocal_common::input::sha256_hex(&std::fs::read(&path).unwrap())
        );
        assert!(s
            .input_paths()
            .iter()
            .any(|p| p.ends_with("old/calibration.json")));
    }

    #[test]
    fn a_prior_mean_from_a_poor_or_another_robots_calibration_is_refused() {
        let key = "parameters.prior.mean";
        let text = config("joints.theta, joints.a", MEAN);
        let poor = Verdict::of(&[Problem::NoRedundancy]);
        let (dir, _) = written(&calibration(&puma(), &[], None, poor));
        assert!(
            matches!(refused_in(dir.path(), &text), (k, Setting::PriorMeanPoor { .. }) if k == key)
        );
        // The PUMA's last joint under another name: another chain.
        let renamed = puma().replace("name=\"joint_6\"", "name=\"wrist_roll\"");
        let (dir, _) = written(&calibration(&renamed, &[], None, Verdict::default()));
        match refused_in(dir.path(), &text) {
            (k, Setting::PriorMeanChain { chain, .. }) if k == key => {
                assert!(chain.contains(&"wrist_roll".to_string()), "{chain:?}");
            }
            (k, p) => panic!("{k}: {p}"),
        }
        // The same chain from a nominal model 1 mm longer.
        let shifted = calibration(&puma(), &[], Some(("joint_3.a", 1e-3)), Verdict::default());
        let (dir, _) = written(&shifted);
        assert!(
            matches!(refused_in(dir.path(), &text), (k, Setting::PriorMeanNominal { .. }) if k == key)
        );
        // No file there.
        let empty = tempfile::tempdir().unwrap();
        assert!(matches!(refused_in(empty.path(), &text), (k, Setting::PriorMean(_)) if k == key));
    }
}
