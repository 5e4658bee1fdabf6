//! The configuration's words for sets of model parameters: ids
//! (`joint_2.theta`, `base.rx`, `tool.z`) and shorthands (`joints.a`,
//! `joints`, `base`, `tool`, `all`; `frames`: no robot parameter, the
//! measurement frame and markers alone).

use robocal_model::{KinematicModel, Param, RowParam, UnknownParam};

/// A word that is neither a parameter id nor a shorthand.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{cause} (shorthands: {})", SHORTHANDS.join(", "))]
pub struct ParamWordError {
    /// Why it is no parameter of the model.
    pub cause: UnknownParam,
}

/// The shorthands, as configurations write them.
pub const SHORTHANDS: [&str; 11] = [
    "frames",
    "all",
    "complete",
    "base",
    "tool",
    "joints",
    "joints.theta",
    "joints.d",
    "joints.a",
    "joints.alpha",
    "joints.beta",
];

/// Whether `word` is a shorthand rather than a single id.
pub fn is_shorthand(word: &str) -> bool {
    SHORTHANDS.contains(&word)
}

/// The parameters `word` stands for, in the model's order; the error says
/// what is wrong with an unknown word.
pub fn param_set(model: &KinematicModel, word: &str) -> Result<Vec<Param>, ParamWordError> {
    let all = model.parameters();
    let keep = |f: &dyn Fn(&Param) -> bool| all.iter().copied().filter(|p| f(p)).collect();
    let row = |r: RowParam| keep(&|p: &Param| matches!(p, Param::Row(_, q) if *q == r));
    Ok(match word {
        "frames" => Vec::new(),
        "all" | "complete" => all.clone(),
        "base" => keep(&|p: &Param| matches!(p, Param::Base(_))),
        "tool" => keep(&|p: &Param| matches!(p, Param::Tool(_))),
        "joints" => keep(&|p: &Param| matches!(p, Param::Row(..))),
        "joints.theta" => row(RowParam::Theta),
        "joints.d" => row(RowParam::D),
        "joints.a" => row(RowParam::A),
        "joints.alpha" => row(RowParam::Alpha),
        "joints.beta" => row(RowParam::Beta),
        id => vec![model
            .param_by_id(id)
            .map_err(|cause| ParamWordError { cause })?],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shorthands_cover_the_rows_and_frames() {
        let m = robocal_model::reference::puma560();
        let n = m.dof();
        assert_eq!(param_set(&m, "all").unwrap().len(), m.n_params());
        assert_eq!(param_set(&m, "base").unwrap().len(), 6);
        assert_eq!(param_set(&m, "joints.theta").unwrap().len(), n);
        // Row 2 is a Hayati row: β instead of d.
        assert_eq!(param_set(&m, "joints.beta").unwrap().len(), 1);
        assert_eq!(param_set(&m, "joints.d").unwrap().len(), n - 1);
        assert_eq!(
            param_set(&m, "joint_2.theta").unwrap(),
            [Param::Row(1, RowParam::Theta)]
        );
        let e = param_set(&m, "joint_9.a").unwrap_err().to_string();
        assert!(e.contains("joint_9") && e.contains("shorthands"), "{e}");
    }
}
