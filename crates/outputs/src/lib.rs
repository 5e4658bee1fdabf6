//! robocal-outputs: output folders that survive anything.
//!
//! A run writes a set of files into one folder as a transaction, the way a
//! database commits:
//!
//! 1. take the folder's lock, [`LOCK`] (an advisory `flock`; a second writer
//!    waits [`LOCK_WAIT`], then is refused);
//! 2. finish any transaction a killed process left ([`JOURNAL`] present:
//!    redo its renames), and remove stale temporaries ([`TEMP_PREFIX`]);
//! 3. check that every output may be replaced: a file is replaced only if
//!    the manifest, [`MANIFEST`], says robocal wrote exactly these bytes
//!    (a rerun replaces its own outputs), unless forced;
//! 4. write every file, and the new manifest, to a temporary beside it,
//!    flushed to disk;
//! 5. write the journal, naming every rename, flushed: the commit point;
//! 6. rename every temporary over its file (the manifest last), remove the
//!    withdrawn files, flush the folder;
//! 7. remove the journal.
//!
//! A kill before step 5 leaves only temporaries, which the next writer
//! removes: the folder is as it was. A kill after step 5 leaves a journal,
//! and the next writer (or [`Folder::recover`]) completes the renames before
//! anything else: the folder then holds the killed run's complete set.
//! Each file on its own is always either its old or its new complete
//! version, since a rename replaces it in one step.
//!
//! A command that reads the folder and writes there holds the lock from
//! its first read to its commit ([`Folder::begin`] and [`Transaction`]);
//! one that only reads takes it for the read ([`Folder::read_lock`]).
//! Either way an interrupted transaction is completed first, so a command
//! never reads a half-committed set. The manifest also records where each
//! file came from ([`Origin`]: the command, and the sha256 of the
//! calibration it was derived from), so a folder's files can be checked
//! against the calibration beside them.
//!
//! Names are confined to the folder ([`check_name`]): a configuration
//! cannot make robocal write anywhere else.
//!
//! For tests only: `ROBOCAL_TEST_PAUSE_AT=N` makes the writer stop at step
//! N of [`STEPS`] and wait to be killed (it says so on stderr; with
//! `ROBOCAL_TEST_PAUSE_MS=M` it goes on after M ms), and
//! `ROBOCAL_TEST_WRITE_DELAY_MS` makes it wait after each temporary.

mod journal;
mod manifest;
mod transaction;

pub use manifest::Origin;
pub use transaction::Transaction;

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use journal::Journal;
use manifest::Manifest;

/// The manifest kept in every output folder: file name → content hash
/// (`written`) and file name → origin (`from`, [`Origin`]).
pub const MANIFEST: &str = ".robocal-manifest.json";
/// The lock file of an output folder.
pub const LOCK: &str = ".robocal-lock";
/// The journal of a transaction in progress.
pub const JOURNAL: &str = ".robocal-journal.json";
/// The start of every temporary file's name.
pub const TEMP_PREFIX: &str = ".robocal-tmp.";
/// How long a writer waits for another one's lock before it gives up.
pub const LOCK_WAIT: Duration = Duration::from_secs(5);

/// The numbered steps of [`Folder::write`] for n files (with the manifest),
/// as `ROBOCAL_TEST_PAUSE_AT` counts them: 1 locked; 2 recovered and
/// cleaned; 3 … n+2 temporaries created; n+3 … 2n+2 temporaries written
/// and flushed; 2n+3 journal written (committed); 2n+4 … 3n+3 renames;
/// 3n+4 withdrawn files removed; 3n+5 journal removed.
pub const STEPS: &str =
    "locked, recovered, created×n, written×n, committed, renamed×n, withdrawn, done";

/// What went wrong, and where.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An output name that is not a plain file name inside the folder.
    #[error("'{name}' {why}: an output name is a plain file name inside the output folder")]
    BadName {
        /// The name.
        name: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// Two outputs with one name.
    #[error("two outputs would both be written to {}: give them different names", path.display())]
    Duplicate {
        /// The path.
        path: PathBuf,
    },
    /// The output folder is a file.
    #[error("the output folder {} is a file, not a folder", dir.display())]
    NotAFolder {
        /// The folder.
        dir: PathBuf,
    },
    /// A folder where an output (or robocal's own file) should be.
    #[error("cannot write {}: it is a folder", path.display())]
    IsAFolder {
        /// The path.
        path: PathBuf,
    },
    /// A file robocal did not write, or changed since, in the way.
    #[error("{} exists and robocal did not write it (or it was changed since): not overwriting it; move it away, choose another --out, or pass --force", path.display())]
    InTheWay {
        /// The file.
        path: PathBuf,
    },
    /// A file an earlier robocal wrote, whose manifest hash (FNV-1a) this
    /// one cannot check.
    #[error("{} was written by an earlier robocal, whose manifest records another kind of hash (FNV-1a, now sha256): robocal cannot tell whether it was changed since; pass --force once to replace it", path.display())]
    EarlierManifest {
        /// The file.
        path: PathBuf,
    },
    /// A link where robocal's lock file should be.
    #[error("{} is a symbolic link: robocal's lock must be a plain file; remove it", path.display())]
    Link {
        /// The path.
        path: PathBuf,
    },
    /// Another robocal process holds the folder.
    #[error("another robocal run is writing to {} (it holds {}); waited {} s: try again when it is done", dir.display(), LOCK, waited.as_secs())]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// How long this one waited.
        waited: Duration,
    },
    /// A calibration replaced while a command derived files from it.
    #[error("{} changed while robocal read it (another robocal run wrote a new calibration there): nothing was written; run the command again", path.display())]
    CalibrationChanged {
        /// The calibration.
        path: PathBuf,
    },
    /// A folder that holds another calibration than the files' own.
    #[error("{} holds another calibration (sha256 {}…) than {} (sha256 {}…), which these files come from: files derived from one calibration are never put beside another's; choose another output folder", path.display(), &there[..12.min(there.len())], from_file.display(), &sha256[..12.min(sha256.len())])]
    OtherCalibration {
        /// The calibration in the folder.
        path: PathBuf,
        /// Its sha256.
        there: String,
        /// The calibration the files come from.
        from_file: PathBuf,
        /// Its sha256.
        sha256: String,
    },
    /// A manifest robocal cannot read.
    #[error("{}: {why}: robocal cannot tell which files it wrote in this folder; remove the manifest (every file there then counts as not robocal's) or pass --force", path.display())]
    BadManifest {
        /// The manifest.
        path: PathBuf,
        /// What is wrong with it.
        why: String,
    },
    /// A journal robocal cannot have written.
    #[error("{}: {why}; robocal leaves this folder alone until the journal is removed", path.display())]
    BadJournal {
        /// The journal.
        path: PathBuf,
        /// What is wrong with it.
        why: String,
    },
    /// The operating system refused.
    #[error("cannot {action} {}: {cause}", path.display())]
    Io {
        /// What robocal tried.
        action: &'static str,
        /// The file or folder.
        path: PathBuf,
        /// The reason.
        cause: std::io::Error,
    },
}

fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Error {
    let path = path.to_path_buf();
    move |cause| Error::Io {
        action,
        path,
        cause,
    }
}

/// Whether `name` is a plain file name inside a folder: not empty, no path
/// separator, not `.` or `..`, not one of robocal's own files.
pub fn check_name(name: &str) -> Result<(), Error> {
    let bad = |why| {
        Err(Error::BadName {
            name: name.to_string(),
            why,
        })
    };
    if name.is_empty() {
        return bad("is empty");
    }
    if name.contains('/') || name.contains('\\') || Path::new(name).is_absolute() {
        return bad("is a path, not a file name");
    }
    if name == "." || name == ".." {
        return bad("names a folder");
    }
    if name.contains('\0') {
        return bad("holds a NUL character");
    }
    if name.starts_with(".robocal") {
        return bad("is reserved for robocal's own files");
    }
    Ok(())
}

/// sha256 of `bytes`, as 64 lower-case hex digits: the manifest's content
/// hash, which tells a file robocal wrote from one edited since.
pub fn content_hash(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Whether a manifest entry is an earlier robocal's FNV-1a hash (16 hex
/// digits), which this one no longer computes.
fn earlier_hash(entry: &str) -> bool {
    entry.len() == 16 && entry.bytes().all(|b| b.is_ascii_hexdigit())
}

/// Temporaries of the write in progress, removed by [`abandon`] on Ctrl-C.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Set once a transaction's journal is written: it will complete.
static COMMITTED: AtomicBool = AtomicBool::new(false);
/// What taking the lock created where nothing was (the lock file, then the
/// folders, innermost first), removed by [`abandon`] too: an interrupted
/// first run leaves no folder behind.
static CREATED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// For an interrupt handler: removes the temporaries of a write that has
/// not committed and returns true (the process may exit: its folder is as
/// it was). If a write has committed (or commits while this waits for it)
/// it returns false: the transaction completes, let the run end normally.
pub fn abandon() -> bool {
    if COMMITTED.load(Ordering::SeqCst) {
        return false;
    }
    let guard = in_flight();
    if COMMITTED.load(Ordering::SeqCst) {
        return false;
    }
    for tmp in guard.iter() {
        let _ = std::fs::remove_file(tmp);
    }
    let created = CREATED.lock().unwrap_or_else(|e| e.into_inner());
    for p in created.iter() {
        // A folder goes only if empty: nothing but what this run made.
        let _ = if p.is_dir() {
            std::fs::remove_dir(p)
        } else {
            std::fs::remove_file(p)
        };
    }
    true
}

/// For a panic hook: removes the temporaries of a write in progress
/// without waiting for any lock.
pub fn remove_in_flight() {
    let guard = match IN_FLIGHT.try_lock() {
        Ok(g) => Some(g),
        Err(std::sync::TryLockError::Poisoned(p)) => Some(p.into_inner()),
        Err(std::sync::TryLockError::WouldBlock) => None,
    };
    for tmp in guard.iter().flat_map(|g| g.iter()) {
        let _ = std::fs::remove_file(tmp);
    }
}

/// Test hook: stop at step `n` of a write, waiting to be killed (or for
/// `ROBOCAL_TEST_PAUSE_MS`).
fn step(n: usize) {
    let pause = std::env::var("ROBOCAL_TEST_PAUSE_AT")
        .ok()
        .and_then(|v| v.parse::<usize>().ok());
    if pause == Some(n) {
        eprintln!("robocal-outputs: paused at write step {n}");
        match std::env::var("ROBOCAL_TEST_PAUSE_MS")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
        {
            Some(ms) => std::thread::sleep(Duration::from_millis(ms)),
            None => loop {
                std::thread::sleep(Duration::from_secs(3600));
            },
        }
    }
}

/// Flushes a folder's entries (renames, removals) to disk.
fn sync_dir(dir: &Path) -> Result<(), Error> {
    #[cfg(unix)]
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io("flush the folder", dir))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// An output folder.
#[derive(Clone, Debug)]
pub struct Folder {
    dir: PathBuf,
}

/// The lock on a folder, released when dropped (or when the process dies).
pub struct Locked {
    _file: File,
}

impl Folder {
    /// The folder `dir` (not created until a write).
    pub fn new(dir: &Path) -> Folder {
        Folder {
            dir: dir.to_path_buf(),
        }
    }

    /// The folder's path.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Tries `lock` on the lock file `file` (at `path`) until it succeeds
    /// or [`LOCK_WAIT`] has passed.
    fn wait_for(
        &self,
        file: &File,
        path: &Path,
        lock: fn(&File) -> Result<(), std::fs::TryLockError>,
    ) -> Result<(), Error> {
        let t0 = Instant::now();
        loop {
            match lock(file) {
                Ok(()) => return Ok(()),
                Err(std::fs::TryLockError::WouldBlock) if t0.elapsed() < LOCK_WAIT => {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(std::fs::TryLockError::WouldBlock) => {
                    return Err(Error::Locked {
                        dir: self.dir.clone(),
                        waited: t0.elapsed(),
                    })
                }
                Err(std::fs::TryLockError::Error(cause)) => {
                    return Err(Error::Io {
                        action: "lock",
                        path: path.to_path_buf(),
                        cause,
                    })
                }
            }
        }
    }

    /// Takes the folder's lock, waiting up to [`LOCK_WAIT`]; creates the
    /// folder if needed.
    pub fn lock(&self) -> Result<Locked, Error> {
        if self.dir.exists() && !self.dir.is_dir() {
            return Err(Error::NotAFolder {
                dir: self.dir.clone(),
            });
        }
        let mut fresh = Vec::new();
        let mut d = self.dir.as_path();
        while !d.as_os_str().is_empty() && !d.exists() {
            fresh.push(d.to_path_buf());
            match d.parent() {
                Some(parent) => d = parent,
                None => break,
            }
        }
        std::fs::create_dir_all(&self.dir).map_err(io("create folder", &self.dir))?;
        let path = self.path(LOCK);
        if !fresh.is_empty() {
            let mut created = CREATED.lock().unwrap_or_else(|e| e.into_inner());
            created.push(path.clone());
            created.extend(fresh);
        }
        if path.is_dir() {
            return Err(Error::IsAFolder { path });
        }
        // Opening follows links, and could create or lock a file elsewhere.
        if std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(Error::Link { path });
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io("open", &path))?;
        self.wait_for(&file, &path, File::try_lock)?;
        Ok(Locked { _file: file })
    }

    /// Completes a transaction a killed writer left (its journal is there),
    /// under the lock; returns whether there was one. Does nothing, and
    /// creates nothing, when the folder has no journal.
    pub fn recover(&self) -> Result<bool, Error> {
        let journal = self.path(JOURNAL);
        if !journal.exists() {
            return Ok(false);
        }
        if journal.is_dir() {
            return Err(Error::IsAFolder { path: journal });
        }
        let _lock = self.lock()?;
        self.recover_locked()
    }

    fn recover_locked(&self) -> Result<bool, Error> {
        let path = self.path(JOURNAL);
        if path.is_dir() {
            return Err(Error::IsAFolder { path });
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(false),
            Err(cause) => {
                return Err(Error::Io {
                    action: "read",
                    path,
                    cause,
                })
            }
        };
        let journal = Journal::parse(&path, &bytes)?;
        self.apply(&journal)?;
        std::fs::remove_file(&path).map_err(io("remove", &path))?;
        sync_dir(&self.dir)?;
        Ok(true)
    }

    /// The renames and removals of a committed journal; each is done only
    /// if it is still to do, so applying a journal twice is harmless.
    fn apply(&self, journal: &Journal) -> Result<(), Error> {
        for (k, (tmp, target)) in journal.renames.iter().enumerate() {
            let from = self.path(tmp);
            if from.exists() {
                let to = self.path(target);
                std::fs::rename(&from, &to).map_err(io("write", &to))?;
            }
            step_rename(journal.renames.len(), k);
        }
        for (name, hash) in &journal.remove {
            let p = self.path(name);
            if self.hash_now(name).as_ref() == Some(hash) {
                std::fs::remove_file(&p).map_err(io("remove", &p))?;
            }
        }
        sync_dir(&self.dir)
    }

    /// Removes every temporary in the folder: under the lock, no live
    /// writer has one (also those of robocal before journals,
    /// `.NAME.tmp-PID`).
    fn remove_stale(&self) -> Result<(), Error> {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Ok(());
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let legacy = name.starts_with('.')
                && name.rsplit_once(".tmp-").is_some_and(|(_, pid)| {
                    !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
                });
            // A link is removed as itself (never followed), a folder left alone.
            let removable = e.file_type().is_ok_and(|t| t.is_file() || t.is_symlink());
            if (name.starts_with(TEMP_PREFIX) || legacy) && removable {
                let p = e.path();
                std::fs::remove_file(&p).map_err(io("remove", &p))?;
            }
        }
        Ok(())
    }

    /// The manifest (a missing or unreadable one is empty: every existing
    /// file then needs `force`).
    pub(crate) fn manifest(&self) -> Manifest {
        self.manifest_checked().unwrap_or_default()
    }

    /// The manifest, or why it cannot be read (none is an empty one).
    pub(crate) fn manifest_checked(&self) -> Result<Manifest, Error> {
        let path = self.path(MANIFEST);
        match std::fs::read(&path) {
            Ok(b) => Manifest::parse(&b).map_err(|why| Error::BadManifest { path, why }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Manifest::default()),
            Err(cause) => Err(Error::Io {
                action: "read",
                path,
                cause,
            }),
        }
    }

    /// The manifest for a write: a damaged one is an error unless `force`
    /// (then every file counts as not robocal's).
    pub(crate) fn manifest_for(&self, force: bool) -> Result<Manifest, Error> {
        match self.manifest_checked() {
            Err(Error::BadManifest { .. }) if force => Ok(Manifest::default()),
            other => other,
        }
    }

    /// sha256 of the file `name` as it is now, if it is a readable file.
    pub fn hash_now(&self, name: &str) -> Option<String> {
        let path = self.path(name);
        if !path.is_file() {
            return None;
        }
        std::fs::read(path).ok().map(|b| content_hash(&b))
    }

    /// Whether the file `name` holds what the manifest says robocal wrote.
    pub(crate) fn is_ours(&self, manifest: &Manifest, name: &str) -> bool {
        self.hash_now(name)
            .is_some_and(|h| manifest.written.get(name) == Some(&h))
    }

    /// Where the file `name` came from, if robocal wrote it, unchanged
    /// since, and recorded its origin (read under [`Folder::read_lock`] or
    /// in a [`Transaction`] for an answer that holds).
    pub fn origin(&self, name: &str) -> Option<Origin> {
        let manifest = self.manifest();
        if !self.is_ours(&manifest, name) {
            return None;
        }
        manifest.from.get(name).cloned()
    }

    /// Checks, changing nothing, that
    /// [`Folder::write`] could write `names`: plain and distinct names, no
    /// folder in the way, and no file robocal did not write (unless `force`).
    pub fn check(&self, names: &[&str], force: bool) -> Result<(), Error> {
        if self.dir.exists() && !self.dir.is_dir() {
            return Err(Error::NotAFolder {
                dir: self.dir.clone(),
            });
        }
        for own in [MANIFEST, LOCK, JOURNAL] {
            let p = self.path(own);
            if p.is_dir() {
                return Err(Error::IsAFolder { path: p });
            }
        }
        match self.check_files(names, force) {
            // A writer renames its files before its manifest: between the
            // two, a file looks changed. Look again under the lock, when
            // no writer is half-way. (A writer creates the lock file before
            // anything else: without one, no robocal writer was ever here.)
            Err(e @ Error::InTheWay { .. }) => {
                if !self.path(LOCK).is_file() {
                    return Err(e);
                }
                let _lock = self.lock()?;
                self.check_files(names, force)
            }
            other => other,
        }
    }

    pub(crate) fn check_files(&self, names: &[&str], force: bool) -> Result<(), Error> {
        let manifest = self.manifest_for(force)?;
        for (i, name) in names.iter().enumerate() {
            check_name(name)?;
            let path = self.path(name);
            if names[..i].contains(name) {
                return Err(Error::Duplicate { path });
            }
            if path.is_dir() {
                return Err(Error::IsAFolder { path });
            }
            if path.exists() && !force && !self.is_ours(&manifest, name) {
                if manifest.written.get(*name).is_some_and(|h| earlier_hash(h)) {
                    return Err(Error::EarlierManifest { path });
                }
                return Err(Error::InTheWay { path });
            }
        }
        Ok(())
    }

    /// Begins a transaction: takes the lock (step 1), completes an
    /// interrupted one and removes stale temporaries (step 2). Everything
    /// read from the folder through it, and everything it writes, then
    /// belongs to one state of the folder.
    pub fn begin(&self) -> Result<Transaction<'_>, Error> {
        let lock = self.lock()?;
        step(1);
        self.recover_locked()?;
        self.remove_stale()?;
        step(2);
        Ok(Transaction {
            folder: self,
            _lock: lock,
        })
    }

    /// For a command that only reads the folder: a shared lock (readers
    /// do not wait for one another; a writer waits for them, and they for
    /// it, [`LOCK_WAIT`] at most), taken after an interrupted transaction
    /// is completed under the writer's lock, so that what it reads is one
    /// run's set. A folder without robocal's lock file (no robocal writer
    /// was ever there), or one robocal cannot open it in (read-only, not
    /// its owner's) and without a journal, is read without the lock; no
    /// lock file is created.
    pub fn read_lock(&self) -> Result<Option<Locked>, Error> {
        if !self.dir.is_dir() {
            return Ok(None);
        }
        let path = self.path(LOCK);
        // A journal may appear while we wait (a writer killed after its
        // commit): then complete it and take the lock again.
        for _ in 0..3 {
            if self.path(JOURNAL).exists() {
                let _writer = self.lock()?;
                self.recover_locked()?;
            }
            if !path.is_file()
                || std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink())
            {
                return Ok(None);
            }
            let file = match File::open(&path) {
                Ok(f) => f,
                Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => return Ok(None),
                Err(cause) => {
                    return Err(Error::Io {
                        action: "open",
                        path,
                        cause,
                    })
                }
            };
            self.wait_for(&file, &path, File::try_lock_shared)?;
            if !self.path(JOURNAL).exists() {
                return Ok(Some(Locked { _file: file }));
            }
        }
        Err(Error::BadJournal {
            path: self.path(JOURNAL),
            why: "a journal reappeared three times while robocal waited to read".into(),
        })
    }

    /// Writes `files` (name, contents) all-or-nothing as a transaction (see
    /// the crate documentation), replacing only robocal's own files unless
    /// `force`, and records them in the manifest with their `origin`. Each
    /// name of `withdraw` that holds an earlier output of robocal's,
    /// unchanged, is removed in the same transaction (a poor run withdraws
    /// the previous run's calibrated URDF); the names removed are returned.
    pub fn write(
        &self,
        files: &[(String, Vec<u8>)],
        withdraw: &[String],
        force: bool,
        origin: &Origin,
    ) -> Result<Vec<String>, Error> {
        let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
        self.check(&names, force)?;
        self.begin()?.write(files, withdraw, force, origin)
    }

    /// Steps 4 and 5: every temporary written and flushed, then the journal.
    pub(crate) fn prepare(
        &self,
        files: &[(&str, &[u8])],
        remove: Vec<(String, String)>,
    ) -> Result<Journal, Error> {
        let delay = std::env::var("ROBOCAL_TEST_WRITE_DELAY_MS")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .map(Duration::from_millis);
        let pid = std::process::id();
        let mut journal = Journal {
            renames: Vec::new(),
            remove,
        };
        let mut handles = Vec::new();
        let result = (|| -> Result<(), Error> {
            for (k, (name, _)) in files.iter().enumerate() {
                let tmp = format!("{TEMP_PREFIX}{pid}.{name}");
                let path = self.path(&tmp);
                // Created and registered together, so Ctrl-C removes it.
                let mut guard = in_flight();
                // A new file, never an existing one or a link's target.
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(&path)
                    .map_err(io("write", &path))?;
                guard.push(path.clone());
                drop(guard);
                handles.push((f, path));
                journal.renames.push((tmp, name.to_string()));
                step(3 + k);
            }
            for (k, ((f, path), (_, bytes))) in handles.iter_mut().zip(files).enumerate() {
                f.write_all(bytes)
                    .and_then(|()| f.sync_all())
                    .map_err(io("write", path))?;
                if let Some(d) = delay {
                    std::thread::sleep(d);
                }
                step(3 + files.len() + k);
            }
            Ok(())
        })();
        if let Err(e) = result {
            let mut guard = in_flight();
            for (_, path) in &handles {
                let _ = std::fs::remove_file(path);
            }
            guard.retain(|t| !handles.iter().any(|(_, p)| p == t));
            return Err(e);
        }
        Ok(journal)
    }

    /// Steps 5 to 7: journal (the commit point), renames, removals, done.
    pub(crate) fn commit(&self, journal: &Journal) -> Result<(), Error> {
        let n = journal.renames.len();
        let mut guard = in_flight();
        let path = self.path(JOURNAL);
        let tmp = self.path(&format!("{TEMP_PREFIX}{}.journal", std::process::id()));
        let written = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .and_then(|mut f| {
                f.write_all(&journal.to_bytes())?;
                f.sync_all()
            })
            .and_then(|()| std::fs::rename(&tmp, &path));
        if let Err(cause) = written {
            let _ = std::fs::remove_file(&tmp);
            for t in guard.iter() {
                let _ = std::fs::remove_file(t);
            }
            guard.clear();
            return Err(Error::Io {
                action: "write",
                path,
                cause,
            });
        }
        sync_dir(&self.dir)?;
        COMMITTED.store(true, Ordering::SeqCst);
        step(2 * n + 3);
        // From here on the transaction completes, now or at the next write.
        self.apply(journal)?;
        step(3 * n + 4);
        std::fs::remove_file(&path).map_err(io("remove", &path))?;
        sync_dir(&self.dir)?;
        guard.clear();
        step(3 * n + 5);
        Ok(())
    }
}

/// Test hook of the renames: step 2n+4+k after rename k of n.
fn step_rename(n: usize, k: usize) {
    step(2 * n + 4 + k);
}

#[cfg(test)]
mod tests;
