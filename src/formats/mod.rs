//! Readers and writers of drill files: the first stage of the flow, raw files → [`Drill`].
//!
//! A drill is the set of files dropped together (a folder, a `.zip` of it, a `.rmap` bundle,
//! or single files added to the open drill). They arrive here as in-memory `(name, bytes)`
//! pairs, so the browser and the command line share every reader; nothing in this module
//! touches the file system. The interchange format (`rescuemap-drill/1`) is documented for
//! exporter authors in `docs/formats.md`.
//!
//! Each file goes to the first `Importer` that accepts it (a quick look at its name and
//! first bytes), in a fixed order that reads the manifest before the tables that depend on
//! its nodes and frame. Bad input comes back as a [`FormatError`] that names the file and
//! the line; rows that can be skipped are, and [`Loaded::warnings`] says where.

mod assembly;
pub mod bundle;
pub mod capacity;
mod carmen;
mod error;
pub mod folder;
mod gps;
mod gpx;
mod manifest;
pub mod rfc3339;
mod tables;
mod text;
mod truth;
mod unpack;
pub mod wgs84;

pub use error::{At, ErrorKind, FormatError, MAX_BAD_FRACTION};
#[cfg(feature = "app")]
pub(crate) use unpack::size_text;
pub use unpack::{check_sizes, is_junk};

use assembly::{Assembly, NodeMode};
use unpack::InFile;

use crate::drill::Drill;

/// A drill read from files, with what was skipped or assumed on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    pub drill: Drill,
    /// Skipped rows (how many, and the first places), ignored files, assumed origins and start
    /// times. Sorted by the order the files were read in, so the same drop gives the same list.
    pub warnings: Vec<String>,
}

/// How much the viewer can hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Upper bound on the bytes dropped together, and separately on everything they
    /// decompress to. Checked before reading or decompressing anything.
    pub max_total_bytes: u64,
}

impl Default for Limits {
    /// 1 GiB, what a browser tab can hold comfortably next to the map.
    fn default() -> Self {
        Limits { max_total_bytes: 1 << 30 }
    }
}

/// A reader of one kind of file. `accepts` must be quick: it sees the path (inside the drill
/// folder) and at most [`SNIFF_BYTES`] bytes.
pub(crate) trait Importer: Sync {
    /// What the file is, for messages ("the manifest drill.json").
    fn what(&self) -> &'static str;
    fn accepts(&self, path: &str, first_bytes: &[u8]) -> bool;
    /// A drop may hold at most one file of this kind.
    fn unique(&self) -> bool {
        false
    }
    /// Needs a manifest (or an open drill) for its node names and frame.
    fn needs_nodes(&self) -> bool {
        false
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError>;
}

/// How much of a file [`Importer::accepts`] sees.
pub(crate) const SNIFF_BYTES: usize = 512;

fn ends_with_ci(path: &str, suffix: &str) -> bool {
    path.len() >= suffix.len() && path.get(path.len() - suffix.len()..).is_some_and(|e| e.eq_ignore_ascii_case(suffix))
}

fn base_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

struct BundleImporter;
impl Importer for BundleImporter {
    fn what(&self) -> &'static str {
        "a .rmap bundle"
    }
    fn accepts(&self, path: &str, first: &[u8]) -> bool {
        ends_with_ci(path, ".rmap") || bundle::is_bundle(first)
    }
    fn unique(&self) -> bool {
        true
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        asm.drill = bundle::read(&file.shown, &file.bytes)?;
        asm.has_manifest = true;
        Ok(())
    }
}

struct ManifestImporter;
impl Importer for ManifestImporter {
    fn what(&self) -> &'static str {
        "the manifest drill.json"
    }
    fn accepts(&self, path: &str, _: &[u8]) -> bool {
        base_name(path) == manifest::FILE_NAME
    }
    fn unique(&self) -> bool {
        true
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        let m = manifest::read(&file.shown, &file.bytes)?;
        asm.drill.config = m.config;
        asm.drill.nodes = m.nodes;
        asm.truth_name = m.truth;
        asm.warnings.extend(m.warnings);
        asm.has_manifest = true;
        Ok(())
    }
}

struct TruthImporter;
impl Importer for TruthImporter {
    fn what(&self) -> &'static str {
        "a truth .geojson"
    }
    fn accepts(&self, path: &str, _: &[u8]) -> bool {
        ends_with_ci(path, ".geojson")
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        if let Some(named) = &asm.truth_name
            && named != &file.path
        {
            asm.warnings.push(format!("{}: ignored: drill.json names \"{named}\" as the truth", file.shown));
            return Ok(());
        }
        let (t, w) = truth::read(&file.shown, &file.bytes)?;
        asm.add_truth(t);
        asm.warnings.extend(w);
        Ok(())
    }
}

/// The three tables differ only in name and reader.
struct TableImporter {
    name: &'static str,
    what: &'static str,
    read: fn(&InFile, &mut Assembly) -> Result<(), FormatError>,
}
impl Importer for TableImporter {
    fn what(&self) -> &'static str {
        self.what
    }
    fn accepts(&self, path: &str, _: &[u8]) -> bool {
        base_name(path) == self.name
    }
    fn unique(&self) -> bool {
        true
    }
    fn needs_nodes(&self) -> bool {
        true
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        (self.read)(file, asm)
    }
}

struct GpxImporter;
impl Importer for GpxImporter {
    fn what(&self) -> &'static str {
        "a GPX track"
    }
    fn accepts(&self, path: &str, first: &[u8]) -> bool {
        ends_with_ci(path, ".gpx") || (ends_with_ci(path, ".xml") && first.windows(4).any(|w| w == b"<gpx"))
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        gpx::read(file, asm)
    }
}

struct NmeaImporter;
impl Importer for NmeaImporter {
    fn what(&self) -> &'static str {
        "an NMEA 0183 log"
    }
    fn accepts(&self, path: &str, first: &[u8]) -> bool {
        ends_with_ci(path, ".nmea")
            || ((ends_with_ci(path, ".txt") || ends_with_ci(path, ".log")) && gps::looks_like_nmea(first))
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        gps::read_nmea(file, asm)
    }
}

struct CarmenImporter;
impl Importer for CarmenImporter {
    fn what(&self) -> &'static str {
        "a CARMEN log"
    }
    fn accepts(&self, path: &str, first: &[u8]) -> bool {
        ends_with_ci(path, ".clf")
            || ends_with_ci(path, ".log")
            || (ends_with_ci(path, ".txt") && carmen::looks_like_carmen(first))
    }
    fn read(&self, file: &InFile, asm: &mut Assembly) -> Result<(), FormatError> {
        carmen::read(file, asm)
    }
}

/// Every importer, in the order files are read: a bundle or the manifest first, because the
/// others need its nodes and frame.
static IMPORTERS: [&dyn Importer; 9] = [
    &BundleImporter,
    &ManifestImporter,
    &TruthImporter,
    &TableImporter { name: tables::POSITIONS, what: "the positions table", read: tables::read_positions },
    &TableImporter { name: tables::BEACONS, what: "the beacons table", read: tables::read_beacons },
    &TableImporter { name: tables::SCANS, what: "the scans table", read: tables::read_scans },
    &GpxImporter,
    &NmeaImporter,
    &CarmenImporter,
];
const BUNDLE: usize = 0;
const MANIFEST: usize = 1;

/// Files paired with the index of the importer that reads them, in reading order.
fn classify(files: Vec<InFile>, warnings: &mut Vec<String>) -> Result<Vec<(usize, InFile)>, FormatError> {
    let mut out: Vec<(usize, InFile)> = Vec::new();
    for f in files {
        // Notes, hidden files and a Mac's `__MACOSX/._n01.gpx` companions are passed over before
        // any importer looks at them: their names may end like drill files.
        if unpack::is_junk(&f.path) {
            warnings.push(format!("ignored {}: not drill data", f.shown));
            continue;
        }
        let first = f.bytes.get(..SNIFF_BYTES.min(f.bytes.len())).unwrap_or_default();
        match IMPORTERS.iter().position(|i| i.accepts(&f.path, first)) {
            Some(i) => out.push((i, f)),
            None => {
                return Err(FormatError::file(
                    &f.shown,
                    ErrorKind::Unrecognised,
                    "not a drill file: expected drill.json, positions.csv, beacons.csv, scans.csv, a .geojson truth, \
                     a .gpx or .nmea GPS log, a CARMEN .clf/.log[.gz], a .zip of a drill folder or a .rmap bundle",
                ));
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.path.cmp(&b.1.path)));
    for pair in out.windows(2) {
        let [(i, a), (j, b)] = pair else { continue };
        if i != j {
            continue;
        }
        let unique = IMPORTERS.get(*i).is_some_and(|imp| imp.unique());
        // The same file twice, once compressed (truth.geojson and truth.geojson.gz), would be
        // read twice: its obstacles doubled, its fixes or scans refused as going back in time.
        // (Of a kind a drill has one of, the refusal below says so.)
        if !unique && a.path == b.path && (compressed_copy(&a.shown, &b.shown) || compressed_copy(&b.shown, &a.shown)) {
            return Err(FormatError::file(
                &b.shown,
                ErrorKind::Conflict,
                format!("{} and {} are the same file, one of them compressed: a drill has it once", a.shown, b.shown),
            ));
        }
        if unique {
            return Err(FormatError::file(
                &b.shown,
                ErrorKind::Conflict,
                format!(
                    "{} and {} are both {}: a drill has one",
                    a.shown,
                    b.shown,
                    IMPORTERS.get(*i).map_or("", |x| x.what())
                ),
            ));
        }
    }
    if let (Some((_, bundle)), Some((_, manifest))) =
        (out.iter().find(|(i, _)| *i == BUNDLE), out.iter().find(|(i, _)| *i == MANIFEST))
    {
        return Err(FormatError::file(
            &manifest.shown,
            ErrorKind::Conflict,
            format!(
                "{} and {} are two drills, a bundle and a folder's manifest: open one drill at a time",
                bundle.shown, manifest.shown
            ),
        ));
    }
    Ok(out)
}

/// Whether `x` is the name `y` with `.gz` added: the same file given again, compressed.
fn compressed_copy(x: &str, y: &str) -> bool {
    x.len() == y.len() + 3 && x.starts_with(y) && x.get(y.len()..).is_some_and(|e| e.eq_ignore_ascii_case(".gz"))
}

fn read_all(files: Vec<(usize, InFile)>, asm: &mut Assembly) -> Result<(), FormatError> {
    for (i, f) in &files {
        if let Some(imp) = IMPORTERS.get(*i) {
            imp.read(f, asm)?;
        }
    }
    Ok(())
}

fn drop_name(files: &[(String, Vec<u8>)]) -> String {
    match files {
        [(one, _)] => one.clone(),
        _ => {
            // The folder all the files are in (`field-b/drill.json`, `field-b/gps/n01.gpx`);
            // files picked one by one out of a folder have none.
            let folder = |n: &str| unpack::clean_path(n).split_once('/').map(|(d, _)| d.to_string());
            let first = files.first().and_then(|(n, _)| folder(n));
            match first {
                Some(d) if files.iter().all(|(n, _)| folder(n).as_deref() == Some(d.as_str())) => d,
                _ => "drill".to_string(),
            }
        }
    }
}

/// Reads the full set of files of one drill (a folder's files, a zip, a bundle, or GPS and
/// CARMEN logs on their own).
pub fn load_files(files: Vec<(String, Vec<u8>)>, limits: &Limits) -> Result<Loaded, FormatError> {
    let mut loading = Loading::new(files, limits);
    loop {
        if let Some(loaded) = loading.step(usize::MAX)? {
            return Ok(loaded);
        }
    }
}

/// The reading of one drill's files a slice at a time, so that a viewer can draw between
/// slices: a bundle on its own (the large file a commander drops) is decoded in steps of
/// about `work` bytes ([`bundle::Decoding`]); any other set of files is read in one step.
/// [`load_files`] runs it to the end in one call: the two give the same drill, the same
/// warnings and the same errors.
#[derive(Debug)]
pub struct Loading {
    stage: LoadingStage,
}

#[derive(Debug)]
enum LoadingStage {
    Files { files: Vec<(String, Vec<u8>)>, limits: Limits },
    Bundle { decoding: Box<bundle::Decoding<Vec<u8>>>, name: String, warnings: Vec<String> },
    Done,
}

impl Loading {
    pub fn new(files: Vec<(String, Vec<u8>)>, limits: &Limits) -> Loading {
        Loading { stage: LoadingStage::Files { files, limits: *limits } }
    }

    /// The share of the work done, 0 to 1, where it is known (a bundle being decoded).
    pub fn progress(&self) -> Option<f32> {
        match &self.stage {
            LoadingStage::Bundle { decoding, .. } => Some(decoding.progress()),
            _ => None,
        }
    }

    /// Does a slice of the reading (see [`bundle::Decoding::step`] for `work`); the drill once
    /// it is read. After an error or the drill, there is nothing left to do.
    pub fn step(&mut self, work: usize) -> Result<Option<Loaded>, FormatError> {
        match std::mem::replace(&mut self.stage, LoadingStage::Done) {
            LoadingStage::Files { files, limits } => {
                if files.is_empty() {
                    return Err(FormatError::file(
                        "drop",
                        ErrorKind::Missing,
                        "no files: expected a drill folder, a .zip or a .rmap bundle",
                    ));
                }
                let name = drop_name(&files);
                let mut warnings = Vec::new();
                let unpacked = unpack::unpack(files, &limits, &mut warnings)?;
                let mut classified = classify(unpacked, &mut warnings)?;
                if let [(BUNDLE, _)] = classified.as_slice()
                    && let Some((_, f)) = classified.pop()
                {
                    let decoding = Box::new(bundle::Decoding::new(&f.shown, f.bytes)?);
                    self.stage = LoadingStage::Bundle { decoding, name, warnings };
                    return Ok(None);
                }
                read_files(name, classified, warnings).map(Some)
            }
            LoadingStage::Bundle { mut decoding, name, warnings } => match decoding.step(work)? {
                Some(drill) => {
                    let mut asm = Assembly::new(drill, NodeMode::Declared);
                    asm.has_manifest = true;
                    asm.warnings = warnings;
                    assembled(asm, name).map(Some)
                }
                None => {
                    self.stage = LoadingStage::Bundle { decoding, name, warnings };
                    Ok(None)
                }
            },
            LoadingStage::Done => Ok(None),
        }
    }
}

/// Reads classified files into a new drill.
fn read_files(name: String, classified: Vec<(usize, InFile)>, warnings: Vec<String>) -> Result<Loaded, FormatError> {
    let starts_drill = classified.iter().any(|(i, _)| *i == BUNDLE || *i == MANIFEST);
    if !starts_drill
        && let Some((i, f)) = classified.iter().find(|(i, _)| IMPORTERS.get(*i).is_some_and(|x| x.needs_nodes()))
    {
        let what = IMPORTERS.get(*i).map_or("this table", |x| x.what());
        return Err(FormatError::file(
            &f.shown,
            ErrorKind::Missing,
            format!("{what} needs drill.json beside it: the manifest declares the nodes and the frame"),
        ));
    }
    if classified.is_empty() {
        return Err(FormatError::file(&name, ErrorKind::Missing, "no drill data among the files"));
    }
    let mode = if starts_drill { NodeMode::Declared } else { NodeMode::Open };
    let mut asm = Assembly::new(Drill::default(), mode);
    asm.warnings = warnings;
    read_all(classified, &mut asm)?;
    assembled(asm, name)
}

/// The drill read, named after the files when it has no name of its own.
fn assembled(mut asm: Assembly, name: String) -> Result<Loaded, FormatError> {
    if asm.drill.config.name.is_empty() {
        // As drill.json's name: a folder's name may hold what acts on a terminal too.
        asm.drill.config.name = text::printable(&name);
    }
    asm.finish("drill")
}

/// The warnings about a whole drill (not about one of its files) that reading gives: those
/// [`add_files`] gives again, computed afresh, for the drill with the files added.
pub fn drill_warnings(d: &Drill) -> Vec<String> {
    let mut w = assembly::before_start_warnings(d);
    w.extend(assembly::long_gap_warning(d));
    w
}

/// Adds single files (a GPX for a node, a CARMEN log, a table) to the open drill. The result
/// is a new drill; `existing` is never changed, so an error leaves the open drill as it was.
pub fn add_files(existing: &Drill, files: Vec<(String, Vec<u8>)>, limits: &Limits) -> Result<Loaded, FormatError> {
    if files.is_empty() {
        return Err(FormatError::file("drop", ErrorKind::Missing, "no files to add"));
    }
    let mut warnings = Vec::new();
    let unpacked = unpack::unpack(files, limits, &mut warnings)?;
    let classified = classify(unpacked, &mut warnings)?;
    if let Some((_, f)) = classified.iter().find(|(i, _)| *i == BUNDLE || *i == MANIFEST) {
        return Err(FormatError::file(
            &f.shown,
            ErrorKind::Conflict,
            "this file starts a new drill: open it as a drill instead of adding it to the open one",
        ));
    }
    let mut asm = Assembly::new(existing.clone(), NodeMode::Adding);
    asm.warnings = warnings;
    read_all(classified, &mut asm)?;
    asm.finish("drill")
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> (String, Vec<u8>) {
        (name.to_string(), text.as_bytes().to_vec())
    }

    const MANIFEST_TEXT: &str = r#"{"format":"rescuemap-drill/1","nodes":[{"id":"n01","lrs":true},{"id":"n02"}]}"#;

    #[test]
    fn a_folder_with_a_leading_directory_loads() {
        let files = vec![
            file("mydrill/drill.json", MANIFEST_TEXT),
            file("mydrill/positions.csv", "t,node,x,y,indoor\n0,n01,1,2,0\n1,n02,,,1\n"),
            file("mydrill/beacons.csv", "t,sender,seq,receiver\n0.5,n01,0,\n0.5004,n01,0,n02\n"),
            file(
                "mydrill/scans.csv",
                "t,node,yaw_deg,pitch_deg,roll_deg,angle_min_deg,angle_step_deg,ranges\n0,n01,90,0,0,-90,90,1 2 3\n",
            ),
            file("mydrill/README.md", "notes"),
        ];
        let l = load_files(files, &Limits::default()).unwrap();
        assert_eq!(l.drill.config.name, "mydrill");
        assert_eq!(l.drill.fixes.len(), 2);
        assert_eq!(l.drill.fixes[1].xy, None);
        // 0.5004 s rounds to 500 ms.
        assert_eq!(l.drill.beacons[1].t_ms, 500);
        assert_eq!(l.drill.scans[0].ranges_m.to_vec(), vec![1.0, 2.0, 3.0]);
        assert_eq!(l.warnings, vec!["ignored mydrill/README.md: not drill data".to_string()]);
    }

    #[test]
    fn tables_without_a_manifest_are_refused() {
        let e = load_files(vec![file("positions.csv", "t,node,x,y,indoor\n")], &Limits::default()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Missing);
        assert!(e.to_string().starts_with("positions.csv: the positions table needs drill.json"), "{e}");
    }

    #[test]
    fn add_files_leaves_the_open_drill_alone_on_error() {
        let base = load_files(vec![file("drill.json", MANIFEST_TEXT)], &Limits::default()).unwrap().drill;
        let before = base.clone();
        let e = add_files(&base, vec![file("positions.csv", "t,node,x,y,indoor\n0,n09,1,2,0\n")], &Limits::default());
        assert_eq!(e.unwrap_err().kind, ErrorKind::UnknownNode);
        assert_eq!(base, before);
        let ok = add_files(&base, vec![file("positions.csv", "t,node,x,y,indoor\n0,n02,1,2,0\n")], &Limits::default())
            .unwrap();
        assert_eq!(ok.drill.fixes.len(), 1);
    }
}
