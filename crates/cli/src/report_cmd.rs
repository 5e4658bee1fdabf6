//! `robocal report`: report.html again, from a saved report.json (named, or
//! in a run's folder) and the residuals.csv beside it
//! (robocal-report's `again`, which reads and checks them).

use std::path::PathBuf;

use robocal_pipeline::report::again::again;

use crate::failure::{FailExt, Failure};
use crate::files;

/// Arguments of `robocal report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// A run's folder, or a report.json written by `robocal run` (its
    /// residuals.csv beside it).
    #[arg(value_name = "DIR|REPORT.json")]
    report: PathBuf,
    /// The page to write (default: report.html beside the report).
    #[arg(long, short = 'o', value_name = "FILE.html")]
    out: Option<PathBuf>,
    /// Overwrite an output file that robocal did not write (or that was changed since).
    #[arg(long)]
    force: bool,
}

/// Runs `robocal report`.
pub fn run(args: &ReportArgs) -> Result<(), Failure> {
    let page = again(&args.report, args.out.as_deref())
        .map_err(anyhow::Error::from)
        .input()?;
    let [report, residuals] = &page.read;
    files::write_one(
        &page.out,
        page.html.into_bytes(),
        &[report, residuals],
        args.force,
        "report",
        (&page.source.0, &page.source.1),
    )?;
    println!("wrote {}", page.out.display());
    Ok(())
}
