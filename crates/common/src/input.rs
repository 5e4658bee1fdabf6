//! Reading input files: size-limited, UTF-8 checked, each with the sha256
//! of its bytes for the provenance the report records.

use std::fmt;
use std::path::{Component, Path, PathBuf};

use sha2::{Digest, Sha256};

/// Largest measurement file accepted (about ten million rows).
pub const MAX_MEASUREMENT_BYTES: u64 = 2 * 1024 * 1024 * 1024;

/// The configuration file and key that name an input file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedBy {
    /// The configuration file.
    pub config: PathBuf,
    /// The key that names the file, e.g. `robot.urdf`.
    pub key: String,
}

impl fmt::Display for NamedBy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.config.display(), self.key)
    }
}

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// The operating system refused.
    #[error("{}cannot read {}: {cause}", by.as_ref().map(|b| format!("{b}: ")).unwrap_or_default(), path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The configuration file and key that name it, if any.
        by: Option<NamedBy>,
        /// The operating system's reason.
        cause: std::io::Error,
    },
    /// A file larger than robocal accepts for its kind.
    #[error("{}: larger than the {limit} bytes accepted for this kind of file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The accepted maximum, bytes.
        limit: u64,
    },
    /// A text file that is not UTF-8.
    #[error("{} line {line}: not UTF-8 text", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// Line of the first offending byte.
        line: usize,
    },
}

impl InputError {
    /// The operating system's reason when the file could not be read.
    pub fn io_error_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            InputError::Read { cause, .. } => Some(cause.kind()),
            _ => None,
        }
    }
}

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
pub fn read_text(path: &Path, limit: u64, by: Option<NamedBy>) -> Result<InputText, InputError> {
    use std::io::Read;
    let read_error = |cause| InputError::Read {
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
        return Err(InputError::TooLarge {
            path: path.to_path_buf(),
            limit,
        });
    }
    let sha256 = sha256_hex(&bytes);
    let text = String::from_utf8(bytes).map_err(|e| InputError::NotUtf8 {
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

/// Whether `a` and `b` name the same existing file (or folder).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The folder of `path` (`.` for a bare file name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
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

    #[test]
    fn reads_are_limited_and_checked() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, b"one\ntwo \xff\n").unwrap();
        let e = read_text(&p, 100, None).unwrap_err();
        assert!(matches!(e, InputError::NotUtf8 { line: 2, .. }), "{e}");
        std::fs::write(&p, b"abc").unwrap();
        assert!(matches!(
            read_text(&p, 2, None).unwrap_err(),
            InputError::TooLarge { limit: 2, .. }
        ));
        let t = read_text(&p, 3, None).unwrap();
        assert_eq!(
            (t.text.as_str(), t.sha256.as_str()),
            ("abc", &sha256_hex(b"abc")[..])
        );
        let by = NamedBy {
            config: "c.yaml".into(),
            key: "robot.urdf".into(),
        };
        let e = read_text(&dir.path().join("none"), 3, Some(by)).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("c.yaml: robot.urdf: cannot read "),
            "{e}"
        );
        assert_eq!(e.io_error_kind(), Some(std::io::ErrorKind::NotFound));
    }
}
