//! Files on their way into the viewer. Drops, the browser's file picker and typed paths all end
//! as one [`Delivery`] of in-memory `(name, bytes)` files on a channel that the viewer polls
//! each frame, because the browser reads files asynchronously. Each read takes a [`Ticket`] as
//! it begins, and the viewer gets the deliveries in the order of their tickets, the order the
//! files were dropped or picked, however long each took to read. The names and bytes then go to
//! [`crate::formats::load_files`] or [`crate::formats::add_files`], the same readers the
//! command line uses.

use egui::{DroppedFileHandle, HoveredFile};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

/// Files that arrived together (one drop, one pick), or why they could not be read.
#[derive(Debug)]
pub enum Delivery {
    Files(Vec<(String, Vec<u8>)>),
    Failed(String),
}

/// What a read tells the viewer: that it began (with what the progress bar says until it
/// ends), then its delivery.
#[derive(Debug)]
enum Message {
    Began(String),
    Done(Delivery),
}

/// Where reads begin: a handle for the code that reads files (a drop, the browser's file
/// picker), cloned freely.
#[derive(Clone, Debug)]
pub struct Reads {
    tx: Sender<(u64, Message)>,
    next: Arc<AtomicU64>,
}

impl Reads {
    /// Begins a read described by `what` ("2 files (95.0 MB)"): its delivery comes after those
    /// of every read begun before it.
    pub fn begin(&self, what: String) -> Ticket {
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        let _ = self.tx.send((n, Message::Began(what)));
        Ticket { n, tx: Some(self.tx.clone()) }
    }
}

/// One read's place in the order of deliveries. A ticket dropped without a delivery (a read
/// that stopped without an answer) delivers a failure, so no later read waits for it.
#[derive(Debug)]
pub struct Ticket {
    n: u64,
    tx: Option<Sender<(u64, Message)>>,
}

impl Ticket {
    pub fn deliver(mut self, delivery: Delivery) {
        self.send(delivery);
    }

    /// Sends the ticket's one delivery (a second is not sent: the ticket is spent).
    fn send(&mut self, delivery: Delivery) {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send((self.n, Message::Done(delivery)));
        }
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        // Dropped before it delivered: the read failed.
        if self.tx.is_some() {
            self.send(Delivery::Failed("the files could not be read to the end".into()));
        }
    }
}

#[derive(Debug)]
pub struct Intake {
    reads: Reads,
    rx: Receiver<(u64, Message)>,
    /// The ticket whose delivery comes next.
    next: u64,
    /// Deliveries that came before those of earlier tickets, held until theirs.
    held: BTreeMap<u64, Delivery>,
    /// What each read begun and not delivered yet is, for the progress bar.
    begun: BTreeMap<u64, String>,
}

impl Default for Intake {
    fn default() -> Self {
        let (tx, rx) = channel();
        let reads = Reads { tx, next: Arc::new(AtomicU64::new(0)) };
        Intake { reads, rx, next: 0, held: BTreeMap::new(), begun: BTreeMap::new() }
    }
}

/// The refusal of files of these (name, size) that together pass the limit, before a byte of
/// them is read: a browser would otherwise copy them all into the page's memory first.
pub fn refused_by_size<'a>(sizes: impl IntoIterator<Item = (&'a str, u64)>) -> Option<Delivery> {
    crate::formats::check_sizes(sizes, &crate::formats::Limits::default())
        .err()
        .map(|e| Delivery::Failed(format!("{e}: nothing was read")))
}

/// "1 file", "3 files", with their size when it is known.
pub fn files_text(n: usize, bytes: Option<u64>) -> String {
    let count = if n == 1 { "1 file".to_string() } else { format!("{n} files") };
    match bytes {
        Some(b) => format!("{count} ({})", crate::formats::size_text(b)),
        None => count,
    }
}

impl Intake {
    pub fn reads(&self) -> Reads {
        self.reads.clone()
    }

    /// Whether files are still being read.
    pub fn waiting(&self) -> bool {
        self.next < self.reads.next.load(Ordering::Relaxed)
    }

    /// What is being read, the read whose delivery comes next: "2 dropped files", "1 file
    /// (95.0 MB)".
    pub fn reading(&self) -> &str {
        self.begun.values().next().map_or("files", String::as_str)
    }

    /// Gives up on the read whose delivery comes next, so that the reads begun after it no
    /// longer wait for it (a browser read that never ends would hold every later drop and
    /// pick behind it). Its turn delivers a failure that names it; whatever it delivers later
    /// is dropped. False when no read is waiting, or when the next one has delivered.
    pub fn stop_current(&mut self) -> bool {
        self.drain();
        // A read that delivered meanwhile is not stopped: its files come in its turn.
        if !self.waiting() || self.held.contains_key(&self.next) {
            return false;
        }
        let what = self.begun.get(&self.next).map_or("the files", String::as_str);
        let stopped = Delivery::Failed(format!("Stopped reading {what}: nothing of it was opened"));
        self.held.insert(self.next, stopped);
        true
    }

    /// Every set of files (or failure) whose turn came since the last frame, in the order
    /// their reads began.
    pub fn poll(&mut self) -> Vec<Delivery> {
        self.drain();
        let mut got = Vec::new();
        while let Some(d) = self.held.remove(&self.next) {
            self.begun.remove(&self.next);
            self.next += 1;
            got.push(d);
        }
        got
    }

    /// Takes in what the reads said since the last call. A read given up on
    /// ([`Intake::stop_current`]) has had its turn: its late delivery is dropped.
    fn drain(&mut self) {
        for (n, m) in self.rx.try_iter() {
            match m {
                Message::Began(what) => {
                    self.begun.insert(n, what);
                }
                Message::Done(d) => {
                    if n >= self.next {
                        // A stopped read's failure already holds its place until its turn.
                        self.held.entry(n).or_insert(d);
                    }
                }
            }
        }
    }

    /// Reads the files of one drop (natively now, in the browser asynchronously).
    pub fn take_dropped(&mut self, ctx: &egui::Context, files: Vec<DroppedFileHandle>) {
        if files.is_empty() {
            return;
        }
        let ticket = self.reads.begin(format!("{} dropped", files_text(files.len(), None)));
        read_dropped(ctx, files, ticket);
    }

    /// Reads a file or a drill folder at a typed path (native only).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_path(&mut self, path: &str) {
        let path = std::path::Path::new(path.trim());
        let ticket = self.reads.begin(path.display().to_string());
        ticket.deliver(match crate::cli::load::read_path_files(path, &crate::formats::Limits::default()) {
            Ok(files) if files.is_empty() => Delivery::Failed(format!("{}: the folder is empty", path.display())),
            Ok(files) => Delivery::Files(files),
            Err(e) => Delivery::Failed(format!("{e:#}")),
        });
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn read_dropped(ctx: &egui::Context, files: Vec<DroppedFileHandle>, ticket: Ticket) {
    // Files together past the limit are refused by their size before any is read, as in the
    // browser (a folder's files are counted, and refused, as the folder is read).
    let names: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    let sizes = files.iter().zip(&names).map(|(f, n)| {
        let meta = std::fs::metadata(f.path()).ok().filter(|m| m.is_file());
        (n.as_str(), meta.map_or(0, |m| m.len()))
    });
    if let Some(refused) = refused_by_size(sizes) {
        ticket.deliver(refused);
        ctx.request_repaint();
        return;
    }
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    let mut failed = None;
    // What is read is counted too, over the whole drop: a folder's files, and a device or a
    // pipe, which tell no size beforehand.
    let limit = crate::formats::Limits::default().max_total_bytes;
    let mut used = 0u64;
    for f in &files {
        let room = crate::formats::Limits { max_total_bytes: limit.saturating_sub(used) };
        let path = f.path().to_path_buf();
        let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
        // A folder, or a file on disk (named by its file name); a drop without a path gives its bytes.
        let read = if path.exists() {
            crate::cli::load::read_path_files(&path, &room).map_err(|e| format!("{e:#}"))
        } else {
            f.bytes().map(|b| vec![(name.clone(), b)]).map_err(|e| format!("{name}: cannot read the file: {e}"))
        };
        match read {
            Ok(inner) => {
                used = used.saturating_add(inner.iter().map(|(_, b)| b.len() as u64).sum());
                out.extend(inner);
            }
            Err(e) => {
                failed = Some(e);
                break;
            }
        }
    }
    // Files given by their bytes (no path) are counted once they are in.
    if failed.is_none() {
        let sizes = out.iter().map(|(n, b)| (n.as_str(), b.len() as u64));
        failed = crate::formats::check_sizes(sizes, &crate::formats::Limits::default()).err().map(|e| e.to_string());
    }
    ticket.deliver(match failed {
        Some(e) => Delivery::Failed(e),
        None => Delivery::Files(out),
    });
    ctx.request_repaint();
}

#[cfg(target_arch = "wasm32")]
fn read_dropped(ctx: &egui::Context, files: Vec<DroppedFileHandle>, ticket: Ticket) {
    let ctx = ctx.clone();
    let names: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    let sizes = files.iter().zip(&names).map(|(f, n)| (n.as_str(), f.web_file().map_or(0, |w| w.size() as u64)));
    if let Some(refused) = refused_by_size(sizes) {
        ticket.deliver(refused);
        ctx.request_repaint();
        return;
    }
    wasm_bindgen_futures::spawn_local(async move {
        let mut out = Vec::new();
        let mut failed = None;
        for f in &files {
            let name = f
                .path()
                .file_name()
                .map_or_else(|| f.path().display().to_string(), |n| n.to_string_lossy().into_owned());
            match f.bytes_async().await {
                Ok(bytes) => out.push((name, bytes)),
                Err(e) => failed = Some(format!("{name}: the browser could not read the file: {e}")),
            }
        }
        ticket.deliver(match failed {
            Some(e) => Delivery::Failed(e),
            None => Delivery::Files(out),
        });
        ctx.request_repaint();
    });
}

/// What a drop would start, from what the browser or the window system tells about the files
/// being dragged (names natively, often only media types in a browser).
pub fn describe_hover(files: &[HoveredFile], drill_open: bool, add_to_open: bool) -> String {
    let names: Vec<String> = files
        .iter()
        .filter_map(|f| f.path.as_ref().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().to_lowercase()))
        .collect();
    let mimes: Vec<&str> = files.iter().map(|f| f.mime.as_str()).filter(|m| !m.is_empty()).collect();
    let n = files.len();
    let count = if n == 1 { "1 file".to_string() } else { format!("{n} files") };
    let has = |ext: &str| names.iter().any(|f| f.ends_with(ext));
    let kind = if has(".rmap") {
        "a .rmap bundle"
    } else if has(".zip") || mimes.iter().any(|m| m.contains("zip")) {
        "a zipped drill folder"
    } else if names.iter().any(|f| f == "drill.json") {
        "a drill folder"
    } else if !names.is_empty() && names.iter().all(|f| is_table(f)) {
        "drill tables"
    } else if has(".gpx") || has(".nmea") || mimes.iter().any(|m| m.contains("gpx")) {
        "GPS logs"
    } else if has(".clf") || has(".log") || has(".gz") {
        "CARMEN laser logs"
    } else if names.is_empty() {
        "drill files"
    } else {
        "files"
    };
    // Without names (a browser may tell only media types), what the setting says, unless the
    // type alone starts a drill.
    let adds = drill_open
        && if names.is_empty() {
            add_to_open && kind != "a zipped drill folder"
        } else {
            adds_to_open(&names, add_to_open)
        };
    let action = if adds { "add to the open drill" } else { "open as a new drill" };
    format!("Drop {count} ({kind}) to {action}")
}

/// Whether files dropped or picked while a drill is open are added to it rather than opened as
/// a new drill: when none of them starts a drill of its own, and either the setting says that
/// logs add to the open drill or they are all tables (`.csv`, `.csv.gz`).
pub fn adds_to_open(names: &[String], add_to_open: bool) -> bool {
    !starts_drill(names) && (add_to_open || names.iter().all(|n| is_table(n)))
}

/// A drill table by its name: `positions.csv`, `beacons.csv.gz`…
fn is_table(name: &str) -> bool {
    let n = name.to_lowercase();
    n.ends_with(".csv") || n.ends_with(".csv.gz")
}

/// Whether a set of files would start a drill of its own rather than add to the open one.
pub fn starts_drill(names: &[String]) -> bool {
    names.iter().any(|n| {
        let n = n.to_lowercase();
        n.ends_with(".rmap") || n.ends_with(".zip") || n.rsplit('/').next() == Some("drill.json")
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn hovered(name: &str) -> HoveredFile {
        HoveredFile { path: Some(name.into()), mime: String::new() }
    }

    fn names(d: &Delivery) -> Vec<&str> {
        match d {
            Delivery::Files(f) => f.iter().map(|(n, _)| n.as_str()).collect(),
            Delivery::Failed(e) => vec![e.as_str()],
        }
    }

    #[test]
    fn reads_are_delivered_in_the_order_they_began() {
        // A large bundle dropped first, then a small log picked while it is still being read:
        // the log comes second, however soon its bytes are in.
        let mut intake = Intake::default();
        let reads = intake.reads();
        let bundle = reads.begin(files_text(1, Some(95_000_000)));
        let log = reads.begin(files_text(1, Some(2_000)));
        assert!(intake.poll().is_empty());
        assert!(intake.waiting());
        assert_eq!(intake.reading(), "1 file (95.0 MB)");
        log.deliver(Delivery::Files(vec![("n01.gpx".into(), Vec::new())]));
        assert!(intake.poll().is_empty(), "the log waits for the bundle begun before it");
        assert!(intake.waiting());
        assert_eq!(intake.reading(), "1 file (95.0 MB)");
        bundle.deliver(Delivery::Files(vec![("heavy.rmap".into(), Vec::new())]));
        let got = intake.poll();
        assert_eq!(got.iter().map(names).collect::<Vec<_>>(), [vec!["heavy.rmap"], vec!["n01.gpx"]]);
        assert!(!intake.waiting());
        // A read that stops without a delivery fails in its turn instead of holding up the next.
        let lost = reads.begin("a".into());
        let next = reads.begin("b".into());
        next.deliver(Delivery::Failed("b: refused".into()));
        drop(lost);
        let got = intake.poll();
        assert_eq!(
            got.iter().map(names).collect::<Vec<_>>(),
            [vec!["the files could not be read to the end"], vec!["b: refused"]]
        );
        assert!(!intake.waiting());
    }

    #[test]
    fn a_read_given_up_on_lets_the_later_ones_through_and_its_late_files_are_dropped() {
        let mut intake = Intake::default();
        let reads = intake.reads();
        assert!(!intake.stop_current(), "nothing is being read");
        let stuck = reads.begin(files_text(1, Some(95_000_000)));
        let picked = reads.begin(files_text(1, Some(2_000)));
        picked.deliver(Delivery::Files(vec![("n01.gpx".into(), Vec::new())]));
        assert!(intake.poll().is_empty(), "the pick waits for the stuck read");
        assert!(intake.stop_current());
        let got = intake.poll();
        assert_eq!(
            got.iter().map(names).collect::<Vec<_>>(),
            [vec!["Stopped reading 1 file (95.0 MB): nothing of it was opened"], vec!["n01.gpx"]]
        );
        assert!(!intake.waiting());
        // The stuck read ends after all: its files are not opened behind the user's back.
        stuck.deliver(Delivery::Files(vec![("heavy.rmap".into(), Vec::new())]));
        assert!(intake.poll().is_empty());
        assert!(!intake.waiting());
        // Stopped before its late delivery was taken in: dropped all the same.
        let slow = reads.begin("2 dropped files".into());
        assert!(intake.stop_current());
        slow.deliver(Delivery::Files(vec![("late.rmap".into(), Vec::new())]));
        let got = intake.poll();
        assert_eq!(
            got.iter().map(names).collect::<Vec<_>>(),
            [vec!["Stopped reading 2 dropped files: nothing of it was opened"]]
        );
        // A read that delivered before the stop is not stopped.
        let done = reads.begin("1 file".into());
        done.deliver(Delivery::Files(vec![("a.gpx".into(), Vec::new())]));
        assert!(!intake.stop_current());
        assert_eq!(intake.poll().iter().map(names).collect::<Vec<_>>(), [vec!["a.gpx"]]);
    }

    #[test]
    fn the_hover_says_what_a_drop_starts() {
        assert_eq!(
            describe_hover(&[hovered("/x/field-b.rmap")], true, true),
            "Drop 1 file (a .rmap bundle) to open as a new drill"
        );
        assert_eq!(
            describe_hover(&[hovered("a.gpx"), hovered("b.gpx")], true, true),
            "Drop 2 files (GPS logs) to add to the open drill"
        );
        assert_eq!(
            describe_hover(&[hovered("drill.json"), hovered("positions.csv")], true, true),
            "Drop 2 files (a drill folder) to open as a new drill"
        );
        // Tables add to the open drill whatever the setting; other logs only when it is on.
        for add_to_open in [false, true] {
            assert_eq!(
                describe_hover(&[hovered("positions.csv"), hovered("beacons.csv.gz")], true, add_to_open),
                "Drop 2 files (drill tables) to add to the open drill"
            );
        }
        assert_eq!(describe_hover(&[hovered("a.gpx")], true, false), "Drop 1 file (GPS logs) to open as a new drill");
        assert_eq!(
            describe_hover(&[hovered("positions.csv")], false, true),
            "Drop 1 file (drill tables) to open as a new drill"
        );
        let web = HoveredFile { path: None, mime: "application/zip".into() };
        assert_eq!(describe_hover(&[web], false, false), "Drop 1 file (a zipped drill folder) to open as a new drill");
        assert!(starts_drill(&["d/drill.json".into()]));
        assert!(!starts_drill(&["n01.gpx".into()]));
    }
}
