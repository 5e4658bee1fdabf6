//! A transaction on an output folder ([`crate::Folder::begin`]): the lock
//! held from the first read to the commit, so that what a command reads
//! from the folder and what it writes there belong to one state of it.

use std::collections::BTreeMap;
use std::path::Path;

use crate::manifest::Manifest;
use crate::{content_hash, Error, Folder, Locked, Origin, MANIFEST};

/// A folder held by one process, from [`Folder::begin`] until written or
/// dropped.
pub struct Transaction<'a> {
    pub(crate) folder: &'a Folder,
    pub(crate) _lock: Locked,
}

impl Transaction<'_> {
    /// The folder.
    pub fn folder(&self) -> &Folder {
        self.folder
    }

    /// Checks that `names` may be written (see [`Folder::check`]); under
    /// the lock, nothing can change before the write.
    pub fn check(&self, names: &[&str], force: bool) -> Result<(), Error> {
        self.folder.check_files(names, force)
    }

    /// sha256 of the file `name` as it is now (none if it is not there).
    pub fn hash_now(&self, name: &str) -> Option<String> {
        self.folder.hash_now(name)
    }

    /// Refuses to put files derived from the calibration whose bytes hash
    /// to `sha256` (read from `source`) into this folder if its calibration
    /// file `name` holds another: under the lock, so no run can replace it
    /// between this check and the commit.
    pub fn check_source(&self, name: &str, sha256: &str, source: &Path) -> Result<(), Error> {
        let Some(there) = self.hash_now(name) else {
            return Ok(());
        };
        if there == sha256 {
            return Ok(());
        }
        let path = self.folder.dir().join(name);
        let same = matches!((path.canonicalize(), source.canonicalize()), (Ok(a), Ok(b)) if a == b);
        Err(if same {
            Error::CalibrationChanged { path }
        } else {
            Error::OtherCalibration {
                path,
                there,
                from_file: source.to_path_buf(),
                sha256: sha256.to_string(),
            }
        })
    }

    /// Where the file `name` came from, if robocal wrote it, unchanged
    /// since, and recorded its origin.
    pub fn origin(&self, name: &str) -> Option<Origin> {
        self.folder.origin(name)
    }

    /// Every file robocal wrote here, unchanged since, with its recorded
    /// origin.
    pub fn origins(&self) -> BTreeMap<String, Origin> {
        let manifest = self.folder.manifest();
        manifest
            .from
            .iter()
            .filter(|(name, _)| self.folder.is_ours(&manifest, name))
            .map(|(n, o)| (n.clone(), o.clone()))
            .collect()
    }

    /// Writes `files` as [`Folder::write`] does, under this transaction's
    /// lock, and ends it.
    pub fn write(
        self,
        files: &[(String, Vec<u8>)],
        withdraw: &[String],
        force: bool,
        origin: &Origin,
    ) -> Result<Vec<String>, Error> {
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        self.check(&names, force)?;
        let folder = self.folder;
        let mut manifest: Manifest = folder.manifest_for(force)?;
        let removed: Vec<String> = withdraw
            .iter()
            .filter(|n| !names.contains(&n.as_str()) && folder.is_ours(&manifest, n))
            .cloned()
            .collect();
        let remove: Vec<(String, String)> = removed
            .iter()
            .filter_map(|n| Some((n.clone(), manifest.written.get(n)?.clone())))
            .collect();
        for n in &removed {
            manifest.remove(n);
        }
        // Entries of files no longer there are forgotten.
        manifest.written.retain(|n, _| folder.path(n).exists());
        manifest.from.retain(|n, _| folder.path(n).exists());
        for (name, bytes) in files {
            manifest.written.insert(name.clone(), content_hash(bytes));
            manifest.from.insert(name.clone(), origin.clone());
        }
        // Borrowed, never copied: a large output is held once.
        let manifest_bytes = manifest.to_bytes();
        let mut all: Vec<(&str, &[u8])> = files
            .iter()
            .map(|(n, b)| (n.as_str(), b.as_slice()))
            .collect();
        all.push((MANIFEST, &manifest_bytes));
        let journal = folder.prepare(&all, remove)?;
        folder.commit(&journal)?;
        Ok(removed)
    }
}
