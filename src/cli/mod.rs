//! The command line's side of file handling: native file-system access that the browser does
//! not have, handing in-memory files to [`crate::formats`].

/// `println!` that returns the error instead of panicking: a closed pipe (`rescuemap eval … |
/// head`) or a full disk is reported (main leaves quietly on a closed pipe), not a panic.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).context("cannot write to standard output")?
    }};
}

/// `print!` as [`outln!`] does `println!`.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*).context("cannot write to standard output")?
    }};
}

/// `eprintln!` that never panics: the messages on standard error (progress, warnings) are
/// for whoever watches, and a full stderr (`2>/dev/full`, where `eprintln!` panics) must not
/// stop the work. The result, on standard output or in the files written, is what the command
/// is for.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// Whether an error is standard output's reader having gone away (`| head`): nothing to report.
pub fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe))
}

pub mod commands;
pub mod load;
pub mod report;
pub mod svg;
