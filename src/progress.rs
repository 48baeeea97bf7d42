//! How far a long stage has come: the [`Progress`] sink that the library's stages report to
//! (sampling by cells, the narrow band by blocks, …), and [`NoProgress`], the one that
//! ignores everything. The library never prints; a caller that wants a progress bar
//! implements [`Progress`] (the command line does, with a terminal bar).
//!
//! A stage calls [`Progress::start`] once with its name and its number of units of work,
//! then [`Progress::inc`] as units finish (from any worker thread, in any order), and
//! [`Progress::finish`] when it ends; the units it reports add up to its length. Reporting
//! never changes the work: the same calls are made, in an order that may vary with the
//! scheduling, while the results stay the same.

/// A sink for the progress of long stages (see the module doc). Every method does nothing
/// by default.
pub trait Progress: Sync {
    /// A stage named `stage` begins, with `len` units of work.
    fn start(&self, stage: &'static str, len: u64) {
        let _ = (stage, len);
    }

    /// `n` more units of the current stage are done.
    fn inc(&self, n: u64) {
        let _ = n;
    }

    /// The current stage ended.
    fn finish(&self) {}
}

/// The sink that ignores every report.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
