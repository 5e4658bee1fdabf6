//! Arguments shared by several commands.

use std::path::PathBuf;

use anyhow::Context;
use robocal_model::ModelError;

/// The chain to work on: a URDF file and optional base and tip links.
#[derive(clap::Args, Debug)]
pub struct ChainArgs {
    /// URDF file describing the robot.
    pub urdf: PathBuf,
    /// Base link (default: the tree's root).
    #[arg(long, value_name = "LINK")]
    pub base: Option<String>,
    /// Tip link (default: the only leaf below the base).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

impl ChainArgs {
    /// Reads the URDF and extracts the chain.
    pub fn load(&self) -> anyhow::Result<robocal_model::SerialChain> {
        robocal_model::load_chain(&self.urdf, self.base.as_deref(), self.tip.as_deref())
            .map_err(|e| match e {
                // The library names the concept; here it is this flag.
                ModelError::AmbiguousTip { .. } => anyhow::anyhow!("{e} (--tip LINK)"),
                e => e.into(),
            })
            .with_context(|| format!("{}", self.urdf.display()))
    }
}
