//! The repository's own files for the readers' tests: a folder's files as a drop gives them.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};

/// A path inside the repository.
pub fn repo(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// The files of a folder (not its subfolders' files) with their bytes, sorted by name.
pub fn files_in(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.sort();
    files
}

/// The example drill's files.
pub fn example() -> Vec<(String, Vec<u8>)> {
    files_in(&repo("sample-logs/example-drill"))
}

/// Replaces the first `from` in the file `name` of `files` by `to`; the file must hold `from`.
pub fn replace(files: &mut [(String, Vec<u8>)], name: &str, from: &str, to: &str) {
    let f = files.iter_mut().find(|(n, _)| n == name).unwrap();
    let text = String::from_utf8(f.1.clone()).unwrap();
    assert!(text.contains(from), "{name} has no {from:?}");
    f.1 = text.replacen(from, to, 1).into_bytes();
}
