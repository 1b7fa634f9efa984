//! From what was dropped to the files of one drill: zip archives and gzip files opened within
//! the size budget, paths cleaned up and a leading folder (`mydrill/drill.json`) removed.
//!
//! Decompression is bounded by the bytes still left in the budget, measured on what actually
//! comes out rather than on sizes an archive declares, so a zip bomb stops at the limit. A
//! truncated gzip file keeps what could be decompressed (a warning says so): the readers
//! skip the last, cut line and the rest of a long log is still usable.

use std::borrow::Cow;
use std::io::Read;

use super::Limits;
use super::error::{At, ErrorKind, FormatError};

/// One file of the drill, in memory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct InFile {
    /// Path inside the drill, `/`-separated, leading folder removed.
    pub path: String,
    /// The name to use in messages (for archive members: `drill.zip/positions.csv`).
    pub shown: String,
    pub bytes: Vec<u8>,
}

impl InFile {
    /// The last path component.
    pub fn base_name(&self) -> &str {
        self.path.rsplit('/').next().unwrap_or(&self.path)
    }

    /// The base name without its extension(s): the node a GPS track or a CARMEN log is for.
    pub fn stem(&self) -> &str {
        let b = self.base_name();
        b.split('.').next().filter(|s| !s.is_empty()).unwrap_or(b)
    }
}

const ZIP_MAGIC: &[u8] = b"PK\x03\x04";
const EMPTY_ZIP_MAGIC: &[u8] = b"PK\x05\x06";
const GZIP_MAGIC: &[u8] = b"\x1f\x8b";
const ENCRYPTED: &str = "the entry is encrypted: expected a plain zip";

/// Human-readable size.
pub(crate) fn size_text(bytes: u64) -> String {
    const GB: f64 = 1e9;
    const MB: f64 = 1e6;
    let b = bytes as f64;
    if b >= GB {
        format!("{:.1} GB", b / GB)
    } else if b >= MB {
        format!("{:.1} MB", b / MB)
    } else {
        format!("{bytes} bytes")
    }
}

/// `a\b/./c` → `a/b/c`; leading `/` and `./` dropped, and `x/../` resolved, a `..` with
/// nothing before it dropped (a zip of `../drill.json`, …): paths here only name files,
/// nothing is written to them.
pub(crate) fn clean_path(p: &str) -> String {
    let mut parts: Vec<&str> = Vec::new();
    for c in p.split(['/', '\\']) {
        match c {
            "" | "." => {}
            ".." => {
                parts.pop();
            }
            c => parts.push(c),
        }
    }
    parts.join("/")
}

fn lower_ends_with(name: &str, suffix: &str) -> bool {
    name.len() >= suffix.len() && name.get(name.len() - suffix.len()..).is_some_and(|e| e.eq_ignore_ascii_case(suffix))
}

fn too_large(file: &str, what: &str, limits: &Limits) -> FormatError {
    FormatError::file(
        file,
        ErrorKind::TooLarge,
        format!(
            "{what} more than this viewer can hold ({}); split the drill or raise the limit",
            size_text(limits.max_total_bytes)
        ),
    )
}

/// Refuses files of these (name, size) whose sizes together pass the limit, naming the largest.
/// The viewer asks before it reads a drop or a pick: a browser would otherwise copy every byte
/// into the page's memory first.
pub fn check_sizes<'a>(files: impl IntoIterator<Item = (&'a str, u64)>, limits: &Limits) -> Result<(), FormatError> {
    let (mut total, mut biggest) = (0u64, ("drop", 0u64));
    for (name, size) in files {
        total = total.saturating_add(size);
        if size > biggest.1 {
            biggest = (name, size);
        }
    }
    if total > limits.max_total_bytes {
        return Err(too_large(biggest.0, &format!("the files dropped together are {}:", size_text(total)), limits));
    }
    Ok(())
}

/// Reads at most `budget` bytes of a decompressing reader; more is a [`ErrorKind::TooLarge`].
/// Returns the bytes and whether the stream ended early (truncated input).
fn read_bounded(
    mut r: impl Read,
    budget: u64,
    shown: &str,
    limits: &Limits,
) -> Result<(Vec<u8>, Option<String>), FormatError> {
    let mut out = Vec::new();
    let mut limited = (&mut r).take(budget.saturating_add(1));
    let result = limited.read_to_end(&mut out);
    if out.len() as u64 > budget {
        return Err(too_large(shown, "decompressed, it is", limits));
    }
    match result {
        Ok(_) => Ok((out, None)),
        Err(e) => Ok((out, Some(e.to_string()))),
    }
}

/// Expands the dropped files: zips become their members, `.gz` files their content.
pub(crate) fn unpack(
    files: Vec<(String, Vec<u8>)>,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Vec<InFile>, FormatError> {
    check_sizes(files.iter().map(|(n, b)| (n.as_str(), b.len() as u64)), limits)?;
    let mut budget = limits.max_total_bytes;
    let mut out = Vec::new();
    // A browser hands over dropped files in no particular order: sort, so that the same drop
    // always gives the same drill and the same warnings.
    let mut files = files;
    files.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, bytes) in files {
        let path = clean_path(&name);
        let is_zip =
            lower_ends_with(&path, ".zip") || bytes.starts_with(ZIP_MAGIC) || bytes.starts_with(EMPTY_ZIP_MAGIC);
        if is_zip {
            for (member, data) in unzip(&name, &bytes, &mut budget, limits, warnings)? {
                let shown = format!("{name}/{member}");
                out.push(gunzip_if_needed(
                    InFile { path: clean_path(&member), shown, bytes: data },
                    &mut budget,
                    limits,
                    warnings,
                )?);
            }
        } else {
            out.push(gunzip_if_needed(InFile { path, shown: name, bytes }, &mut budget, limits, warnings)?);
        }
    }
    strip_leading_folder(&mut out);
    Ok(out)
}

fn unzip(
    name: &str,
    bytes: &[u8],
    budget: &mut u64,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<Vec<(String, Vec<u8>)>, FormatError> {
    if bytes.is_empty() {
        return Err(FormatError::file(name, ErrorKind::Empty, "the zip file is empty"));
    }
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| {
        let (kind, what) = if bytes.starts_with(ZIP_MAGIC) {
            (
                ErrorKind::Truncated,
                "the zip archive is truncated or damaged (its table of contents at the end is missing)",
            )
        } else {
            (ErrorKind::Corrupt, "not a zip archive")
        };
        FormatError::file(name, kind, format!("{what}: {e}"))
    })?;
    let mut members = Vec::new();
    for i in 0..archive.len() {
        // The entry's name from the archive's directory, taken before the entry is opened so
        // that a refusal to open it (an encrypted entry, refused by the archive reader before
        // it can say so) names it too.
        let member =
            archive.name_for_index(i).and_then(Result::ok).map_or_else(|| format!("entry {}", i + 1), Cow::into_owned);
        let at = At::Item(format!("entry \"{}\"", super::text::excerpt(&member)));
        let mut entry = archive.by_index(i).map_err(|e| match e {
            zip::result::ZipError::UnsupportedArchive(why) if why == zip::result::ZipError::PASSWORD_REQUIRED => {
                FormatError::new(name, at.clone(), ErrorKind::Corrupt, ENCRYPTED)
            }
            e => FormatError::new(name, at.clone(), ErrorKind::Corrupt, e.to_string()),
        })?;
        if entry.is_dir() {
            continue;
        }
        // Deflate (and stored) is what every zip tool writes by default; bzip2, LZMA or zstd
        // entries would otherwise fail to read as if the archive were damaged.
        if !matches!(entry.compression(), zip::CompressionMethod::Stored | zip::CompressionMethod::Deflated) {
            return Err(FormatError::new(
                name,
                at,
                ErrorKind::Unrecognised,
                format!(
                    "compressed with {}, which this viewer does not read: zip the folder again with the usual (deflate) compression",
                    entry.compression()
                ),
            ));
        }
        if entry.encrypted() {
            return Err(FormatError::new(name, at, ErrorKind::Corrupt, ENCRYPTED));
        }
        if lower_ends_with(&member, ".zip") {
            warnings.push(format!("{name}: ignored {member}: a zip inside a zip is not read"));
            continue;
        }
        // Declared sizes can lie, so this is only a quick refusal; the real bound is below.
        if entry.size() > *budget {
            return Err(too_large(
                &format!("{name}/{member}"),
                &format!("it declares {},", size_text(entry.size())),
                limits,
            ));
        }
        let (data, cut) = read_bounded(&mut entry, *budget, &format!("{name}/{member}"), limits)?;
        if let Some(why) = cut {
            return Err(FormatError::new(
                name,
                at,
                ErrorKind::Truncated,
                format!("cannot read the entry (truncated or damaged archive): {why}"),
            ));
        }
        *budget -= data.len() as u64;
        members.push((member, data));
    }
    Ok(members)
}

fn gunzip_if_needed(
    f: InFile,
    budget: &mut u64,
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<InFile, FormatError> {
    let named_gz = lower_ends_with(&f.path, ".gz");
    if !named_gz && !f.bytes.starts_with(GZIP_MAGIC) {
        return Ok(f);
    }
    if f.bytes.is_empty() {
        return Err(FormatError::empty(&f.shown, "gzip data"));
    }
    if !f.bytes.starts_with(GZIP_MAGIC) {
        return Err(FormatError::new(
            &f.shown,
            At::Byte(0),
            ErrorKind::Corrupt,
            "not gzip data (it does not start with 1f 8b)",
        ));
    }
    let (data, cut) = read_bounded(flate2::read::MultiGzDecoder::new(f.bytes.as_slice()), *budget, &f.shown, limits)?;
    if let Some(why) = cut {
        if data.is_empty() {
            return Err(FormatError::file(&f.shown, ErrorKind::Corrupt, format!("cannot decompress: {why}")));
        }
        warnings.push(format!(
            "{}: the compressed file is truncated or damaged ({why}); read the first {} that could be decompressed",
            f.shown,
            size_text(data.len() as u64)
        ));
    }
    *budget -= data.len() as u64;
    let path = if named_gz { f.path.get(..f.path.len() - 3).unwrap_or(&f.path).to_string() } else { f.path };
    Ok(InFile { path, shown: f.shown, bytes: data })
}

/// Removes the folder that holds `drill.json` (or, without a manifest, the folder that all
/// files share) from every path under it.
fn strip_leading_folder(files: &mut [InFile]) {
    let is_manifest = |p: &str| p.rsplit('/').next() == Some(super::manifest::FILE_NAME);
    let manifest_dirs: Vec<&str> = files
        .iter()
        .filter(|f| is_manifest(&f.path) && !is_junk(&f.path))
        .map(|f| f.path.rsplit_once('/').map_or("", |(d, _)| d))
        .collect();
    let prefix = match manifest_dirs.as_slice() {
        [one] => one.to_string(),
        // Several manifests are a conflict the caller reports; none: the shared folder.
        [_, _, ..] => return,
        [] => common_dir(files.iter().filter(|f| !is_junk(&f.path)).map(|f| f.path.as_str())),
    };
    if prefix.is_empty() {
        return;
    }
    let with_slash = format!("{prefix}/");
    for f in files.iter_mut() {
        if let Some(rest) = f.path.strip_prefix(&with_slash) {
            f.path = rest.to_string();
        }
    }
}

fn common_dir<'a>(paths: impl Iterator<Item = &'a str>) -> String {
    let mut common: Option<Vec<&str>> = None;
    for p in paths {
        let dirs: Vec<&str> = p.split('/').collect();
        let dirs = dirs.get(..dirs.len().saturating_sub(1)).unwrap_or_default();
        common = Some(match common {
            None => dirs.to_vec(),
            Some(c) => c.iter().zip(dirs).take_while(|(a, b)| a == b).map(|(a, _)| *a).collect(),
        });
    }
    common.unwrap_or_default().join("/")
}

/// Files that come along with folders and archives but are never drill data: hidden files,
/// macOS resource forks, documents and pictures (also the maps `rescuemap fuse --map-out`
/// writes, `.pgm` beside its `.yaml` and `.png`, when they are written into the drill folder).
pub fn is_junk(path: &str) -> bool {
    const EXTENSIONS: [&str; 21] = [
        ".md", ".txt", ".pdf", ".png", ".jpg", ".jpeg", ".gif", ".html", ".htm", ".yaml", ".yml", ".toml", ".py",
        ".sh", ".rtf", ".doc", ".docx", ".odt", ".ini", ".db", ".pgm",
    ];
    let base = path.rsplit('/').next().unwrap_or(path);
    let lower = base.to_ascii_lowercase();
    path.split('/').any(|c| c.starts_with('.') || c == "__MACOSX")
        || lower.starts_with("readme")
        || lower.starts_with("license")
        || lower.starts_with("notes")
        || EXTENSIONS.iter().any(|e| lower.ends_with(e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn f(path: &str) -> InFile {
        InFile { path: path.to_string(), shown: path.to_string(), bytes: Vec::new() }
    }

    #[test]
    fn leading_folder_is_removed() {
        let mut v = vec![f("mydrill/drill.json"), f("mydrill/gps/n01.gpx"), f("__MACOSX/mydrill/._drill.json")];
        strip_leading_folder(&mut v);
        assert_eq!(v[0].path, "drill.json");
        assert_eq!(v[1].path, "gps/n01.gpx");
        let mut v = vec![f("a/b/x.gpx"), f("a/b/y.nmea")];
        strip_leading_folder(&mut v);
        assert_eq!((v[0].path.as_str(), v[1].path.as_str()), ("x.gpx", "y.nmea"));
        assert_eq!(clean_path("./a\\b//c"), "a/b/c");
        // `..` goes back a folder, and past the first one it has nowhere to go.
        assert_eq!(clean_path("x/../n01.gpx"), "n01.gpx");
        assert_eq!(clean_path("../../d/drill.json"), "d/drill.json");
    }

    #[test]
    fn stems_name_nodes() {
        assert_eq!(f("gps/n01.gpx").stem(), "n01");
        assert_eq!(f("intel-corrected.log").stem(), "intel-corrected");
        assert!(is_junk("mydrill/README.md") && is_junk(".DS_Store") && !is_junk("gps/n01.gpx"));
    }
}
