//! Kinematic parameters with stable, printable ids: `base.x` … `base.rz`,
//! `<joint>.theta`, `<joint>.d`, `<joint>.a`, `<joint>.alpha`,
//! `<joint>.beta`, `tool.x` … `tool.rz`.
//!
//! A dh row has θ, d, a, α; a hayati row has θ, a, α, β. The canonical order
//! ([`KinematicModel::parameters`]) is base, then each row's θ, d or β, a, α,
//! then tool: 12 + 4n parameters, the order of the parameter Jacobian's columns.

use std::fmt;

use crate::dh::{Convention, KinematicModel};

/// One of the six coordinates of a URDF-style xyz + rpy transform.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FrameCoord {
    /// Translation along x, m.
    X,
    /// Translation along y, m.
    Y,
    /// Translation along z, m.
    Z,
    /// Roll, rad.
    Rx,
    /// Pitch, rad.
    Ry,
    /// Yaw, rad.
    Rz,
}

impl FrameCoord {
    /// All six, in xyz-rpy order.
    pub const ALL: [FrameCoord; 6] = [
        FrameCoord::X,
        FrameCoord::Y,
        FrameCoord::Z,
        FrameCoord::Rx,
        FrameCoord::Ry,
        FrameCoord::Rz,
    ];

    /// The id suffix (`x`, `rx`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            FrameCoord::X => "x",
            FrameCoord::Y => "y",
            FrameCoord::Z => "z",
            FrameCoord::Rx => "rx",
            FrameCoord::Ry => "ry",
            FrameCoord::Rz => "rz",
        }
    }

    /// Whether this coordinate is an angle (rad) rather than a length (m).
    pub fn is_angle(self) -> bool {
        matches!(self, FrameCoord::Rx | FrameCoord::Ry | FrameCoord::Rz)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// One parameter of a DH/Hayati row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RowParam {
    /// Joint-angle offset θ, rad.
    Theta,
    /// Offset d along z, m (dh rows).
    D,
    /// Link length a, m.
    A,
    /// Twist α, rad.
    Alpha,
    /// Hayati rotation β about y, rad (hayati rows).
    Beta,
}

impl RowParam {
    /// The id suffix (`theta`, `d`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            RowParam::Theta => "theta",
            RowParam::D => "d",
            RowParam::A => "a",
            RowParam::Alpha => "alpha",
            RowParam::Beta => "beta",
        }
    }

    /// Whether this parameter is an angle (rad) rather than a length (m).
    pub fn is_angle(self) -> bool {
        matches!(self, RowParam::Theta | RowParam::Alpha | RowParam::Beta)
    }
}

/// A kinematic parameter of a [`KinematicModel`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Param {
    /// A coordinate of the base transform.
    Base(FrameCoord),
    /// A parameter of row `i` (0-based).
    Row(usize, RowParam),
    /// A coordinate of the tool transform.
    Tool(FrameCoord),
}

impl Param {
    /// Whether the parameter is an angle (rad) rather than a length (m).
    pub fn is_angle(self) -> bool {
        match self {
            Param::Base(c) | Param::Tool(c) => c.is_angle(),
            Param::Row(_, p) => p.is_angle(),
        }
    }
}

/// A parameter id that does not name a parameter of the model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown parameter id '{id}': {reason}")]
pub struct UnknownParam {
    /// The id as given.
    pub id: String,
    /// Why it is not a parameter.
    pub reason: String,
}

impl KinematicModel {
    /// Every parameter of the model in canonical order (12 + 4n).
    pub fn parameters(&self) -> Vec<Param> {
        let mut out: Vec<Param> = FrameCoord::ALL.iter().map(|&c| Param::Base(c)).collect();
        for (i, row) in self.rows.iter().enumerate() {
            let second = match row.convention {
                Convention::Dh => RowParam::D,
                Convention::Hayati => RowParam::Beta,
            };
            for p in [RowParam::Theta, second, RowParam::A, RowParam::Alpha] {
                out.push(Param::Row(i, p));
            }
        }
        out.extend(FrameCoord::ALL.iter().map(|&c| Param::Tool(c)));
        out
    }

    /// Number of parameters (12 + 4n), the parameter Jacobian's column count.
    pub fn n_params(&self) -> usize {
        12 + 4 * self.rows.len()
    }

    /// Column of `p` in the parameter Jacobian, if it is a model parameter.
    pub fn param_index(&self, p: Param) -> Option<usize> {
        match p {
            Param::Base(c) => Some(c.index()),
            Param::Tool(c) => Some(6 + 4 * self.rows.len() + c.index()),
            Param::Row(i, rp) => {
                let row = self.rows.get(i)?;
                let slot = match (rp, row.convention) {
                    (RowParam::Theta, _) => 0,
                    (RowParam::D, Convention::Dh) | (RowParam::Beta, Convention::Hayati) => 1,
                    (RowParam::A, _) => 2,
                    (RowParam::Alpha, _) => 3,
                    _ => return None,
                };
                Some(6 + 4 * i + slot)
            }
        }
    }

    /// The stable id of a parameter (`joint_2.theta`, `base.rx`, ...).
    pub fn param_id(&self, p: Param) -> String {
        match p {
            Param::Base(c) => format!("base.{}", c.as_str()),
            Param::Tool(c) => format!("tool.{}", c.as_str()),
            Param::Row(i, rp) => {
                let joint = self.rows.get(i).map_or("?", |r| r.joint.as_str());
                format!("{joint}.{}", rp.as_str())
            }
        }
    }

    /// The parameter with this id.
    pub fn param_by_id(&self, id: &str) -> Result<Param, UnknownParam> {
        let unknown = |reason: String| UnknownParam {
            id: id.to_string(),
            reason,
        };
        let Some((owner, name)) = id.rsplit_once('.') else {
            return Err(unknown(
                "expected <joint>.<theta|d|a|alpha|beta>, base.<x|y|z|rx|ry|rz> or tool.<...>"
                    .into(),
            ));
        };
        let coord = FrameCoord::ALL.iter().find(|c| c.as_str() == name).copied();
        let is_joint = self.rows.iter().any(|r| r.joint == owner);
        if (owner == "base" || owner == "tool") && !is_joint {
            let c = coord
                .ok_or_else(|| unknown(format!("{owner} has coordinates x, y, z, rx, ry, rz")))?;
            return Ok(if owner == "base" {
                Param::Base(c)
            } else {
                Param::Tool(c)
            });
        }
        let Some(i) = self.rows.iter().position(|r| r.joint == owner) else {
            return Err(unknown(format!(
                "'{owner}' is not a moving joint of the chain ({})",
                self.joint_names().join(", ")
            )));
        };
        let rp = [
            RowParam::Theta,
            RowParam::D,
            RowParam::A,
            RowParam::Alpha,
            RowParam::Beta,
        ]
        .into_iter()
        .find(|p| p.as_str() == name)
        .ok_or_else(|| {
            unknown(format!(
                "a joint has theta, d, a, alpha, beta; not '{name}'"
            ))
        })?;
        let p = Param::Row(i, rp);
        match self.param_index(p) {
            Some(_) => Ok(p),
            None => Err(unknown(format!(
                "joint '{owner}' is a {} row, which has {}",
                self.rows[i].convention.as_str(),
                match self.rows[i].convention {
                    Convention::Dh => "theta, d, a, alpha (no beta)",
                    Convention::Hayati =>
                        "theta, a, alpha, beta (no d: its axis is parallel to the next)",
                }
            ))),
        }
    }

    /// The current value of a parameter (m or rad).
    pub fn get(&self, p: Param) -> f64 {
        match p {
            Param::Base(c) => frame_coord(&self.base, c),
            Param::Tool(c) => frame_coord(&self.tool, c),
            Param::Row(i, rp) => self.rows.get(i).map_or(0.0, |row| match rp {
                RowParam::Theta => row.theta,
                RowParam::D => row.d,
                RowParam::A => row.a,
                RowParam::Alpha => row.alpha,
                RowParam::Beta => row.beta,
            }),
        }
    }

    /// Sets a parameter (m or rad). Setting d of a hayati row or β of a dh
    /// row changes the row's geometry like any other parameter.
    pub fn set(&mut self, p: Param, value: f64) {
        match p {
            Param::Base(c) => *frame_coord_mut(&mut self.base, c) = value,
            Param::Tool(c) => *frame_coord_mut(&mut self.tool, c) = value,
            Param::Row(i, rp) => {
                if let Some(row) = self.rows.get_mut(i) {
                    match rp {
                        RowParam::Theta => row.theta = value,
                        RowParam::D => row.d = value,
                        RowParam::A => row.a = value,
                        RowParam::Alpha => row.alpha = value,
                        RowParam::Beta => row.beta = value,
                    }
                }
            }
        }
    }
}

fn frame_coord(f: &crate::frame::XyzRpy, c: FrameCoord) -> f64 {
    let i = c.index();
    if i < 3 {
        f.xyz[i]
    } else {
        f.rpy[i - 3]
    }
}

fn frame_coord_mut(f: &mut crate::frame::XyzRpy, c: FrameCoord) -> &mut f64 {
    let i = c.index();
    if i < 3 {
        &mut f.xyz[i]
    } else {
        &mut f.rpy[i - 3]
    }
}

impl fmt::Display for FrameCoord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
