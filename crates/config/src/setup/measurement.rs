//! What a set-up measures: the kind and the noise, the simulation or the
//! measurement file, and the frames when they are known.

use std::path::Path;

use robocal_model::{KinematicModel, Param};
use robocal_solver::{Frames, MeasurementKind, MeasurementSetup, Noise};

use super::{Robot, MIN_NOISE};
use crate::error::{ConfigError, Setting};
use crate::resolve::Resolver;
use crate::schema::{self, Config, KindConfig};
use crate::sources::{self, Simulated, Source};
use crate::units::Dimension;

/// The measurement kind and noise, and `measurements.point` (m).
pub(super) fn setup(
    r: &mut Resolver,
    config: &Config,
) -> Result<(MeasurementSetup, [f64; 3]), ConfigError> {
    let m = &config.measurements;
    let point = match &m.point {
        Some(v) => r.vector(v, Dimension::Length, "measurements.point")?,
        None => [0.0; 3],
    };
    let position_m = r
        .positive(
            &m.noise.position,
            Dimension::Length,
            "measurements.noise.position",
        )
        .map_err(|e| match e {
            ConfigError::Setting { path, key, problem } => ConfigError::Setting {
                path,
                key,
                problem: match *problem {
                    Setting::NotPositive { written } => Box::new(Setting::NoiseFree { written }),
                    other => Box::new(other),
                },
            },
            e => e,
        })?;
    let kind = match m.kind {
        KindConfig::Position => MeasurementKind::Position,
        KindConfig::Pose => MeasurementKind::Pose,
    };
    let orientation_rad = match (&m.noise.orientation, kind) {
        (Some(q), _) => r.positive(q, Dimension::Angle, "measurements.noise.orientation")?,
        (None, MeasurementKind::Pose) => {
            return Err(r.error("measurements.noise.orientation", Setting::PoseNoise))
        }
        (None, MeasurementKind::Position) => 1.0,
    };
    // Instruments resolve micrometres and microradians at best; a noise far
    // below is a unit slip, and would make every column look enormous.
    for (key, v, unit) in [
        ("measurements.noise.position", position_m, "m"),
        ("measurements.noise.orientation", orientation_rad, "rad"),
    ] {
        if v < MIN_NOISE {
            return Err(r.error(
                key,
                Setting::TooFine {
                    value: v,
                    unit,
                    min: MIN_NOISE,
                },
            ));
        }
    }
    let setup = MeasurementSetup {
        kind,
        noise: Noise {
            position_m,
            orientation_rad,
        },
    };
    Ok((setup, point))
}

/// The simulation or the measurement file.
#[allow(clippy::too_many_arguments)]
pub(super) fn source(
    r: &mut Resolver,
    config: &Config,
    dir: &Path,
    robot: &Robot,
    nominal: &KinematicModel,
    setup: &MeasurementSetup,
    params: &[Param],
    point: [f64; 3],
) -> Result<Source, ConfigError> {
    let s = &config.measurements.source;
    match (&s.simulate, &s.file) {
        (Some(sim), None) => {
            let (spec, poses_file) =
                sources::simulation_spec(r, sim, dir, &robot.chain, nominal, params)?;
            Ok(Source::Simulated(Simulated {
                frames: sources::simulated_frames(r, sim, point)?,
                spec,
                poses_file,
            }))
        }
        (None, Some(f)) => Ok(Source::File(sources::read_measurement_file(
            r,
            &sources::FileRequest {
                dir,
                named: &f.path,
                config: f,
                chain: &robot.chain,
                kind: setup.kind,
                key: "measurements.source.file",
                robot_unknowns: params.len(),
                estimate_frames: config.measurements.frames != Some(schema::FramesMode::Known),
                noise_m: setup.noise.position_m,
                fitted: true,
            },
        )?)),
        _ => Err(r.error(
            "measurements.source",
            Setting::ExactlyOne {
                options: "`simulate:` or `file:`",
            },
        )),
    }
}

/// The frames when they are known: a simulation's true frames, or the
/// identity frame and one marker at `point` for a file.
pub(super) fn known_frames(
    r: &Resolver,
    source: &Source,
    estimate: bool,
    point: [f64; 3],
) -> Result<Option<Frames>, ConfigError> {
    if estimate {
        return Ok(None);
    }
    match source {
        Source::Simulated(s) => Ok(Some(s.frames.clone())),
        Source::File(f) if f.data.markers.len() > 1 => Err(r.error(
            "measurements.frames",
            Setting::KnownFramesMarkers {
                file: f.path.clone(),
                markers: f.data.markers.clone(),
            },
        )),
        Source::File(_) => Ok(Some(Frames::single_point(point.into()))),
    }
}
