//! The command line's side of output files: the Ctrl-C and panic hooks of
//! the transactional writer (robocal-outputs, where the guarantees are
//! documented), and the rule that an output never replaces an input.

use std::path::{Path, PathBuf};

use anyhow::bail;
use robocal_outputs::Origin;
use robocal_pipeline::common::names::CALIBRATION_FILE;
use robocal_pipeline::common::Finding;
use robocal_pipeline::Saved;

use crate::failure::{FailExt, Failure, POOR};

/// Exit code of a run stopped by Ctrl-C (128 + SIGINT).
pub const INTERRUPTED_EXIT_CODE: i32 = 130;

/// Installs the Ctrl-C handler. Before a write commits it removes the
/// write's temporaries and exits 130, leaving the output folder as it was;
/// once a write has committed it lets the run finish, since its outputs
/// are then complete.
pub fn install_interrupt_handler() {
    let result = ctrlc::set_handler(|| {
        if robocal_outputs::abandon() {
            eprintln!("interrupted: no output was written");
            std::process::exit(INTERRUPTED_EXIT_CODE);
        }
        eprintln!("interrupted after the outputs were committed: finishing");
    });
    if let Err(e) = result {
        eprintln!(
            "warning: cannot catch Ctrl-C ({e}); an interrupted run may leave a temporary file, which the next run removes"
        );
    }
}

/// Installs a panic hook for the command line: a panic is a bug in robocal,
/// never the user's fault, so it removes the temporary files of a write in
/// progress and says so in one line (a backtrace only with RUST_BACKTRACE).
pub fn install_panic_hook() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        robocal_outputs::remove_in_flight();
        eprintln!(
            "error: internal error in robocal (a bug, please report it with the input): {info}"
        );
        if std::env::var_os("RUST_BACKTRACE").is_some_and(|v| v != "0") {
            default(info);
        }
    }));
}

pub use robocal_pipeline::common::{folder_of, same_file};

/// Whether writing `out` would replace `input`: the same existing file, or
/// the same name in the same existing folder.
pub fn would_replace(out: &Path, input: &Path) -> bool {
    same_file(out, input)
        || (out.file_name() == input.file_name() && same_file(&folder_of(out), &folder_of(input)))
}

/// Error if any output would replace any input file; `flag` is the option
/// that chooses the output.
pub fn check_not_inputs(outputs: &[&Path], inputs: &[&Path], flag: &str) -> anyhow::Result<()> {
    for out in outputs {
        for input in inputs {
            if would_replace(out, input) {
                bail!(
                    "{} is an input file ({}); robocal never writes over its inputs: choose another {flag}",
                    out.display(),
                    input.display()
                );
            }
        }
    }
    Ok(())
}

/// The output folder `dir` made ready to receive `names`, before any
/// computation: not a file, none of `names` one of `inputs`, an
/// interrupted write completed, and every name free to write (robocal's
/// own output, or `force`). `flag` is the option that chooses the folder.
pub fn ready_folder(
    dir: &Path,
    names: &[&str],
    inputs: &[&Path],
    force: bool,
    flag: &str,
) -> Result<robocal_outputs::Folder, Failure> {
    if dir.exists() && !dir.is_dir() {
        let what = if inputs.iter().any(|i| same_file(i, dir)) {
            "an input file"
        } else {
            "a file"
        };
        return Err(Failure::input(anyhow::anyhow!(
            "the output folder {} is {what}, not a folder; choose another {flag}",
            dir.display()
        )));
    }
    let outputs: Vec<PathBuf> = names.iter().map(|n| dir.join(n)).collect();
    let outputs: Vec<&Path> = outputs.iter().map(PathBuf::as_path).collect();
    check_not_inputs(&outputs, inputs, flag).input()?;
    let folder = robocal_outputs::Folder::new(dir);
    folder.recover().input()?;
    folder.check(names, force).input()?;
    Ok(folder)
}

/// Writes `files`, derived by `command` (whose option `flag` chooses the
/// folder) from the calibration `source` (its path and sha256), into `dir`
/// as one transaction. The folder's lock is not held from the read of the
/// calibration to this commit: under the lock, `check_source` compares
/// the calibration there with the one read, and a run replaces its
/// calibration, report and residuals in one transaction, so a change in
/// between is refused rather than mixed.
/// In short: never over one of `inputs`, nor over a file robocal did
/// not write unless `force`, and never beside another calibration
/// (`Transaction::check_source`); each file's origin (the command, the calibration's
/// sha256) goes into the folder's manifest.
pub fn write_derived(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    inputs: &[&Path],
    force: bool,
    (command, flag): (&str, &str),
    source: (&Path, &str),
) -> Result<(), Failure> {
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    let folder = ready_folder(dir, &names, inputs, force, flag)?;
    let txn = folder.begin().input()?;
    txn.check_source(CALIBRATION_FILE, source.1, source.0)
        .input()?;
    txn.write(files, &[], force, &Origin::derived(command, source.1))
        .input()?;
    Ok(())
}

/// Writes one file derived from a calibration ([`write_derived`]); its
/// option is `-o`.
pub fn write_one(
    out: &Path,
    bytes: Vec<u8>,
    inputs: &[&Path],
    force: bool,
    command: &str,
    source: (&Path, &str),
) -> Result<(), Failure> {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| anyhow::anyhow!("{}: not a file name", out.display()))
        .input()?;
    write_derived(
        &folder_of(out),
        &[(name, bytes)],
        inputs,
        force,
        (command, "-o"),
        source,
    )
}

/// Refuses a calibration its run judged poor, unless `allow`: exit 3, the
/// problems listed.
pub fn refuse_poor(saved: &Saved, allow: bool) -> Result<(), Failure> {
    match saved.poor().filter(|_| !allow) {
        None => Ok(()),
        Some(why) => Err(Failure {
            code: POOR,
            error: anyhow::anyhow!(
                "{}: the run judged this calibration poor: {why}\n--allow-poor uses it anyway",
                saved.path.display()
            ),
        }),
    }
}

/// Refuses `out` when it names one of the saved run's own files (its
/// report, calibration, URDF, residuals, page, timings or exports), which
/// robocal wrote and so would otherwise replace without `--force`.
pub fn refuse_run_outputs(out: &Path, saved: &Saved) -> Result<(), Failure> {
    let dir = folder_of(&saved.path);
    let mut taken: Vec<PathBuf> = saved.read.clone();
    if let Some(o) = saved.outputs() {
        taken.extend(o.names().iter().map(|n| dir.join(n)));
    }
    if taken.iter().any(|t| would_replace(out, t)) {
        return Err(Failure::input(anyhow::anyhow!(
            "{} is one of the calibration's own files; choose another -o",
            out.display()
        )));
    }
    Ok(())
}

/// Prints `findings` on stderr, each marked by its severity.
pub fn print_findings(findings: &[Finding]) {
    for f in findings {
        eprintln!("{f}");
    }
}
