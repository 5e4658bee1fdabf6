//! The manifest of an output folder, [`crate::MANIFEST`]: which files
//! robocal wrote there (`written`: name → sha256 of the bytes it wrote) and
//! where each came from (`from`: name → [`Origin`], the command and the
//! calibration it was derived from).

use std::collections::BTreeMap;

/// Where a file robocal wrote came from: the command that wrote it and,
/// for a file derived from a saved calibration (the run's own outputs, an
/// export, the page, a compensated program), the sha256 of that
/// calibration file's bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Origin {
    /// The robocal command (`run`, `export`, `report`, `compensate`, …).
    pub command: String,
    /// sha256 of the calibration.json (or report.json) the file was
    /// derived from, if it was.
    pub calibration_sha256: Option<String>,
}

impl Origin {
    /// A file `command` wrote from nothing saved.
    pub fn command(command: &str) -> Origin {
        Origin {
            command: command.to_string(),
            calibration_sha256: None,
        }
    }

    /// A file `command` derived from the calibration whose bytes hash to
    /// `sha256`.
    pub fn derived(command: &str, sha256: &str) -> Origin {
        Origin {
            command: command.to_string(),
            calibration_sha256: Some(sha256.to_string()),
        }
    }

    fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::json!({ "command": self.command });
        if let Some(h) = &self.calibration_sha256 {
            v["calibration_sha256"] = h.clone().into();
        }
        v
    }

    fn from_json(v: &serde_json::Value) -> Option<Origin> {
        Some(Origin {
            command: v.get("command")?.as_str()?.to_string(),
            calibration_sha256: match v.get("calibration_sha256") {
                None => None,
                Some(h) => Some(h.as_str()?.to_string()),
            },
        })
    }
}

/// What a manifest says.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Manifest {
    /// File name → sha256 of what robocal wrote.
    pub(crate) written: BTreeMap<String, String>,
    /// File name → where it came from (files written before origins were
    /// recorded have none).
    pub(crate) from: BTreeMap<String, Origin>,
}

impl Manifest {
    /// The manifest in `bytes` (a UTF-8 byte-order mark allowed), or why
    /// it is none: not JSON, or no `written` table. An entry that is not
    /// robocal's shape is left out (its file then needs `force`).
    pub(crate) fn parse(bytes: &[u8]) -> Result<Manifest, String> {
        let bytes = bytes.strip_prefix("\u{feff}".as_bytes()).unwrap_or(bytes);
        let v = serde_json::from_slice::<serde_json::Value>(bytes)
            .map_err(|e| format!("not a robocal manifest ({e})"))?;
        if !v.get("written").is_some_and(serde_json::Value::is_object) {
            return Err("not a robocal manifest (no `written` table)".into());
        }
        let map = |key: &str| v.get(key).and_then(|m| m.as_object()).cloned();
        let written = map("written")
            .map(|m| {
                m.iter()
                    .filter_map(|(k, v)| Some((k.clone(), v.as_str()?.to_string())))
                    .collect()
            })
            .unwrap_or_default();
        let from = map("from")
            .map(|m| {
                m.iter()
                    .filter_map(|(k, v)| Some((k.clone(), Origin::from_json(v)?)))
                    .collect()
            })
            .unwrap_or_default();
        Ok(Manifest { written, from })
    }

    /// Forgets `name`.
    pub(crate) fn remove(&mut self, name: &str) {
        self.written.remove(name);
        self.from.remove(name);
    }

    /// The manifest's text.
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let from: serde_json::Map<String, serde_json::Value> = self
            .from
            .iter()
            .map(|(k, o)| (k.clone(), o.to_json()))
            .collect();
        let json = serde_json::json!({
            "about": "files robocal wrote in this folder and the sha256 of their contents; robocal replaces only these, unless --force. `from`: the command that wrote each, and the sha256 of the calibration it was derived from",
            "written": self.written,
            "from": from,
        });
        let mut text = serde_json::to_string_pretty(&json).unwrap_or_default();
        text.push('\n');
        text.into_bytes()
    }
}
