//! Writing outputs without ever leaving half a file: every file is written
//! to a temporary name in its destination folder, flushed, then renamed over
//! the destination in one step. A set of files is renamed only once all of
//! them have been written.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

/// Whether `a` and `b` name the same existing file.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes every (path, contents) pair atomically, all or nothing: the
/// destination files appear only after all temporary files are complete.
pub fn write_all_atomic(files: &[(PathBuf, Vec<u8>)]) -> anyhow::Result<()> {
    let mut written: Vec<PathBuf> = Vec::new();
    let result = (|| -> anyhow::Result<()> {
        for (path, contents) in files {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create folder {}", dir.display()))?;
            }
            let tmp = temp_name(path);
            let mut f = std::fs::File::create(&tmp)
                .with_context(|| format!("cannot write {}", tmp.display()))?;
            written.push(tmp.clone());
            f.write_all(contents)
                .and_then(|()| f.sync_all())
                .with_context(|| format!("cannot write {}", tmp.display()))?;
        }
        for (path, _) in files {
            std::fs::rename(temp_name(path), path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    })();
    if result.is_err() {
        for tmp in written {
            let _ = std::fs::remove_file(tmp);
        }
    }
    result
}
