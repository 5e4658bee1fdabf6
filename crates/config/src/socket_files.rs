//! Tracker-free socket campaigns as MUKCa records them: a folder with one
//! subfolder per placement of a block of sockets on the table, each holding
//! `hole_0.csv`, `hole_1.csv`, … (one per socket): headerless joint rows,
//! one configuration a row, in which the ball on the hand sits in that
//! socket ([`robocal_solver::point_groups`]). Subfolders without any socket
//! file, and files beside the placements (a licence, the URDF), are not
//! placements and are passed over; placements are taken in name order.

use std::path::{Path, PathBuf};

use robocal_common::input::{read_text, InputText, NamedBy, MAX_MEASUREMENT_BYTES};
use robocal_solver::point_groups::{parse_joint_rows, PointGroup};

use crate::error::{ConfigError, PointGroupProblem};

/// One placement of the block: its name and one point group a socket.
#[derive(Clone, Debug)]
pub struct Placement {
    /// The subfolder's name.
    pub name: String,
    /// Each socket's file and its group (named `placement/hole_k`).
    pub sockets: Vec<(InputText, PointGroup)>,
}

/// A socket campaign read from its folder.
#[derive(Clone, Debug)]
pub struct SocketCampaign {
    /// The folder.
    pub dir: PathBuf,
    /// Its placements, in name order.
    pub placements: Vec<Placement>,
}

/// The socket file of socket `k`.
pub fn socket_file(k: usize) -> String {
    format!("hole_{k}.csv")
}

/// Reads the campaign in `dir` of a block with `sockets` sockets, for a
/// chain of `joints` moving joints; `by` names the configuration key.
pub fn read(
    dir: &Path,
    by: &NamedBy,
    sockets: usize,
    joints: usize,
) -> Result<SocketCampaign, ConfigError> {
    let problem = |path: &Path, cause: PointGroupProblem| ConfigError::PointGroups {
        path: path.to_path_buf(),
        cause,
    };
    let entries = std::fs::read_dir(dir).map_err(|cause| robocal_common::InputError::Read {
        path: dir.to_path_buf(),
        by: Some(by.clone()),
        cause,
    })?;
    let mut folders: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .filter(|p| (0..sockets).any(|k| p.join(socket_file(k)).is_file()))
        .collect();
    folders.sort();
    if folders.is_empty() {
        return Err(problem(dir, PointGroupProblem::NoPlacements { sockets }));
    }
    let mut placements = Vec::with_capacity(folders.len());
    for folder in folders {
        let name = folder
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut groups = Vec::with_capacity(sockets);
        for k in 0..sockets {
            let path = folder.join(socket_file(k));
            if !path.is_file() {
                return Err(problem(
                    &folder,
                    PointGroupProblem::MissingSocket {
                        placement: name.clone(),
                        file: socket_file(k),
                        sockets,
                    },
                ));
            }
            let input = read_text(&path, MAX_MEASUREMENT_BYTES, Some(by.clone()))?;
            let readings = parse_joint_rows(&input.text, joints)
                .map_err(|e| problem(&input.path, PointGroupProblem::Rows(e)))?;
            let group = PointGroup {
                name: format!("{name}/hole_{k}"),
                readings,
            };
            groups.push((input, group));
        }
        placements.push(Placement {
            name,
            sockets: groups,
        });
    }
    Ok(SocketCampaign {
        dir: dir.to_path_buf(),
        placements,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn by() -> NamedBy {
        NamedBy {
            config: PathBuf::from("c.yaml"),
            key: "measurements.source.sockets".into(),
        }
    }

    fn repo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    /// The shipped MUKCa Panda campaign: 9 placements of 2 sockets, their
    /// rows counted by a second route (the files' non-empty lines).
    #[test]
    fn the_mukca_campaign_reads_as_nine_placements_of_two_sockets() {
        let dir = repo().join("tests/data/mukca-panda");
        let c = read(&dir, &by(), 2, 7).unwrap();
        let names: Vec<&str> = c.placements.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names.len(), 9, "{names:?}");
        assert!(names.windows(2).all(|w| w[0] < w[1]));
        let mut total = 0;
        for p in &c.placements {
            for (k, (input, group)) in p.sockets.iter().enumerate() {
                let lines = std::fs::read_to_string(dir.join(&p.name).join(socket_file(k)))
                    .unwrap()
                    .lines()
                    .filter(|l| !l.trim().is_empty())
                    .count();
                assert_eq!(group.readings.len(), lines, "{}", group.name);
                assert_eq!(group.name, format!("{}/hole_{k}", p.name));
                assert!(group.readings.iter().all(|r| r.q.len() == 7));
                assert!(input.path.ends_with(socket_file(k)));
                total += lines;
            }
        }
        assert_eq!(total, 559);
    }

    #[test]
    fn bad_campaigns_name_the_folder_or_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let none = read(dir.path(), &by(), 2, 2).unwrap_err().to_string();
        assert!(
            none.contains("no placement found") && none.contains("hole_1.csv"),
            "{none}"
        );
        let spot = dir.path().join("spot");
        std::fs::create_dir(&spot).unwrap();
        std::fs::write(spot.join("hole_0.csv"), "0,1\n1,2\n").unwrap();
        let missing = read(dir.path(), &by(), 2, 2).unwrap_err().to_string();
        assert!(
            missing.contains("placement spot has no hole_1.csv"),
            "{missing}"
        );
        std::fs::write(spot.join("hole_1.csv"), "0,1\n1,2,3\n").unwrap();
        let columns = read(dir.path(), &by(), 2, 2).unwrap_err().to_string();
        assert!(
            columns.contains("hole_1.csv: line 2: 3 values, but the chain has 2"),
            "{columns}"
        );
        std::fs::write(spot.join("hole_1.csv"), "0,1\n").unwrap();
        let one = read(dir.path(), &by(), 2, 2).unwrap_err().to_string();
        assert!(one.contains("hole_1.csv: 1 reading(s)"), "{one}");
    }
}
