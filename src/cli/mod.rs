//! The command line's side of file handling: native file-system access that the browser does
//! not have, handing in-memory files to [`crate::formats`].

pub mod commands;
pub mod load;
pub mod report;
pub mod svg;
