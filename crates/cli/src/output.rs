//! Writes to stdout and stderr that never panic (issue 23): `println!` and `eprintln!` panic on a
//! closed pipe (`casx ... | head -1`).
//!
//! - [`outln!`](crate::outln) and [`out!`](crate::out) write to stdout and return the
//!   `io::Result`: the command's result, so a closed stdout ends the command, which `main` turns
//!   into a quiet exit 141.
//! - [`note!`](crate::note) writes a line to stderr and drops it when stderr is closed: notes and
//!   progress are not the command's result, so the work goes on.

/// `writeln!` to stdout; returns `std::io::Result<()>`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `write!` to stdout; returns `std::io::Result<()>`.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `writeln!` to stderr, dropped when stderr is closed (see [`note_line`]).
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::output::note_line(&format!($($arg)*))
    };
}

/// Writes `line` and a newline to stderr; a failed write (a closed stderr) is ignored, because a
/// note is not the command's result and the command must go on.
pub fn note_line(line: &str) {
    use std::io::Write as _;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{line}");
}
