//! Reading the run's input files: size-limited, UTF-8 checked, each with the
//! sha256 of its bytes for the report's provenance.

use std::path::{Component, Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::Error;

/// Largest measurement file accepted (about ten million rows).
pub const MAX_MEASUREMENT_BYTES: u64 = 2 * 1024 * 1024 * 1024;

/// An input file's text and the hash of its bytes.
#[derive(Clone, Debug)]
pub struct InputText {
    /// The file as given (joined to the configuration's folder, `..` folded).
    pub path: PathBuf,
    /// Its contents.
    pub text: String,
    /// sha256 of its bytes, lower-case hex.
    pub sha256: String,
}

/// sha256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// `path` with `.` components dropped and `name/..` pairs folded, without
/// touching the file system (symbolic links are not resolved): how reports
/// name files.
pub fn tidy(path: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

/// Reads a UTF-8 text file of at most `limit` bytes. `by` names the
/// configuration file and key that point to it, for the message.
pub fn read_text(path: &Path, limit: u64, by: Option<String>) -> Result<InputText, Error> {
    use std::io::Read;
    let read_error = |cause| Error::Read {
        path: path.to_path_buf(),
        by: by.clone(),
        cause,
    };
    let file = std::fs::File::open(path).map_err(read_error)?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > limit {
        return Err(Error::TooLarge {
            path: path.to_path_buf(),
            limit,
        });
    }
    let sha256 = sha256_hex(&bytes);
    let text = String::from_utf8(bytes).map_err(|e| Error::NotUtf8 {
        path: path.to_path_buf(),
        line: 1 + e.as_bytes()[..e.utf8_error().valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count(),
    })?;
    Ok(InputText {
        path: tidy(path),
        text,
        sha256,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_known_values() {
        // FIPS 180-2 test vectors.
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn tidy_folds_parent_components() {
        assert_eq!(
            tidy(Path::new("configs/../tests/./data/m.csv")),
            Path::new("tests/data/m.csv")
        );
        assert_eq!(tidy(Path::new("../a/b/../c")), Path::new("../a/c"));
        assert_eq!(tidy(Path::new("/x/../y")), Path::new("/y"));
        assert_eq!(tidy(Path::new("./")), Path::new("."));
    }
}
