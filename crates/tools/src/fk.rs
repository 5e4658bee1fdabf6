//! `robocal fk`'s work: the tip poses of joint configurations read from a
//! CSV file (a header naming the chain's moving joints in any order), by
//! the URDF's own transforms or the converted DH/Hayati model, with the
//! joint values found outside their limits.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use robocal_model::{chain_fk, tip_pose, JointKind, KinematicModel, SerialChain, Workspace};
use robocal_solver::csv::parse_csv;
use robocal_solver::TableError;

/// Why the configurations cannot be evaluated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FkError {
    /// The file is not there: `--joints` takes a file, not values.
    #[error("--joints {}: no such file; --joints takes a CSV file whose header names the chain's moving joints ({joints}) and whose rows are configurations (rad, m), not the values themselves", path.display())]
    NoFile {
        /// The path given.
        path: PathBuf,
        /// The chain's moving joints, comma separated.
        joints: String,
    },
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is no table of numbers.
    #[error("{}: {source}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// Why.
        source: TableError,
    },
    /// A column that is no moving joint of the chain.
    #[error("{}: column '{column}' is not a moving joint of the chain {chain}{} (joints: {joints})", path.display(), suggestion.as_ref().map(|n| format!(" (did you mean '{n}'?)")).unwrap_or_default())]
    NotAJoint {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// "base → tip".
        chain: String,
        /// The nearest joint name, if it looks like a typo of one.
        suggestion: Option<String>,
        /// The chain's moving joints, comma separated.
        joints: String,
    },
    /// A moving joint without a column.
    #[error("{}: no column for joint '{joint}'", path.display())]
    MissingJoint {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
    },
}

/// A joint value outside its URDF limits.
#[derive(Clone, Debug, PartialEq)]
pub struct OutsideLimits {
    /// The file's line.
    pub line: usize,
    /// The joint.
    pub joint: String,
    /// Its value, rad or m.
    pub value: f64,
    /// `rad` or `m`.
    pub unit: &'static str,
    /// Its limits (±∞ where there is none).
    pub limits: (f64, f64),
}

/// The poses of the configurations, and the values outside the limits.
#[derive(Clone, Debug)]
pub struct Poses {
    /// `x,y,z,qw,qx,qy,qz` (m; unit quaternion, qw ≥ 0, 17 significant
    /// digits), a header and one line a configuration.
    pub csv: String,
    /// Every joint value outside its limits, in file order.
    pub outside: Vec<OutsideLimits>,
}

/// The tip poses of `chain` at the configurations of the CSV file at
/// `path`: by the DH/Hayati model when `dh`, else by the URDF's transforms.
pub fn poses(chain: &SerialChain, path: &Path, dh: bool) -> Result<Poses, FkError> {
    let names = chain.joint_names();
    if !path.exists() {
        return Err(FkError::NoFile {
            path: path.to_path_buf(),
            joints: names.join(", "),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|source| FkError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let table = parse_csv(&text).map_err(|source| FkError::Table {
        path: path.to_path_buf(),
        source,
    })?;
    if let Some(column) = table.header.iter().find(|c| !names.contains(&c.as_str())) {
        return Err(FkError::NotAJoint {
            path: path.to_path_buf(),
            column: column.clone(),
            chain: format!("{} → {}", chain.base_link, chain.tip_link),
            suggestion: robocal_model::suggest::did_you_mean(column, names.iter().copied())
                .map(String::from),
            joints: names.join(", "),
        });
    }
    let order: Vec<usize> = names
        .iter()
        .map(|n| {
            table.column(n).ok_or_else(|| FkError::MissingJoint {
                path: path.to_path_buf(),
                joint: n.to_string(),
            })
        })
        .collect::<Result<_, _>>()?;
    let model = KinematicModel::from_chain(chain);
    let mut ws = Workspace::new(&model);
    let mut out = Poses {
        csv: String::from("x,y,z,qw,qx,qy,qz\n"),
        outside: Vec::new(),
    };
    let mut q = vec![0.0; names.len()];
    for (row, &line) in table.rows.iter().zip(&table.lines) {
        for (k, &col) in order.iter().enumerate() {
            q[k] = row[col];
            let joint = &chain.joints[k];
            if !joint.within_limits(q[k]) {
                out.outside.push(OutsideLimits {
                    line,
                    joint: joint.name.clone(),
                    value: q[k],
                    unit: match joint.kind {
                        JointKind::Revolute => "rad",
                        JointKind::Prismatic => "m",
                    },
                    limits: (
                        joint.lower.unwrap_or(f64::NEG_INFINITY),
                        joint.upper.unwrap_or(f64::INFINITY),
                    ),
                });
            }
        }
        let pose = if dh {
            tip_pose(&model, &q, &mut ws)
        } else {
            chain_fk(chain, &q)
        };
        out.csv += &pose_csv(&pose);
    }
    Ok(out)
}

/// One CSV line, 17 significant digits, quaternion with qw ≥ 0.
fn pose_csv(pose: &Isometry3<f64>) -> String {
    let t = pose.translation.vector;
    let mut q = *pose.rotation.quaternion();
    if q.w < 0.0 {
        q = -q;
    }
    format!(
        "{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e}\n",
        t.x, t.y, t.z, q.w, q.i, q.j, q.k
    )
}
