//! Measurement files: CSV, a header row, one configuration a row.
//!
//! Columns: one per moving joint, named by its URDF name; for each marker k
//! (1, 2, ...), its position `x<k>,y<k>,z<k>` and optionally its orientation,
//! either `phix<k>,phiy<k>,phiz<k>` (roll, pitch, yaw as in URDF:
//! R = Rz(phiz)·Ry(phiy)·Rx(phix)) or `qw<k>,qx<k>,qy<k>,qz<k>`. A single
//! marker may be written without the number (`x,y,z`, ...). This is the
//! layout of the FIGAROH peer tool's files, which load unchanged.

use std::collections::BTreeMap;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::csv::{Row, Table, TableError};
use crate::measurement::{MarkerReading, Observation};

/// How to read a measurement file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileLayout {
    /// Metres per length unit of the file (1 for m, 0.001 for mm).
    pub length_unit_m: f64,
    /// Radians per angle unit of the file (1 for rad, π/180 for deg).
    pub angle_unit_rad: f64,
    /// Marker numbers to use (as in the column names); `None`: all.
    pub markers: Option<Vec<usize>>,
    /// Ignore columns that are neither joints nor markers (else an error).
    pub ignore_extra_columns: bool,
    /// Read orientations (pose data); they must then be present.
    pub orientation: bool,
}

/// A measurement file's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasurementFile {
    /// One observation a data row; reading i refers to `markers[i]`.
    pub observations: Vec<Observation>,
    /// Marker numbers as in the file, in reading order.
    pub markers: Vec<usize>,
}

/// What is wrong with a measurement file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeasurementFileError {
    /// The CSV itself is malformed.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A moving joint of the chain has no column.
    #[error("no column for joint '{joint}' (the header has: {header})")]
    MissingJoint {
        /// The joint.
        joint: String,
        /// The header, comma separated.
        header: String,
    },
    /// A column that is neither a joint nor a marker coordinate.
    #[error("column '{column}' is neither a joint of the chain nor a marker coordinate; set ignore_extra_columns: true to skip it")]
    ExtraColumn {
        /// The column.
        column: String,
    },
    /// No marker position columns.
    #[error("no marker position columns (x<k>, y<k>, z<k> or x, y, z)")]
    NoMarkers,
    /// A marker asked for is not in the file.
    #[error("marker {marker} is not in the file (it has markers {found})")]
    UnknownMarker {
        /// The marker number.
        marker: usize,
        /// The markers present.
        found: String,
    },
    /// The marker list to use is empty or names a marker twice.
    #[error("the markers to use, {list:?}, must name each marker once and at least one")]
    BadMarkerList {
        /// The list as given.
        list: Vec<usize>,
    },
    /// A marker lacks some of its columns.
    #[error("marker {marker}: column '{missing}' is missing")]
    IncompleteMarker {
        /// The marker number.
        marker: usize,
        /// The missing column.
        missing: String,
    },
    /// A marker has both orientation forms, or none when one is needed.
    #[error("marker {marker}: {problem}")]
    Orientation {
        /// The marker number.
        marker: usize,
        /// What is wrong.
        problem: String,
    },
    /// A quaternion that is far from unit length.
    #[error("line {line}: marker {marker}: quaternion of norm {norm:.4} is not a rotation")]
    BadQuaternion {
        /// File line.
        line: usize,
        /// The marker number.
        marker: usize,
        /// Its norm.
        norm: f64,
    },
    /// Both `x` and `x1` (the unnumbered marker is marker 1).
    #[error("columns '{a}' and '{b}' both name marker 1")]
    AmbiguousMarker {
        /// One column.
        a: String,
        /// The other.
        b: String,
    },
}

const FIELDS: [&str; 10] = [
    "x", "y", "z", "phix", "phiy", "phiz", "qw", "qx", "qy", "qz",
];

/// Splits a header name into (field, marker number) if it is a marker coordinate.
fn marker_column(name: &str) -> Option<(&'static str, usize)> {
    // Longest field names first, so "phix1" is not read as field "x".
    let mut fields = FIELDS;
    fields.sort_by_key(|f| std::cmp::Reverse(f.len()));
    for field in fields {
        if let Some(rest) = name.strip_prefix(field) {
            if rest.is_empty() {
                return Some((field, 1));
            }
            if rest.chars().all(|c| c.is_ascii_digit()) {
                return rest.parse().ok().filter(|&k| k > 0).map(|k| (field, k));
            }
        }
    }
    None
}

/// marker number -> field -> column.
type MarkerFields = BTreeMap<usize, BTreeMap<&'static str, usize>>;

/// The columns of one marker's reading.
struct MarkerCols {
    xyz: [usize; 3],
    rpy: Option<[usize; 3]>,
    quat: Option<[usize; 4]>,
}

/// Each joint's column, and every marker coordinate column by marker.
fn columns(
    header: &[String],
    joints: &[(&str, bool)],
    layout: &FileLayout,
) -> Result<(Vec<usize>, MarkerFields), MeasurementFileError> {
    let mut joint_cols = Vec::with_capacity(joints.len());
    for (name, _) in joints {
        let col = header.iter().position(|h| h == name).ok_or_else(|| {
            MeasurementFileError::MissingJoint {
                joint: name.to_string(),
                header: header.join(", "),
            }
        })?;
        joint_cols.push(col);
    }
    let mut markers = MarkerFields::new();
    for (c, name) in header.iter().enumerate() {
        if joint_cols.contains(&c) {
            continue;
        }
        match marker_column(name) {
            Some((field, k)) => {
                if let Some(&other) = markers.entry(k).or_default().get(field) {
                    return Err(MeasurementFileError::AmbiguousMarker {
                        a: header[other].clone(),
                        b: name.clone(),
                    });
                }
                markers.entry(k).or_default().insert(field, c);
            }
            None if layout.ignore_extra_columns => {}
            None => {
                return Err(MeasurementFileError::ExtraColumn {
                    column: name.clone(),
                })
            }
        }
    }
    if markers.is_empty() {
        return Err(MeasurementFileError::NoMarkers);
    }
    Ok((joint_cols, markers))
}

/// The marker numbers to read: the layout's list (checked), or all.
fn chosen_markers(
    markers: &MarkerFields,
    layout: &FileLayout,
) -> Result<Vec<usize>, MeasurementFileError> {
    let found: Vec<usize> = markers.keys().copied().collect();
    let Some(list) = &layout.markers else {
        return Ok(found);
    };
    let distinct: std::collections::BTreeSet<_> = list.iter().collect();
    if list.is_empty() || distinct.len() != list.len() {
        return Err(MeasurementFileError::BadMarkerList { list: list.clone() });
    }
    if let Some(k) = list.iter().find(|k| !markers.contains_key(k)) {
        return Err(MeasurementFileError::UnknownMarker {
            marker: *k,
            found: found
                .iter()
                .map(|k| k.to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    Ok(list.clone())
}

/// Marker `k`'s columns, complete and with one orientation form (if any).
fn marker_cols(
    k: usize,
    m: &BTreeMap<&'static str, usize>,
    orientation: bool,
) -> Result<MarkerCols, MeasurementFileError> {
    let get = |f: &str| m.get(f).copied();
    let need = |f: &str| {
        get(f).ok_or_else(|| MeasurementFileError::IncompleteMarker {
            marker: k,
            missing: format!("{f}{k}"),
        })
    };
    let xyz = [need("x")?, need("y")?, need("z")?];
    let has_rpy = ["phix", "phiy", "phiz"].iter().any(|f| get(f).is_some());
    let has_quat = ["qw", "qx", "qy", "qz"].iter().any(|f| get(f).is_some());
    if has_rpy && has_quat {
        return Err(MeasurementFileError::Orientation {
            marker: k,
            problem: "has both phix/phiy/phiz and qw/qx/qy/qz columns".into(),
        });
    }
    let rpy = if has_rpy {
        Some([need("phix")?, need("phiy")?, need("phiz")?])
    } else {
        None
    };
    let quat = if has_quat {
        Some([need("qw")?, need("qx")?, need("qy")?, need("qz")?])
    } else {
        None
    };
    if orientation && rpy.is_none() && quat.is_none() {
        return Err(MeasurementFileError::Orientation {
            marker: k,
            problem: "pose measurements need orientation columns (phix/phiy/phiz or qw/qx/qy/qz)"
                .into(),
        });
    }
    Ok(MarkerCols { xyz, rpy, quat })
}

/// The orientation of one reading, if the layout reads orientations.
fn orientation(
    row: &Row,
    header: &[String],
    mc: &MarkerCols,
    layout: &FileLayout,
    marker: usize,
) -> Result<Option<UnitQuaternion<f64>>, MeasurementFileError> {
    if !layout.orientation {
        return Ok(None);
    }
    let num = |c: usize| row.number(c, &header[c]);
    if let Some(r) = mc.rpy {
        let a = layout.angle_unit_rad;
        return Ok(Some(UnitQuaternion::from_euler_angles(
            num(r[0])? * a,
            num(r[1])? * a,
            num(r[2])? * a,
        )));
    }
    let Some(qc) = mc.quat else {
        return Ok(None);
    };
    let q = Quaternion::new(num(qc[0])?, num(qc[1])?, num(qc[2])?, num(qc[3])?);
    let norm = q.norm();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(MeasurementFileError::BadQuaternion {
            line: row.line(),
            marker,
            norm,
        });
    }
    Ok(Some(UnitQuaternion::from_quaternion(q)))
}

/// Reads a measurement file for a chain with joints `joints` (name, is
/// prismatic). Only the joint and marker columns are parsed as numbers.
pub fn read(
    text: &str,
    joints: &[(&str, bool)],
    layout: &FileLayout,
) -> Result<MeasurementFile, MeasurementFileError> {
    let mut table = Table::new(text)?;
    let header = table.header().to_vec();
    let (joint_cols, markers) = columns(&header, joints, layout)?;
    let chosen = chosen_markers(&markers, layout)?;
    let cols = chosen
        .iter()
        .map(|&k| marker_cols(k, &markers[&k], layout.orientation))
        .collect::<Result<Vec<_>, _>>()?;
    let mut observations = Vec::new();
    for row in table.rows() {
        let row = row?;
        let num = |c: usize| row.number(c, &header[c]);
        let q = joint_cols
            .iter()
            .zip(joints)
            .map(|(&c, (_, prismatic))| {
                let unit = if *prismatic {
                    layout.length_unit_m
                } else {
                    layout.angle_unit_rad
                };
                num(c).map(|v| v * unit)
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let mut readings = Vec::with_capacity(cols.len());
        for (i, mc) in cols.iter().enumerate() {
            let position = Vector3::new(num(mc.xyz[0])?, num(mc.xyz[1])?, num(mc.xyz[2])?)
                * layout.length_unit_m;
            readings.push(MarkerReading {
                marker: i,
                position,
                orientation: orientation(&row, &header, mc, layout, chosen[i])?,
            });
        }
        observations.push(Observation {
            q,
            readings,
            line: Some(row.line()),
        });
    }
    if observations.is_empty() {
        return Err(TableError::NoRows.into());
    }
    Ok(MeasurementFile {
        observations,
        markers: chosen,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> FileLayout {
        FileLayout {
            length_unit_m: 1.0,
            angle_unit_rad: 1.0,
            markers: None,
            ignore_extra_columns: false,
            orientation: false,
        }
    }

    #[test]
    fn reads_numbered_and_plain_markers() {
        let text = "x1,y1,z1,x2,y2,z2,j1,j2\n1,2,3,4,5,6,0.1,0.2\n";
        let f = read(text, &[("j1", false), ("j2", true)], &layout()).unwrap();
        assert_eq!(f.markers, [1, 2]);
        assert_eq!(f.observations[0].q, [0.1, 0.2]);
        assert_eq!(
            f.observations[0].readings[1].position,
            Vector3::new(4.0, 5.0, 6.0)
        );
        let mm = FileLayout {
            length_unit_m: 1e-3,
            angle_unit_rad: std::f64::consts::PI / 180.0,
            ..layout()
        };
        let f = read(
            "j1,j2,x,y,z\n90,500,1000,0,0\n",
            &[("j1", false), ("j2", true)],
            &mm,
        )
        .unwrap();
        assert!((f.observations[0].q[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((f.observations[0].q[1] - 0.5).abs() < 1e-15);
        assert!((f.observations[0].readings[0].position.x - 1.0).abs() < 1e-15);
    }

    /// Columns that are skipped are not parsed: a capture's timestamps and
    /// quoted labels may hold anything.
    #[test]
    fn skipped_columns_are_not_parsed() {
        let text = "time,label,j1,x,y,z\n2026-12-15T06:00:00Z,\"pose 1, left\",0.5,1,2,3\n";
        let skip = FileLayout {
            ignore_extra_columns: true,
            ..layout()
        };
        let f = read(text, &[("j1", false)], &skip).unwrap();
        assert_eq!(f.observations[0].q, [0.5]);
        assert_eq!(
            f.observations[0].readings[0].position,
            Vector3::new(1.0, 2.0, 3.0)
        );
        let e = read(text, &[("j1", false)], &layout())
            .unwrap_err()
            .to_string();
        assert!(e.contains("column 'time'"), "{e}");
    }

    #[test]
    fn orientation_forms_agree() {
        let (r, p, y) = (0.3, -0.4, 1.2);
        let q = UnitQuaternion::from_euler_angles(r, p, y);
        let with = |header: &str, values: String| {
            let l = FileLayout {
                orientation: true,
                ..layout()
            };
            read(&format!("j,{header}\n0,{values}\n"), &[("j", false)], &l)
                .unwrap()
                .observations[0]
                .readings[0]
                .orientation
                .unwrap()
        };
        let a = with("x,y,z,phix,phiy,phiz", format!("0,0,0,{r},{p},{y}"));
        let b = with(
            "x,y,z,qw,qx,qy,qz",
            format!("0,0,0,{},{},{},{}", q.w, q.i, q.j, q.k),
        );
        assert!(a.angle_to(&q) < 1e-12 && b.angle_to(&q) < 1e-12);
    }

    #[test]
    fn errors_name_what_is_wrong() {
        let j = [("j1", false)];
        let e = |text: &str, l: &FileLayout| read(text, &j, l).unwrap_err().to_string();
        assert!(e("x,y,z\n0,0,0\n", &layout()).contains("no column for joint 'j1'"));
        assert!(e("j1,x,y,z,temp\n0,0,0,0,20\n", &layout()).contains("column 'temp'"));
        assert!(read(
            "j1,x,y,z,temp\n0,0,0,0,20\n",
            &j,
            &FileLayout {
                ignore_extra_columns: true,
                ..layout()
            }
        )
        .is_ok());
        assert!(e("j1,x1,y1\n0,0,0\n", &layout()).contains("'z1' is missing"));
        assert!(e("j1,x,y,z,x1\n0,0,0,0,0\n", &layout()).contains("both name marker 1"));
        assert!(e("j1,x,y,z\n0,0,nan,0\n", &layout()).contains("line 2"));
        assert!(e("j1,x,y,z\n0,0,0\n", &layout()).contains("line 2"));
        let pose = FileLayout {
            orientation: true,
            ..layout()
        };
        assert!(e("j1,x,y,z\n0,0,0,0\n", &pose).contains("orientation columns"));
        assert!(e("j1,x,y,z,qw,qx,qy,qz\n0,0,0,0,2,0,0,0\n", &pose).contains("norm 2.0000"));
        let two = FileLayout {
            markers: Some(vec![3]),
            ..layout()
        };
        assert!(e("j1,x1,y1,z1\n0,0,0,0\n", &two).contains("marker 3 is not in the file"));
        assert!(e("j1\n0\n", &layout()).contains("no marker position columns"));
    }
}
