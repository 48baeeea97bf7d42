//! Progress bars with an ETA for the library's long stages ([`whorl::progress::Progress`]),
//! on a terminal only: when stderr is not a terminal nothing is drawn and nothing printed.

use std::io::IsTerminal;
use std::sync::Mutex;

use whorl::progress::Progress;

/// A bar per stage on stderr when it is a terminal (see the module doc).
pub struct StageBars {
    /// The model's or file's name, shown before the stage.
    name: String,
    /// Whether to draw at all.
    on: bool,
    /// The current stage's bar.
    bar: Mutex<Option<indicatif::ProgressBar>>,
}

impl StageBars {
    /// Bars for the stages of the work on `name`, drawn only on a terminal.
    pub fn new(name: &str) -> StageBars {
        StageBars {
            name: name.to_string(),
            on: std::io::stderr().is_terminal(),
            bar: Mutex::new(None),
        }
    }

    fn current(&self) -> std::sync::MutexGuard<'_, Option<indicatif::ProgressBar>> {
        self.bar.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Progress for StageBars {
    fn start(&self, stage: &'static str, len: u64) {
        if !self.on {
            return;
        }
        let b = indicatif::ProgressBar::new(len);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} {elapsed_precise} [{bar:30}] {pos}/{len}, ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        b.set_message(format!("{}: {stage}", self.name));
        if let Some(old) = self.current().replace(b) {
            old.finish_and_clear();
        }
    }

    fn inc(&self, n: u64) {
        // Called per leaf from every thread: no lock at all when nothing is drawn.
        if !self.on {
            return;
        }
        if let Some(b) = self.current().as_ref() {
            b.inc(n);
        }
    }

    fn finish(&self) {
        if let Some(b) = self.current().take() {
            b.finish_and_clear();
        }
    }
}

impl Drop for StageBars {
    fn drop(&mut self) {
        self.finish();
    }
}
