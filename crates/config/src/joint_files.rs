//! Files of joint configurations: the poses a plan writes
//! (`robocal plan`'s poses.csv), the candidates a user brings
//! (`plan.candidates`) and the configurations a simulation measures at
//! (`measurements.source.simulate.poses_file`).
//!
//! The layout is the joint columns of a measurement file: a header naming
//! every moving joint of the chain by its URDF name, then one configuration
//! a row, in rad (revolute) and m (prismatic). No other column is accepted
//! (a typo in a joint name would otherwise be a silent column). Values
//! outside the URDF limits are refused, naming the line.

use std::path::Path;

use robocal_model::{JointKind, SerialChain};
use robocal_solver::csv::Table;
use robocal_solver::measurement_file::MeasurementFileError;

use robocal_common::input::{read_text, InputText, NamedBy, MAX_MEASUREMENT_BYTES};

use crate::error::{ConfigError, DataProblem};

/// Most configurations such a file may hold.
pub const MAX_CONFIGURATIONS: usize = 1_000_000;

/// Configurations read from a file.
#[derive(Clone, Debug)]
pub struct ConfigurationFile {
    /// The file (joined to the configuration's folder).
    pub input: InputText,
    /// One configuration a row, SI, in chain joint order.
    pub configurations: Vec<Vec<f64>>,
    /// The file line of each.
    pub lines: Vec<usize>,
}

/// Reads the configurations of `path`; `by` names the configuration file
/// and key that point to it.
pub fn read(
    path: &Path,
    by: NamedBy,
    chain: &SerialChain,
) -> Result<ConfigurationFile, ConfigError> {
    let input = read_text(path, MAX_MEASUREMENT_BYTES, Some(by))?;
    let (configurations, lines) = parse(&input.text, &input.path, chain)?;
    Ok(ConfigurationFile {
        input,
        configurations,
        lines,
    })
}

fn table_error(path: &Path) -> impl Fn(robocal_solver::TableError) -> ConfigError + '_ {
    move |e| ConfigError::Measurements {
        path: path.to_path_buf(),
        cause: MeasurementFileError::Table(e),
    }
}

/// The configurations of CSV `text` (read from `path`, for messages) and
/// their lines.
pub fn parse(
    text: &str,
    path: &Path,
    chain: &SerialChain,
) -> Result<(Vec<Vec<f64>>, Vec<usize>), ConfigError> {
    let mut table = Table::new(text).map_err(table_error(path))?;
    let header = table.header().to_vec();
    let mut columns = Vec::with_capacity(chain.joints.len());
    for j in &chain.joints {
        let col = table
            .column(&j.name)
            .ok_or_else(|| ConfigError::Measurements {
                path: path.to_path_buf(),
                cause: MeasurementFileError::MissingJoint {
                    joint: j.name.clone(),
                    header: header.join(","),
                },
            })?;
        columns.push(col);
    }
    if let Some(extra) = header
        .iter()
        .find(|h| !chain.joints.iter().any(|j| &j.name == *h))
    {
        return Err(ConfigError::Data {
            path: path.to_path_buf(),
            line: None,
            problem: Box::new(DataProblem::NotAJointColumn {
                column: extra.clone(),
                chain: chain.joint_names().iter().map(|n| n.to_string()).collect(),
            }),
        });
    }
    let (mut out, mut lines) = (Vec::new(), Vec::new());
    for row in table.rows() {
        let row = row.map_err(table_error(path))?;
        let mut q = Vec::with_capacity(columns.len());
        for (j, &col) in chain.joints.iter().zip(&columns) {
            let v = row.number(col, &j.name).map_err(table_error(path))?;
            if !j.within_limits(v) {
                let unit = match j.kind {
                    JointKind::Revolute => "rad",
                    JointKind::Prismatic => "m",
                };
                return Err(ConfigError::Data {
                    path: path.to_path_buf(),
                    line: Some(row.line()),
                    problem: Box::new(DataProblem::ConfigurationOutsideLimits {
                        joint: j.name.clone(),
                        value: v,
                        unit,
                        lower: j.lower,
                        upper: j.upper,
                    }),
                });
            }
            q.push(v);
        }
        if out.len() == MAX_CONFIGURATIONS {
            return Err(ConfigError::Data {
                path: path.to_path_buf(),
                line: Some(row.line()),
                problem: Box::new(DataProblem::TooManyConfigurations {
                    limit: MAX_CONFIGURATIONS,
                }),
            });
        }
        out.push(q);
        lines.push(row.line());
    }
    if out.is_empty() {
        return Err(ConfigError::Data {
            path: path.to_path_buf(),
            line: None,
            problem: Box::new(DataProblem::NoConfigurations),
        });
    }
    Ok((out, lines))
}

/// The CSV text of `configurations`: the joint names, then one row each,
/// every number in its shortest form that reads back exactly.
pub fn csv(joint_names: &[&str], configurations: &[Vec<f64>]) -> String {
    let mut out = robocal_common::text::CsvText::new();
    out.record(joint_names);
    for q in configurations {
        out.record(q.iter().map(|&v| robocal_common::text::number(v)));
    }
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> SerialChain {
        let text = r#"<robot name="r">
          <link name="a"/><link name="b"/><link name="c"/>
          <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
          <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/>
            <origin xyz="0 0 0.5"/><axis xyz="1 0 0"/><limit lower="0" upper="0.2" effort="1" velocity="1"/></joint>
        </robot>"#;
        let tree = robocal_model::urdf::parse_str(text).unwrap();
        SerialChain::from_tree(&tree, None, None).unwrap()
    }

    #[test]
    fn configurations_read_back_exactly_and_bad_rows_name_their_line() {
        let c = chain();
        let qs = vec![vec![0.1, 0.05], vec![-1.0 / 3.0, 0.2]];
        let text = csv(&c.joint_names(), &qs);
        let (back, lines) = parse(&text, Path::new("p.csv"), &c).unwrap();
        assert_eq!(back, qs, "shortest round-trip form");
        assert_eq!(lines, [2, 3]);
        // Columns in any order.
        let (back, _) = parse("j2,j1\n0.1,0.5\n", Path::new("p.csv"), &c).unwrap();
        assert_eq!(back, [vec![0.5, 0.1]]);
        for (bad, says) in [
            ("j1\n0.1\n", "no column for joint 'j2'"),
            ("j1,j2,x\n0,0,0\n", "column 'x' is not a moving joint"),
            (
                "j1,j2\n0,0\n1.5,0\n",
                "p.csv line 3: joint 'j1' = 1.5 rad is outside",
            ),
            ("j1,j2\n0,nan\n", "line 2"),
            ("j1,j2\n", "no configurations"),
        ] {
            let e = parse(bad, Path::new("p.csv"), &c).unwrap_err().to_string();
            assert!(e.contains(says), "{bad:?}: {e}");
        }
    }
}
