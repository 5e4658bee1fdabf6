//! The transaction's rules, on a real folder.

use super::*;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn o() -> Origin {
    Origin::command("test")
}

fn file(name: &str, bytes: &[u8]) -> (String, Vec<u8>) {
    (name.to_string(), bytes.to_vec())
}

#[test]
fn content_hashes_are_sha256() {
    // FIPS 180-2 test vectors.
    assert_eq!(
        content_hash(b""),
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    );
    assert_eq!(
        content_hash(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
    assert!(earlier_hash("cbf29ce484222325") && !earlier_hash(&content_hash(b"")));
}

/// A folder an earlier robocal wrote (FNV-1a manifest) is refused with
/// what to do, and replaced with --force.
#[test]
fn an_earlier_manifest_asks_for_force_once() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.txt"), b"old").unwrap();
    std::fs::write(
        dir.path().join(MANIFEST),
        br#"{"written": {"a.txt": "0123456789abcdef"}}"#,
    )
    .unwrap();
    let f = Folder::new(dir.path());
    let e = f.check(&["a.txt"], false).unwrap_err();
    assert!(matches!(e, Error::EarlierManifest { .. }), "{e}");
    f.write(&[file("a.txt", b"new")], &[], true, &o()).unwrap();
    f.check(&["a.txt"], false).unwrap();
}

#[test]
fn names_stay_inside_the_folder() {
    for bad in [
        "",
        "..",
        ".",
        "../x.json",
        "a/b.json",
        "/tmp/x",
        "a\\b",
        ".robocal-lock",
    ] {
        assert!(check_name(bad).is_err(), "{bad:?}");
    }
    for good in ["report.json", "puma_calibrated.urdf", ".hidden", "x..y"] {
        assert!(check_name(good).is_ok(), "{good:?}");
    }
}

#[test]
fn replaces_own_outputs_only() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    let a = dir.path().join("a.txt");
    f.write(&[file("a.txt", b"one")], &[], false, &o()).unwrap();
    f.write(&[file("a.txt", b"two")], &[], false, &o()).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), b"two");
    // Edited by hand: refused, untouched, until forced.
    std::fs::write(&a, b"mine").unwrap();
    let e = f
        .write(&[file("a.txt", b"three")], &[], false, &o())
        .unwrap_err();
    assert!(e.to_string().contains("--force"), "{e}");
    assert_eq!(std::fs::read(&a).unwrap(), b"mine");
    f.write(&[file("a.txt", b"three")], &[], true, &o())
        .unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), b"three");
    // A stranger's file next to ours: nothing written.
    std::fs::write(dir.path().join("b.txt"), b"theirs").unwrap();
    let e = f
        .write(
            &[file("a.txt", b"x"), file("b.txt", b"y")],
            &[],
            false,
            &o(),
        )
        .unwrap_err();
    assert!(e.to_string().contains("b.txt"), "{e}");
    assert_eq!(std::fs::read(&a).unwrap(), b"three", "all or nothing");
    assert_eq!(names(dir.path()), [LOCK, MANIFEST, "a.txt", "b.txt"]);
    // Withdrawing: our unchanged file goes, a stranger's stays.
    f.write(&[file("c.txt", b"ours")], &[], false, &o())
        .unwrap();
    let removed = f
        .write(&[], &["c.txt".into(), "b.txt".into()], false, &o())
        .unwrap();
    assert_eq!(removed, ["c.txt"]);
    assert!(!dir.path().join("c.txt").exists());
    assert_eq!(std::fs::read(dir.path().join("b.txt")).unwrap(), b"theirs");
}

/// A journal left by a killed writer: the next write completes it
/// first, and removes the stale temporaries of others.
#[test]
fn a_left_journal_is_completed_before_anything_else() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    f.write(
        &[file("a.txt", b"old a"), file("b.txt", b"old b")],
        &[],
        false,
        &o(),
    )
    .unwrap();
    // What a writer killed after its first rename leaves behind.
    let mut manifest = f.manifest();
    manifest
        .written
        .insert("a.txt".into(), content_hash(b"new a"));
    manifest
        .written
        .insert("b.txt".into(), content_hash(b"new b"));
    std::fs::write(dir.path().join("a.txt"), b"new a").unwrap();
    std::fs::write(dir.path().join(".robocal-tmp.9.b.txt"), b"new b").unwrap();
    std::fs::write(
        dir.path().join(".robocal-tmp.9.manifest"),
        manifest.to_bytes(),
    )
    .unwrap();
    std::fs::write(dir.path().join(".robocal-tmp.7.stale"), b"junk").unwrap();
    std::fs::write(dir.path().join(".a.txt.tmp-12345"), b"junk").unwrap();
    let journal = Journal {
        renames: vec![
            (".robocal-tmp.9.a.txt".into(), "a.txt".into()),
            (".robocal-tmp.9.b.txt".into(), "b.txt".into()),
            (".robocal-tmp.9.manifest".into(), MANIFEST.into()),
        ],
        remove: Vec::new(),
    };
    std::fs::write(dir.path().join(JOURNAL), journal.to_bytes()).unwrap();
    assert!(f.recover().unwrap());
    assert_eq!(std::fs::read(dir.path().join("b.txt")).unwrap(), b"new b");
    // Complete and recorded: a rerun replaces it without force.
    f.write(&[file("b.txt", b"newer b")], &[], false, &o())
        .unwrap();
    assert_eq!(names(dir.path()), [LOCK, MANIFEST, "a.txt", "b.txt"]);
    assert!(!f.recover().unwrap());
}

#[test]
fn a_journal_that_leaves_the_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    for journal in [
        r#"{"renames": [[".robocal-tmp.1.x", "../x"]], "remove": []}"#,
        r#"{"renames": [["notes.txt", "report.json"]], "remove": []}"#,
        r#"{"renames": [], "remove": ["/etc/passwd"]}"#,
        "not json",
    ] {
        std::fs::write(dir.path().join(JOURNAL), journal).unwrap();
        let e = f.recover().unwrap_err();
        assert!(matches!(e, Error::BadJournal { .. }), "{journal}: {e}");
    }
}

#[test]
fn a_second_writer_is_refused_while_the_lock_is_held() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    let held = f.lock().unwrap();
    // A second handle in the same process: flock locks are per open file.
    let t0 = Instant::now();
    let e = f
        .write(&[file("a.txt", b"x")], &[], false, &o())
        .unwrap_err();
    assert!(matches!(e, Error::Locked { .. }), "{e}");
    assert!(t0.elapsed() >= LOCK_WAIT);
    assert!(!dir.path().join("a.txt").exists());
    drop(held);
    f.write(&[file("a.txt", b"x")], &[], false, &o()).unwrap();
}

/// Each file's origin is recorded with it, and vouched for only while
/// the file is as robocal wrote it; withdrawing forgets it.
#[test]
fn origins_are_recorded_and_forgotten_with_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    let from = Origin::derived("export", &content_hash(b"calibration"));
    f.write(
        &[file("a.txt", b"a"), file("b.txt", b"b")],
        &[],
        false,
        &from,
    )
    .unwrap();
    let t = f.begin().unwrap();
    assert_eq!(t.origin("a.txt"), Some(from.clone()));
    assert_eq!(t.origins().len(), 2);
    drop(t);
    std::fs::write(dir.path().join("b.txt"), b"edited").unwrap();
    assert_eq!(f.origin("b.txt"), None, "an edited file is not vouched for");
    f.write(&[], &["a.txt".into()], false, &o()).unwrap();
    let m = f.manifest();
    assert!(!m.written.contains_key("a.txt") && !m.from.contains_key("a.txt"));
    assert_eq!(m.from.get("b.txt"), Some(&from), "kept, as written");
    // A manifest of an earlier robocal (no `from`) reads as no origins.
    std::fs::write(
        dir.path().join(MANIFEST),
        format!(
            r#"{{"written": {{"b.txt": "{}"}}}}"#,
            content_hash(b"edited")
        ),
    )
    .unwrap();
    assert_eq!(f.origin("b.txt"), None);
    assert!(f.read_lock().unwrap().is_some());
}

/// Readers share the lock: two at once never wait; a writer waits for
/// them (refused after LOCK_WAIT while one holds it); a folder without a
/// lock file is read without one, and no lock file is created.
#[test]
fn readers_share_the_lock_and_create_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    assert!(f.read_lock().unwrap().is_none());
    assert!(names(dir.path()).is_empty(), "a reader created a file");
    f.write(&[file("a.txt", b"a")], &[], false, &o()).unwrap();
    let one = f.read_lock().unwrap();
    let t0 = Instant::now();
    let two = f.read_lock().unwrap();
    assert!(one.is_some() && two.is_some());
    assert!(t0.elapsed() < Duration::from_secs(1), "readers waited");
    let e = f
        .write(&[file("a.txt", b"b")], &[], false, &o())
        .unwrap_err();
    assert!(matches!(e, Error::Locked { .. }), "{e}");
    drop((one, two));
    f.write(&[file("a.txt", b"b")], &[], false, &o()).unwrap();
}

/// A journal removes only files with the hash robocal wrote them with: a
/// forged or stale entry leaves the file; a bare name (an earlier
/// journal) removes nothing.
#[test]
fn a_journal_removes_only_what_robocal_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    f.write(&[file("a.txt", b"ours")], &[], false, &o())
        .unwrap();
    std::fs::write(dir.path().join("notes.txt"), b"mine").unwrap();
    let journal = format!(
        r#"{{"renames": [], "remove": [["a.txt", "{}"], ["notes.txt", "{}"], "a.txt"]}}"#,
        content_hash(b"ours"),
        content_hash(b"something else")
    );
    std::fs::write(dir.path().join(JOURNAL), journal).unwrap();
    assert!(f.recover().unwrap());
    assert!(!dir.path().join("a.txt").exists());
    assert_eq!(
        std::fs::read(dir.path().join("notes.txt")).unwrap(),
        b"mine"
    );
}

/// A damaged manifest is an error naming it (a write with force treats
/// every file as not robocal's); a byte-order mark is accepted; entries of
/// files no longer there are forgotten at the next write.
#[test]
fn a_damaged_manifest_is_named_and_gone_files_forgotten() {
    let dir = tempfile::tempdir().unwrap();
    let f = Folder::new(dir.path());
    f.write(
        &[file("a.txt", b"a"), file("b.txt", b"b")],
        &[],
        false,
        &o(),
    )
    .unwrap();
    let good = std::fs::read(dir.path().join(MANIFEST)).unwrap();
    let mut bom = "\u{feff}".as_bytes().to_vec();
    bom.extend(&good);
    std::fs::write(dir.path().join(MANIFEST), bom).unwrap();
    f.check(&["a.txt"], false).unwrap();
    std::fs::write(dir.path().join(MANIFEST), b"garbage{").unwrap();
    let e = f.check(&["a.txt"], false).unwrap_err();
    assert!(
        matches!(e, Error::BadManifest { .. }) && e.to_string().contains("--force"),
        "{e}"
    );
    let e = f
        .write(&[file("c.txt", b"c")], &[], false, &o())
        .unwrap_err();
    assert!(matches!(e, Error::BadManifest { .. }), "{e}");
    f.write(&[file("a.txt", b"a2")], &[], true, &o()).unwrap();
    std::fs::remove_file(dir.path().join("a.txt")).unwrap();
    f.write(&[file("c.txt", b"c")], &[], false, &o()).unwrap();
    let m = f.manifest();
    assert!(!m.written.contains_key("a.txt") && !m.from.contains_key("a.txt"));
    assert!(m.written.contains_key("c.txt"));
}
