//! What the command line prints. A closed stdout or stderr (`| head -1`,
//! `>&-`) stops the printing quietly: the command still finishes its work
//! and writes its files, and never panics as `println!` does on a broken
//! pipe.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);
static STDERR_CLOSED: AtomicBool = AtomicBool::new(false);

fn write_line(w: &mut dyn Write, closed: &AtomicBool, args: std::fmt::Arguments) {
    if closed.load(Ordering::Relaxed) {
        return;
    }
    if w.write_fmt(args)
        .and_then(|_| w.write_all(b"\n"))
        .and_then(|_| w.flush())
        .is_err()
    {
        // A reader that went away, a full disk behind a redirect: nothing
        // more is printed, the work goes on.
        closed.store(true, Ordering::Relaxed);
    }
}

/// One line on stdout.
pub fn out(args: std::fmt::Arguments) {
    write_line(&mut std::io::stdout().lock(), &STDOUT_CLOSED, args);
}

/// One line on stderr.
pub fn err(args: std::fmt::Arguments) {
    write_line(&mut std::io::stderr().lock(), &STDERR_CLOSED, args);
}

/// Whether stdout was found closed.
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(Ordering::Relaxed)
}

/// `println!` that never panics (see the module doc).
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::term::out(format_args!($($t)*)) };
}

/// `eprintln!` that never panics (see the module doc).
macro_rules! errln {
    ($($t:tt)*) => { $crate::cli::term::err(format_args!($($t)*)) };
}
