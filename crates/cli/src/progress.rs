//! Progress reports: the CLI's observers of long library operations.
//!
//! Library crates report progress through observer traits; this module turns those reports into
//! `indicatif` bars on a terminal. When stderr is not a terminal (a Slurm job's log, CI, a pipe)
//! a bar would be hidden and a long step would look stuck, so the same bar prints plain lines
//! instead, at most one every [`PLAIN_LINE_INTERVAL`], with done/total, elapsed time and ETA.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

/// The shortest time between two plain progress lines.
pub const PLAIN_LINE_INTERVAL: Duration = Duration::from_secs(10);

/// A progress bar on stderr: drawn on a terminal, plain lines otherwise.
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let terminal = std::io::stderr().is_terminal();
    let (target, template) = if terminal {
        (
            ProgressDrawTarget::stderr(),
            "{msg:>12} [{elapsed_precise}] {wide_bar} {pos}/{len} ({per_sec}, {eta} left)",
        )
    } else {
        (
            ProgressDrawTarget::term_like(Box::new(PlainLines::default())),
            "progress: {msg} {pos}/{len} ({percent}%), {elapsed} elapsed, {eta} left",
        )
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("valid progress template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// A `TermLike` that ignores cursor movement and clearing and prints each drawn line to stderr,
/// the first at once and then at most one every [`PLAIN_LINE_INTERVAL`].
#[derive(Debug, Default)]
struct PlainLines {
    state: Mutex<PlainState>,
}

#[derive(Debug, Default)]
struct PlainState {
    pending: String,
    last_printed: Option<Instant>,
}

impl PlainLines {
    fn push(&self, text: &str) {
        let mut state = self.state.lock().expect("progress lock");
        state.pending.push_str(text);
    }
}

impl TermLike for PlainLines {
    fn width(&self) -> u16 {
        100
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.push(s);
        self.push("\n");
        Ok(())
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.push(s);
        Ok(())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        let mut state = self.state.lock().expect("progress lock");
        let line = std::mem::take(&mut state.pending);
        let line = line.trim();
        let due = state
            .last_printed
            .is_none_or(|t| t.elapsed() >= PLAIN_LINE_INTERVAL);
        if !line.is_empty() && due {
            crate::output::note_line(line);
            state.last_printed = Some(Instant::now());
        }
        Ok(())
    }
}

/// The terminal observer of the study's and the sweep's steps ([`casx_sweep::StepObserver`]):
/// one progress bar per step on stderr and a line per step, timed from the start.
pub struct StepLines {
    bar: Mutex<Option<ProgressBar>>,
    /// When the command started.
    pub start: Instant,
}

impl Default for StepLines {
    fn default() -> Self {
        Self {
            bar: Mutex::new(None),
            start: Instant::now(),
        }
    }
}

impl StepLines {
    /// Clears the current step's bar.
    pub fn finish_bar(&self) {
        if let Some(bar) = self.bar.lock().expect("progress lock").take() {
            bar.finish_and_clear();
        }
    }
    fn line(&self, what: &str) {
        self.finish_bar();
        crate::output::note_line(&format!(
            "[{:>6.1}s] {what}",
            self.start.elapsed().as_secs_f64()
        ));
    }
}

impl casx_sweep::StepObserver for StepLines {
    fn step(&self, what: &str) {
        self.line(what);
    }
    fn reused(&self, what: &str) {
        self.line(&format!("reusing {what}"));
    }
    fn warning(&self, what: &str) {
        self.line(&format!("WARNING: {what}"));
    }
    fn progress(&self, done: u64, total: u64) {
        let mut guard = self.bar.lock().expect("progress lock");
        let bar = guard.get_or_insert_with(|| bar(total, ""));
        bar.set_length(total);
        bar.set_position(done);
    }
}
