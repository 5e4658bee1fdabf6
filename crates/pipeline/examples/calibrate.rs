//! A calibration through the library alone: prints the report as JSON, the
//! same JSON `robocal run CONFIG` writes to report.json (without the
//! `outputs` it names, since nothing is written here).
//!
//!     cargo run --release --example calibrate -- configs/puma.yaml

use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: calibrate CONFIG.yaml");
        return ExitCode::from(2);
    };
    match robocal_pipeline::calibrate(std::path::Path::new(&path), &robocal_pipeline::Silent) {
        Ok(run) => {
            print!("{}", run.report.to_json());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_bad_input() { 2 } else { 1 })
        }
    }
}
