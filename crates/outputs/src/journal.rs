//! The journal of a transaction: the renames and removals that complete
//! it, written at the commit point and redone by the next writer if the
//! process was killed.

use std::path::Path;

use crate::{check_name, Error, TEMP_PREFIX};

/// What the journal of a transaction says.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Journal {
    /// (temporary, final) names, in order.
    pub(crate) renames: Vec<(String, String)>,
    /// Files to remove after the renames, each with the sha256 robocal
    /// wrote it with: one that holds anything else is left alone, so a
    /// journal cannot remove a file robocal did not write.
    pub(crate) remove: Vec<(String, String)>,
}

impl Journal {
    pub(crate) fn to_bytes(&self) -> Vec<u8> {
        let json = serde_json::json!({
            "about": "a robocal write in progress: these renames complete it (robocal redoes them if the writer was killed)",
            "renames": self.renames,
            "remove": self.remove,
        });
        let mut text = serde_json::to_string_pretty(&json).unwrap_or_default();
        text.push('\n');
        text.into_bytes()
    }

    pub(crate) fn parse(path: &Path, bytes: &[u8]) -> Result<Journal, Error> {
        let bad = |why: &str| Error::BadJournal {
            path: path.to_path_buf(),
            why: why.to_string(),
        };
        let v: serde_json::Value = serde_json::from_slice(bytes)
            .map_err(|e| bad(&format!("not a robocal journal ({e})")))?;
        let names = |key: &str| -> Result<Vec<serde_json::Value>, Error> {
            v.get(key)
                .and_then(|x| x.as_array())
                .cloned()
                .ok_or_else(|| bad(&format!("no `{key}` list")))
        };
        let text = |x: &serde_json::Value| -> Result<String, Error> {
            x.as_str()
                .map(str::to_string)
                .ok_or_else(|| bad("a name is not text"))
        };
        let mut journal = Journal::default();
        for pair in names("renames")? {
            let pair = pair
                .as_array()
                .ok_or_else(|| bad("a rename is not a pair"))?;
            let [tmp, target] = pair.as_slice() else {
                return Err(bad("a rename is not a pair"));
            };
            let (tmp, target) = (text(tmp)?, text(target)?);
            // Only robocal's temporaries, only names inside the folder.
            let plain = |n: &str| {
                !n.is_empty() && !n.contains('/') && !n.contains('\\') && n != "." && n != ".."
            };
            if !tmp.starts_with(TEMP_PREFIX) || !plain(&tmp) || !plain(&target) {
                return Err(bad("a rename leaves the folder or is not robocal's"));
            }
            journal.renames.push((tmp, target));
        }
        for entry in names("remove")? {
            // [name, sha256]; a bare name (a journal of an earlier robocal)
            // is checked, then left: without its hash nothing is removed.
            let (name, hash) = match entry.as_array().map(Vec::as_slice) {
                Some([name, hash]) => (text(name)?, Some(text(hash)?)),
                _ => (text(&entry)?, None),
            };
            check_name(&name).map_err(|e| bad(&e.to_string()))?;
            if let Some(hash) = hash {
                journal.remove.push((name, hash));
            }
        }
        Ok(journal)
    }
}
