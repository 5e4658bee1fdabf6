//! Progress of the steps that can take seconds (cross-validation folds,
//! model selection), reported to whoever drives the computation. The
//! library only calls these hooks; a command-line front end draws bars,
//! others ignore them ([`Silent`]).

/// Receives progress reports. Every method has a do-nothing default.
/// `Sync`: cross-validation folds and model-selection candidates run in
/// parallel and report from their threads.
pub trait Progress: Sync {
    /// A task starts: `total` steps if known.
    fn begin(&self, task: &str, total: Option<usize>) {
        let _ = (task, total);
    }
    /// One step of the current task is done.
    fn advance(&self) {}
    /// The current task is over.
    fn end(&self) {}
}

/// Ignores all progress.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}
