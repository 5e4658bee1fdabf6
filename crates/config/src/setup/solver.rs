//! The solver's side of a set-up: its options from `solver:`, the check of
//! `fit: newest`'s batches, and the candidate parameter sets of model
//! selection.

use robocal_common::FindingKind;
use robocal_model::{Param, RowParam};
use robocal_solver::calibrate::ModelSelection;
use robocal_solver::{
    ExpectedSize, IdentifyOptions, Loss, MeasurementKind, Method, Robust, RobustScale, Scheme,
    Select, Unknown,
};

use super::MAX_ITERATIONS;
use crate::error::{ConfigError, Setting};
use crate::resolve::Resolver;
use crate::schema::{self as config, Config};
use crate::sources::Source;
use crate::units::Dimension;

/// The solver's options from `solver:` (and the simulation's `fit`).
pub(super) fn options(
    r: &mut Resolver,
    config: &Config,
    position_m: f64,
) -> Result<IdentifyOptions, ConfigError> {
    let s = &config.solver;
    let fit = config
        .measurements
        .source
        .simulate
        .as_ref()
        .map_or(config::FitConfig::Cumulative, |s| s.fit);
    let mut options = IdentifyOptions {
        method: match s.method {
            config::MethodConfig::GaussNewton => Method::GaussNewton,
            config::MethodConfig::LevenbergMarquardt => Method::LevenbergMarquardt,
        },
        select: match s.select {
            config::SelectConfig::Auto => Select::Auto,
            config::SelectConfig::Strict => Select::Strict,
        },
        scheme: match fit {
            config::FitConfig::Cumulative => Scheme::Cumulative,
            config::FitConfig::Newest => Scheme::Newest,
        },
        ..IdentifyOptions::default()
    };
    if let Some(rc) = &s.robust {
        let scale = if rc.scale.unitless() {
            if rc.scale.si.is_nan() || rc.scale.si <= 0.0 {
                return Err(r.error(
                    "solver.robust.scale",
                    Setting::NotPositive {
                        written: rc.scale.written,
                    },
                ));
            }
            RobustScale::Median(rc.scale.si)
        } else {
            RobustScale::Sigma(
                r.positive(&rc.scale, Dimension::Length, "solver.robust.scale")? / position_m,
            )
        };
        let loss = match rc.loss {
            config::LossConfig::Huber => Loss::Huber,
            config::LossConfig::Cauchy => Loss::Cauchy,
        };
        options.robust = Some(Robust { loss, scale });
    }
    if let Some(v) = s.max_iterations {
        if v == 0 || v > MAX_ITERATIONS {
            return Err(r.error(
                "solver.max_iterations",
                Setting::Count {
                    value: v,
                    min: 1,
                    max: MAX_ITERATIONS,
                },
            ));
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
        let Some(v) = value else { continue };
        let key = format!("solver.{name}");
        if !(v.is_finite() && v > 0.0) {
            return Err(r.error(&key, Setting::PositiveNumber { value: v }));
        }
        if name == "rank_tolerance" && v >= 1.0 {
            return Err(r.error(&key, Setting::RankTolerance { value: v }));
        }
        *slot = v;
    }
    if let Some(e) = &s.expected {
        options.expected = ExpectedSize {
            length_m: r.positive(&e.length, Dimension::Length, "solver.expected.length")?,
            angle_rad: r.positive(&e.angle, Dimension::Angle, "solver.expected.angle")?,
        };
    }
    Ok(options)
}

/// `fit: newest` fits one batch at a time: each must have enough equations.
pub(super) fn check_newest(
    r: &Resolver,
    options: &IdentifyOptions,
    source: &Source,
    kind: MeasurementKind,
    parameters: usize,
) -> Result<(), ConfigError> {
    let Source::Simulated(sim) = source else {
        return Ok(());
    };
    let spec = &sim.spec;
    if options.scheme == Scheme::Newest
        && spec.batches > 1
        && spec.poses_per_batch * kind.equations() < parameters
    {
        return Err(r.error(
            "measurements.source.simulate.fit",
            Setting::NewestBatch {
                poses: spec.poses_per_batch,
                equations: spec.poses_per_batch * kind.equations(),
                parameters,
                needed: parameters.div_ceil(kind.equations()),
            },
        ));
    }
    Ok(())
}

/// The candidates and their selection; `identify: frames` (no robot
/// parameter) fits the frames alone, and needs them estimated.
pub(super) fn candidates_of(
    r: &mut Resolver,
    select: config::SelectModelConfig,
    params: &[Param],
    estimate_frames: bool,
    prior: bool,
) -> Result<(Vec<Vec<Unknown>>, ModelSelection), ConfigError> {
    if !params.is_empty() {
        return Ok(candidates(select, params));
    }
    if !estimate_frames {
        return Err(r.error(
            "parameters.identify",
            crate::error::Setting::FramesOnlyKnown,
        ));
    }
    // Frames alone: nothing to choose among, nothing for a prior to hold.
    let unused = [
        (
            "parameters.select_model",
            select != config::SelectModelConfig::None,
        ),
        ("parameters.prior", prior),
    ];
    for (key, set) in unused {
        if set {
            r.note(FindingKind::NoEffect {
                key: key.into(),
                why: "identify: [frames] fits the measurement frame and markers alone".into(),
            });
        }
    }
    Ok((vec![Vec::new()], ModelSelection::None))
}

/// The candidate parameter sets of model selection, smallest first.
pub(super) fn candidates(
    select: config::SelectModelConfig,
    params: &[Param],
) -> (Vec<Vec<Unknown>>, ModelSelection) {
    let unknowns: Vec<Unknown> = params.iter().map(|&p| Unknown::Model(p)).collect();
    let rows = |kinds: &[RowParam]| -> Vec<Unknown> {
        unknowns
            .iter()
            .copied()
            .filter(|u| matches!(u, Unknown::Model(Param::Row(_, r)) if kinds.contains(r)))
            .collect()
    };
    match select {
        config::SelectModelConfig::None => (vec![unknowns.clone()], ModelSelection::None),
        config::SelectModelConfig::BicForward => (vec![unknowns.clone()], ModelSelection::Forward),
        config::SelectModelConfig::Evidence => (vec![unknowns.clone()], ModelSelection::Evidence),
        sel @ (config::SelectModelConfig::Bic | config::SelectModelConfig::Cv) => {
            let mut sets = vec![
                Vec::new(),
                rows(&[RowParam::Theta]),
                rows(&[RowParam::Theta, RowParam::D, RowParam::A, RowParam::Beta]),
                unknowns.clone(),
            ];
            sets.dedup();
            let how = if sel == config::SelectModelConfig::Bic {
                ModelSelection::Bic
            } else {
                ModelSelection::Cv(5)
            };
            (sets, how)
        }
    }
}
