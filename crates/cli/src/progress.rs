//! Progress bars on stderr (indicatif) for the library's long steps, drawn
//! only when stderr is a terminal: piped or redirected output stays clean.

use std::io::IsTerminal;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use robocal_pipeline::Progress;

/// Draws one bar (or spinner) at a time.
pub struct Bars {
    enabled: bool,
    /// The bar; a mutex, since folds report from several threads.
    bar: Mutex<Option<ProgressBar>>,
}

impl Bars {
    /// Bars on stderr if it is a terminal and `quiet` is off.
    pub fn on_stderr(quiet: bool) -> Bars {
        Bars {
            enabled: !quiet && std::io::stderr().is_terminal(),
            bar: Mutex::new(None),
        }
    }
}

impl Bars {
    /// The bar, whatever a panicking holder left (a bar is only drawn).
    fn slot(&self) -> MutexGuard<'_, Option<ProgressBar>> {
        self.bar.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Progress for Bars {
    fn begin(&self, task: &str, total: Option<usize>) {
        if !self.enabled {
            return;
        }
        let bar = match total {
            Some(n) => ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr())
                .with_style(
                    ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({elapsed})")
                        .unwrap_or_else(|_| ProgressStyle::default_bar())
                        .progress_chars("=> "),
                ),
            None => {
                let s = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
                    .with_style(
                        ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
                    );
                s.enable_steady_tick(Duration::from_millis(100));
                s
            }
        };
        bar.set_message(task.to_string());
        bar.tick();
        if let Some(old) = self.slot().replace(bar) {
            old.finish_and_clear();
        }
    }

    fn advance(&self) {
        if let Some(b) = self.slot().as_ref() {
            b.inc(1);
        }
    }

    fn end(&self) {
        if let Some(b) = self.slot().take() {
            b.finish_and_clear();
        }
    }
}
