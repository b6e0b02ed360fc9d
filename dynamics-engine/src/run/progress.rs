//! Progress display: an indicatif bar over simulated time, shown only when stderr is a terminal
//! (so logs and CI output stay clean).
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// Progress over `0..t_end` of simulated time; a no-op when stderr is not a terminal.
pub struct Progress {
    bar: Option<ProgressBar>,
    t_end: f64,
}

const TICKS: u64 = 1000;

impl Progress {
    pub fn new(t_end: f64, label: &str) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(TICKS);
            if let Ok(style) =
                ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% {msg} ({elapsed})")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(label.to_string());
            b
        });
        Progress { bar, t_end }
    }

    /// A progress object that never draws (library use, tests, sweeps).
    pub fn hidden() -> Progress {
        Progress {
            bar: None,
            t_end: 0.0,
        }
    }

    /// Report the current simulated time and a short status message.
    pub fn update(&self, t: f64, msg: impl FnOnce() -> String) {
        if let Some(b) = &self.bar {
            let frac = if self.t_end > 0.0 {
                (t / self.t_end).clamp(0.0, 1.0)
            } else {
                1.0
            };
            b.set_position((frac * TICKS as f64) as u64);
            b.set_message(msg());
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
