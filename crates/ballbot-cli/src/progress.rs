//! The progress bar of a run or a sweep on a terminal.

use std::io;

use console::Term;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

/// A bar for a run of `duration` (s), hidden until [`show`]n.
pub fn bar(duration: f64) -> ProgressBar {
    counter((duration * 1000.0) as u64, "ms simulated")
}

/// A bar counting to `len` things named `unit`, hidden until [`show`]n.
pub fn counter(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
    let template = format!("{{spinner}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{elapsed}}, eta {{eta}})");
    bar.set_style(
        ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// Draws `bar` on stderr from now on.
pub fn show(bar: &ProgressBar) {
    bar.set_draw_target(ProgressDrawTarget::term_like(Box::new(RoomForEcho(Term::stderr()))));
}

/// stderr as the bar sees it: [`ECHO`] columns narrower than it is.
/// indicatif pads its line to the width it is given, leaving the cursor in
/// the last column; the `^C` a terminal echoes on Ctrl-C would then wrap to
/// a new line, and the bar's clearing would clear that line and leave the
/// bar on screen. Two columns spare keep the echo on the bar's line.
#[derive(Debug)]
struct RoomForEcho(Term);

/// The columns kept free: the width of `^C`.
const ECHO: u16 = 2;

impl TermLike for RoomForEcho {
    fn width(&self) -> u16 {
        self.0.size().1.saturating_sub(ECHO).max(1)
    }

    fn height(&self) -> u16 {
        self.0.size().0
    }

    fn move_cursor_up(&self, n: usize) -> io::Result<()> {
        self.0.move_cursor_up(n)
    }

    fn move_cursor_down(&self, n: usize) -> io::Result<()> {
        self.0.move_cursor_down(n)
    }

    fn move_cursor_right(&self, n: usize) -> io::Result<()> {
        self.0.move_cursor_right(n)
    }

    fn move_cursor_left(&self, n: usize) -> io::Result<()> {
        self.0.move_cursor_left(n)
    }

    fn write_line(&self, s: &str) -> io::Result<()> {
        self.0.write_line(s)
    }

    fn write_str(&self, s: &str) -> io::Result<()> {
        self.0.write_str(s)
    }

    fn clear_line(&self) -> io::Result<()> {
        self.0.clear_line()
    }

    fn flush(&self) -> io::Result<()> {
        self.0.flush()
    }
}
