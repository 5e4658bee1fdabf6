//! The output folder's state, fuzzed: random pre-existing files, folders,
//! links (inside and outside the folder), manifests and journals, then a
//! transactional write of a run's outputs, forced or not. Oracles: no
//! panic; nothing outside the folder changes; a write that succeeds leaves
//! exactly the new outputs, a manifest that matches them, and no journal
//! or temporary; a write that fails leaves the outputs' bytes as they were
//! after recovery.
#![no_main]

use std::collections::BTreeMap;
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use robocal_outputs::{content_hash, Folder, JOURNAL, MANIFEST};

const NAMES: [&str; 8] = [
    "report.json",
    "residuals.csv",
    "timing.json",
    "robot_calibrated.urdf",
    MANIFEST,
    JOURNAL,
    ".robocal-lock",
    ".robocal-tmp.7.report.json",
];

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
                .map(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    (n, std::fs::read(e.path()).unwrap_or_default())
                })
                .collect()
        })
        .unwrap_or_default()
}

fuzz_target!(|data: &[u8]| {
    let Some((&flags, rest)) = data.split_first() else {
        return;
    };
    let scratch = tempfile::tempdir().expect("temp dir");
    let outside = scratch.path().join("outside.txt");
    std::fs::write(&outside, b"not robocal's").expect("outside file");
    let dir = scratch.path().join("out");
    std::fs::create_dir(&dir).expect("out");
    // The folder's state: chunks of (name index, kind, contents).
    for chunk in rest.split(|&b| b == 0xff).take(12) {
        let [pick, kind, contents @ ..] = chunk else {
            continue;
        };
        let path = dir.join(NAMES[usize::from(*pick) % NAMES.len()]);
        let _ = match kind % 5 {
            0 => std::fs::write(&path, contents),
            1 => std::fs::create_dir(&path),
            2 => std::os::unix::fs::symlink(&outside, &path),
            3 => std::os::unix::fs::symlink(scratch.path().join("nowhere"), &path),
            _ => std::fs::write(
                &path,
                format!(
                    "{{\"renames\": [[\".robocal-tmp.7.report.json\", \"{}\"]], \"remove\": [], \"written\": {{\"report.json\": \"{}\"}}}}",
                    String::from_utf8_lossy(contents).replace(['"', '\\'], ""),
                    content_hash(contents)
                ),
            ),
        };
    }
    let folder = Folder::new(&dir);
    let force = flags & 1 == 1;
    let files = vec![
        ("report.json".to_string(), b"{\"new\": true}\n".to_vec()),
        ("residuals.csv".to_string(), b"set,pose\n".to_vec()),
        (
            "robot_calibrated.urdf".to_string(),
            b"<robot name=\"r\"/>\n".to_vec(),
        ),
    ];
    let withdraw = if flags & 2 == 2 {
        vec!["timing.json".to_string()]
    } else {
        Vec::new()
    };
    let before = snapshot(&dir);
    // The set-up may itself have written through a dangling link.
    let nowhere = scratch.path().join("nowhere");
    let nowhere_before = std::fs::read(&nowhere).ok();
    let outside_before = std::fs::read(&outside).expect("outside file");
    let result = folder.write(&files, &withdraw, force);
    assert_eq!(
        std::fs::read(&outside).expect("outside file"),
        outside_before,
        "a file outside the folder changed"
    );
    assert_eq!(
        std::fs::read(&nowhere).ok(),
        nowhere_before,
        "a link's target was created or changed"
    );
    let after = snapshot(&dir);
    match result {
        Ok(_) => {
            for (name, bytes) in &files {
                assert_eq!(after.get(name), Some(bytes), "{name}");
            }
            let manifest: serde_json::Value =
                serde_json::from_slice(&after[MANIFEST]).expect("manifest is JSON");
            for (name, bytes) in &files {
                assert_eq!(manifest["written"][name], content_hash(bytes), "{name}");
            }
            assert!(!after.contains_key(JOURNAL));
            assert!(after.keys().all(|k| !k.starts_with(".robocal-tmp.")));
        }
        Err(_) => {
            // Only a recovery (a journal's renames) may have changed them.
            for (name, _) in &files {
                if !before.contains_key(JOURNAL) {
                    assert_eq!(
                        after.get(name),
                        before.get(name),
                        "{name} changed by a failed write"
                    );
                }
            }
        }
    }
});
