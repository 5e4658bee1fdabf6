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
