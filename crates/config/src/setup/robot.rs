//! The robot of a set-up: its URDF read and the chain extracted, and the
//! parameters the configuration identifies.

use std::collections::BTreeSet;
use std::path::Path;

use robocal_common::input::{sha256_hex, tidy, InputError, InputText, NamedBy};
use robocal_common::FindingKind;
use robocal_model::export::non_exportable;
use robocal_model::{urdf, KinematicModel, ModelError, Param, SerialChain};

use super::Robot;
use crate::error::{ConfigError, Setting};
use crate::params::{is_shorthand, param_set};
use crate::resolve::Resolver;
use crate::schema::Config;

/// Reads the URDF and extracts the chain.
pub(super) fn load(r: &mut Resolver, config: &Config, dir: &Path) -> Result<Robot, ConfigError> {
    let path = dir.join(&config.robot.urdf);
    let bytes = urdf::read_bytes(&path).map_err(|e| match e {
        ModelError::Io { path, source } => ConfigError::Input(InputError::Read {
            path,
            by: Some(NamedBy {
                config: r.path.clone(),
                key: "robot.urdf".into(),
            }),
            cause: source,
        }),
        cause => ConfigError::Urdf {
            path: path.clone(),
            cause,
        },
    })?;
    let urdf_error = |cause| ConfigError::Urdf {
        path: path.clone(),
        cause,
    };
    let tree = urdf::parse_bytes(&bytes).map_err(urdf_error)?;
    let chain = SerialChain::from_tree(
        &tree,
        config.robot.base.as_deref(),
        config.robot.tip.as_deref(),
    )
    .map_err(|e| match e {
        ModelError::AmbiguousTip { .. } => r.error(
            "robot.tip",
            Setting::Tip {
                urdf: path.clone(),
                cause: e,
            },
        ),
        e => urdf_error(e),
    })?;
    let reach = chain.reach();
    if reach > SerialChain::PLAUSIBLE_REACH_M {
        r.note(FindingKind::ImplausibleReach {
            urdf: tidy(&config.robot.urdf).display().to_string(),
            reach_m: reach,
        });
    }
    Ok(Robot {
        urdf_named: tidy(&config.robot.urdf).display().to_string(),
        urdf: InputText {
            path: tidy(&path),
            sha256: sha256_hex(&bytes),
            text: String::from_utf8_lossy(&bytes).into_owned(),
        },
        tree,
        chain,
    })
}

/// The union of `parameters.identify`, minus `exclude`, canonical order;
/// parameters the calibrated URDF could not hold are refused when named,
/// left out (with a note) when a shorthand brings them.
pub(super) fn parameters(
    r: &mut Resolver,
    config: &Config,
    chain: &SerialChain,
    nominal: &KinematicModel,
) -> Result<Vec<Param>, ConfigError> {
    let blocked: BTreeSet<Param> = non_exportable(chain, nominal).into_iter().collect();
    let mut chosen = BTreeSet::new();
    let mut left_out = BTreeSet::new();
    for word in &config.parameters.identify {
        let set = param_set(nominal, word).map_err(|e| r.error("parameters.identify", e))?;
        for p in set {
            if !blocked.contains(&p) {
                chosen.insert(p);
            } else if is_shorthand(word) {
                left_out.insert(p);
            } else {
                return Err(r.error(
                    "parameters.identify",
                    Setting::NotExportable {
                        id: nominal.param_id(p),
                        tip_link: chain.tip_link.clone(),
                        joint: chain.path.last().cloned().unwrap_or_default(),
                    },
                ));
            }
        }
    }
    if !left_out.is_empty() {
        r.note(FindingKind::LeftOut {
            ids: left_out.iter().map(|&p| nominal.param_id(p)).collect(),
            tip_link: chain.tip_link.clone(),
        });
    }
    for word in &config.parameters.exclude {
        for p in param_set(nominal, word).map_err(|e| r.error("parameters.exclude", e))? {
            chosen.remove(&p);
        }
    }
    let params: Vec<Param> = nominal
        .parameters()
        .into_iter()
        .filter(|p| chosen.contains(p))
        .collect();
    if params.is_empty() && !left_out.is_empty() {
        return Err(r.error(
            "parameters.identify",
            Setting::AllLeftOut {
                ids: left_out.iter().map(|&p| nominal.param_id(p)).collect(),
                tip_link: chain.tip_link.clone(),
            },
        ));
    }
    // `identify: frames`: the measurement frame and markers alone.
    let frames_only = config.parameters.identify.iter().any(|w| w == "frames");
    if params.is_empty() && !frames_only {
        return Err(r.error("parameters.identify", Setting::NoParameter));
    }
    Ok(params)
}
