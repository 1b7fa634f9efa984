//! Reads a drill from a path on disk — a drill folder, a `.zip`, a `.rmap` bundle or a single
//! CARMEN/GPX/NMEA file — into in-memory files and hands them to [`formats::load_files`], the
//! same entry point the browser's file drop uses.
//!
//! Sizes are checked from file metadata before anything is read, so an oversized drill is
//! refused without filling memory first.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::formats::{self, Limits, Loaded};

/// Folders deeper than this inside a drill folder are not walked (a drill has `gps/` at most;
/// the bound also stops symbolic-link cycles).
const MAX_DEPTH: usize = 8;

/// Every regular file under `dir`, as (path relative to `dir` with `/` separators, absolute
/// path), sorted so that loading is reproducible.
fn files_under(dir: &Path) -> anyhow::Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), String::new(), 0usize)];
    while let Some((here, rel, depth)) = stack.pop() {
        let entries = std::fs::read_dir(&here).with_context(|| format!("cannot list {}", here.display()))?;
        for entry in entries {
            let entry = entry.with_context(|| format!("cannot list {}", here.display()))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let rel_name = if rel.is_empty() { name } else { format!("{rel}/{name}") };
            let path = entry.path();
            let meta = std::fs::metadata(&path).with_context(|| format!("cannot read {}", path.display()))?;
            if meta.is_dir() {
                if depth + 1 < MAX_DEPTH {
                    stack.push((path, rel_name, depth + 1));
                }
            } else if meta.is_file() {
                out.push((rel_name, path));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn check_size(total: u64, what: &Path, limits: &Limits) -> anyhow::Result<()> {
    if total > limits.max_total_bytes {
        bail!(
            "{}: {} bytes is more than the limit of {} bytes; split the drill or raise the limit",
            what.display(),
            total,
            limits.max_total_bytes
        );
    }
    Ok(())
}

/// The in-memory files of a path: a folder's files (named by the folder and their path in it,
/// `field-b/gps/n01.nmea`, as a dropped folder is, so that a drill without a name is named
/// after its folder and messages say which drill), or one file (named by its file name).
pub fn read_path_files(path: &Path, limits: &Limits) -> anyhow::Result<Vec<(String, Vec<u8>)>> {
    let meta = std::fs::metadata(path).with_context(|| format!("cannot open {}", path.display()))?;
    let listed = if meta.is_dir() {
        // `.` and `..` have no name of their own: the folder's real one.
        let folder = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .or_else(|| path.canonicalize().ok()?.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "drill".to_string());
        files_under(path)?.into_iter().map(|(n, p)| (format!("{folder}/{n}"), p)).collect()
    } else {
        let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        vec![(name, path.to_path_buf())]
    };
    let mut total = 0u64;
    for (_, p) in &listed {
        total += std::fs::metadata(p).map(|m| m.len()).with_context(|| format!("cannot read {}", p.display()))?;
    }
    check_size(total, path, limits)?;
    // A device or a pipe tells no size beforehand (`/dev/zero` is 0 bytes by its metadata):
    // what is read is counted too, and reading stops one byte past the limit.
    let mut read = 0u64;
    listed
        .into_iter()
        .map(|(name, p)| {
            let mut bytes = Vec::new();
            let room = limits.max_total_bytes.saturating_sub(read).saturating_add(1);
            std::fs::File::open(&p)
                .and_then(|f| f.take(room).read_to_end(&mut bytes))
                .with_context(|| format!("cannot read {}", p.display()))?;
            read = read.saturating_add(bytes.len() as u64);
            check_size(read, path, limits)?;
            Ok((name, bytes))
        })
        .collect()
}

/// Reads the drill at `path`.
pub fn read_drill_path(path: &Path, limits: &Limits) -> anyhow::Result<Loaded> {
    let files = read_path_files(path, limits)?;
    if files.is_empty() {
        bail!("{}: the folder is empty: expected drill.json and the drill's tables", path.display());
    }
    formats::load_files(files, limits).with_context(|| format!("cannot load the drill {}", path.display()))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_example_folder_and_a_real_log() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let l = read_drill_path(&root.join("sample-logs/example-drill"), &Limits::default()).unwrap();
        assert_eq!(l.drill.nodes.len(), 3);
        // The real Intel log, read in place: one scan for each of its FLASER lines.
        let intel = root.join("../shared/data/real/intel-corrected.log.gz");
        let mut text = String::new();
        let file = std::fs::File::open(&intel).unwrap_or_else(|e| panic!("{}: {e}", intel.display()));
        std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(file), &mut text).unwrap();
        let flaser = text.lines().filter(|l| l.starts_with("FLASER ")).count();
        assert!(flaser > 0);
        assert_eq!(read_drill_path(&intel, &Limits::default()).unwrap().drill.scans.len(), flaser);
    }

    #[test]
    fn a_folder_without_a_name_is_named_after_it() {
        // drill.json without "name": the drill takes the folder's (docs/formats.md), also when
        // the folder is given as `.`.
        let dir = std::env::temp_dir().join(format!("rescuemap-unnamed-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("drill.json"), r#"{"format":"rescuemap-drill/1","nodes":[{"id":"n01"}]}"#).unwrap();
        std::fs::write(dir.join("positions.csv"), "t,node,x,y,indoor\n0,n01,1,2,0\n").unwrap();
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(read_drill_path(&dir, &Limits::default()).unwrap().drill.config.name, name);
        assert_eq!(read_drill_path(&dir.join("."), &Limits::default()).unwrap().drill.config.name, name);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn oversized_input_is_refused_before_reading() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let e = read_drill_path(&root.join("sample-logs/example-drill"), &Limits { max_total_bytes: 100 }).unwrap_err();
        assert!(e.to_string().contains("more than the limit of 100 bytes"), "{e}");
    }
}
