//! Writing outputs without ever leaving half a file or destroying one.
//!
//! - Every file is written to a temporary name in its destination folder,
//!   flushed, then renamed over the destination in one step. A set of files
//!   is renamed only once all of them have been written.
//! - Each output folder keeps a small manifest, [`MANIFEST`], recording the
//!   files robocal wrote there and a hash of their contents. An existing file
//!   is replaced only if the manifest says robocal wrote exactly these bytes
//!   (a rerun replaces its own outputs); a file robocal did not write, or one
//!   edited since, is overwritten only with `--force`.
//! - Ctrl-C ([`install_interrupt_handler`]) removes the temporary files of a
//!   write in progress and exits with code 130. The renames run with the
//!   handler held off, so an interrupted run leaves either all of its files
//!   or none of them, and never a partial one.
//!
//! For tests only: the environment variable `ROBOCAL_TEST_WRITE_DELAY_MS`
//! makes every temporary file wait that long before the renames, so a test
//! can interrupt a run in the middle of writing.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{anyhow, bail, Context};

/// Name of the manifest kept in every output folder.
pub const MANIFEST: &str = ".robocal-manifest.json";

/// Exit code of a run stopped by Ctrl-C (128 + SIGINT).
pub const INTERRUPTED_EXIT_CODE: i32 = 130;

/// Temporary files being written; the interrupt handler removes them.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn in_flight() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// Installs the Ctrl-C handler: remove temporary files, say so, exit 130.
pub fn install_interrupt_handler() {
    let result = ctrlc::set_handler(|| {
        // Holding the lock keeps a rename phase from starting (or waits
        // for one in progress to finish) until the process has exited.
        let guard = in_flight();
        for tmp in guard.iter() {
            let _ = std::fs::remove_file(tmp);
        }
        eprintln!("interrupted: no output was left half-written");
        std::process::exit(INTERRUPTED_EXIT_CODE);
    });
    if let Err(e) = result {
        eprintln!(
            "warning: cannot catch Ctrl-C ({e}); an interrupted run may leave a temporary file"
        );
    }
}

/// Installs a panic hook for the command line: a panic is a bug in robocal,
/// never the user's fault, so it removes the temporary files of a write in
/// progress and says so in one line (a backtrace only with RUST_BACKTRACE).
pub fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        // try_lock: the panic may come from a thread holding the lock.
        let guard = match IN_FLIGHT.try_lock() {
            Ok(g) => Some(g),
            Err(std::sync::TryLockError::Poisoned(p)) => Some(p.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => None,
        };
        for tmp in guard.iter().flat_map(|g| g.iter()) {
            let _ = std::fs::remove_file(tmp);
        }
        eprintln!(
            "error: internal error in robocal (a bug, please report it with the input): {info}"
        );
        if std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0") {
            default(info);
        }
    }));
}

/// Whether `a` and `b` name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// Whether writing `out` would replace `input`: the same existing file, or
/// the same name in the same existing folder.
pub fn would_replace(out: &Path, input: &Path) -> bool {
    same_file(out, input)
        || (out.file_name() == input.file_name() && same_file(&folder_of(out), &folder_of(input)))
}

/// Error if any output would replace any input file.
pub fn check_not_inputs(outputs: &[&Path], inputs: &[&Path]) -> anyhow::Result<()> {
    for out in outputs {
        for input in inputs {
            if would_replace(out, input) {
                bail!(
                    "{} is an input file ({}); robocal never writes over its inputs: choose another --out",
                    out.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// 64-bit FNV-1a of `bytes`, as 16 hex digits (the manifest's content hash:
/// it detects edits, it is not a security measure).
pub fn content_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The manifest of `folder`: file name → content hash. A missing or
/// unreadable manifest is empty (every existing file then needs `--force`).
fn read_manifest(folder: &Path) -> BTreeMap<String, String> {
    std::fs::read(folder.join(MANIFEST))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| {
            v.get("written")?.as_object().map(|m| {
                m.iter()
                    .filter_map(|(k, v)| Some((k.clone(), v.as_str()?.to_string())))
                    .collect()
            })
        })
        .unwrap_or_default()
}

fn manifest_text(entries: &BTreeMap<String, String>) -> Vec<u8> {
    let json = serde_json::json!({
        "about": "files robocal wrote in this folder and the hash (FNV-1a 64) of their contents; robocal replaces only these, unless --force",
        "written": entries,
    });
    let mut text = serde_json::to_string_pretty(&json).unwrap_or_default();
    text.push('\n');
    text.into_bytes()
}

/// Writes output files all-or-nothing (see the module docs): refuses to
/// replace a file robocal did not write unless `force`, and records what it
/// wrote in each folder's manifest. Each path in `withdraw` that holds an
/// earlier output of robocal's, unchanged, is removed in the same step (a
/// poor run withdraws the previous run's calibrated URDF, which would
/// otherwise sit beside a report that no longer describes it); the paths
/// removed are returned. Other files there are left alone.
pub fn write_outputs(
    files: &[(PathBuf, Vec<u8>)],
    withdraw: &[PathBuf],
    force: bool,
) -> anyhow::Result<Vec<PathBuf>> {
    let paths: Vec<&Path> = files.iter().map(|(p, _)| p.as_path()).collect();
    check_writable(&paths, force)?;
    let mut manifests: BTreeMap<PathBuf, BTreeMap<String, String>> = BTreeMap::new();
    let mut removed = Vec::new();
    for path in withdraw {
        let (Some(name), true) = (path.file_name(), path.is_file()) else {
            continue;
        };
        let name = name.to_string_lossy().into_owned();
        let folder = folder_of(path);
        let manifest = manifests
            .entry(folder.clone())
            .or_insert_with(|| read_manifest(&folder));
        let ours = std::fs::read(path)
            .ok()
            .is_some_and(|b| manifest.get(&name) == Some(&content_hash(&b)));
        if ours {
            manifest.remove(&name);
            removed.push(path.clone());
        }
    }
    for (path, contents) in files {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let folder = folder_of(path);
        manifests
            .entry(folder.clone())
            .or_insert_with(|| read_manifest(&folder))
            .insert(name, content_hash(contents));
    }
    let mut all: Vec<(PathBuf, Vec<u8>)> = files.to_vec();
    for (folder, entries) in &manifests {
        all.push((folder.join(MANIFEST), manifest_text(entries)));
    }
    write_and_remove(&all, &removed)?;
    Ok(removed)
}

/// Checks, before any work, that [`write_outputs`] could write `paths`:
/// distinct names, none a folder or the manifest, and none a file robocal
/// did not write (unless `force`).
pub fn check_writable(paths: &[&Path], force: bool) -> anyhow::Result<()> {
    for (i, path) in paths.iter().enumerate() {
        if paths[..i].contains(path) {
            bail!(
                "two outputs would both be written to {}: give them different names (output.report, output.urdf)",
                path.display()
            );
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| anyhow!("{} is not a file name", path.display()))?;
        if name == MANIFEST {
            bail!(
                "{} is robocal's own manifest; choose another output name",
                path.display()
            );
        }
        if path.is_dir() {
            bail!("cannot write {}: it is a folder", path.display());
        }
        if path.exists() && !force {
            let current = std::fs::read(path)
                .with_context(|| format!("cannot read {} to check it", path.display()))?;
            let manifest = read_manifest(&folder_of(path));
            if manifest.get(&name) != Some(&content_hash(&current)) {
                bail!(
                    "{} exists and robocal did not write it (or it was changed since): \
                     not overwriting it; move it away, choose another --out, or pass --force",
                    path.display()
                );
            }
        }
    }
    Ok(())
}

/// Writes every (path, contents) pair atomically, all or nothing (the
/// destination files appear only after all temporary files are complete),
/// then removes `remove` within the same locked step.
fn write_and_remove(files: &[(PathBuf, Vec<u8>)], remove: &[PathBuf]) -> anyhow::Result<()> {
    let delay = std::env::var("ROBOCAL_TEST_WRITE_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .map(std::time::Duration::from_millis);
    let mut written: Vec<PathBuf> = Vec::new();
    let result = (|| -> anyhow::Result<()> {
        for (path, contents) in files {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create folder {}", dir.display()))?;
            }
            let tmp = temp_name(path);
            let mut f = {
                // Created and registered together, so Ctrl-C removes it.
                let mut guard = in_flight();
                let f = std::fs::File::create(&tmp)
                    .with_context(|| format!("cannot write {}", tmp.display()))?;
                guard.push(tmp.clone());
                f
            };
            written.push(tmp.clone());
            f.write_all(contents)
                .and_then(|()| f.sync_all())
                .with_context(|| format!("cannot write {}", tmp.display()))?;
            if let Some(d) = delay {
                std::thread::sleep(d);
            }
        }
        let mut guard = in_flight();
        for (path, _) in files {
            std::fs::rename(temp_name(path), path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        for path in remove {
            std::fs::remove_file(path)
                .with_context(|| format!("cannot remove {}", path.display()))?;
        }
        guard.retain(|t| !written.contains(t));
        Ok(())
    })();
    if result.is_err() {
        let mut guard = in_flight();
        for tmp in &written {
            let _ = std::fs::remove_file(tmp);
        }
        guard.retain(|t| !written.contains(t));
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(content_hash(b""), "cbf29ce484222325");
        assert_eq!(content_hash(b"a"), "af63dc4c8601ec8c");
        assert_eq!(content_hash(b"foobar"), "85944171f73967e8");
    }

    #[test]
    fn replaces_own_outputs_only() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.txt");
        write_outputs(&[(a.clone(), b"one".to_vec())], &[], false).unwrap();
        write_outputs(&[(a.clone(), b"two".to_vec())], &[], false).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"two");
        // Edited by hand: refused, untouched, until --force.
        std::fs::write(&a, b"mine").unwrap();
        let e = write_outputs(&[(a.clone(), b"three".to_vec())], &[], false).unwrap_err();
        assert!(e.to_string().contains("--force"), "{e}");
        assert_eq!(std::fs::read(&a).unwrap(), b"mine");
        write_outputs(&[(a.clone(), b"three".to_vec())], &[], true).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"three");
        // A stranger's file next to ours.
        let b = dir.path().join("b.txt");
        std::fs::write(&b, b"theirs").unwrap();
        let e = write_outputs(
            &[(a.clone(), b"x".to_vec()), (b.clone(), b"y".to_vec())],
            &[],
            false,
        )
        .unwrap_err();
        assert!(e.to_string().contains("b.txt"), "{e}");
        assert_eq!(std::fs::read(&a).unwrap(), b"three", "all or nothing");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.iter().all(|n| !n.contains(".tmp-")), "{names:?}");
        // Withdrawing: our unchanged file goes, a stranger's stays.
        let c = dir.path().join("c.txt");
        write_outputs(&[(c.clone(), b"ours".to_vec())], &[], false).unwrap();
        let removed = write_outputs(&[], &[c.clone(), b.clone()], false).unwrap();
        assert_eq!(removed, std::slice::from_ref(&c));
        assert!(!c.exists());
        assert_eq!(std::fs::read(&b).unwrap(), b"theirs");
    }
}
