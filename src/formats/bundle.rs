//! The compact bundle (`.rmap`): one drill — manifest, raw measurements and truth — in a single
//! file that loads fast in the browser.
//!
//! Layout: the 8 bytes `RMAPDRL\0` and the format version as a little-endian `u16`, then:
//! - version 1: the [`Drill`] encoded with postcard (variable-length integers, `f32`/`f64` as
//!   4/8 little-endian bytes, in the field order of `src/drill.rs`);
//! - version 2 (written now): a zlib stream holding the drill encoded with postcard with every
//!   scan's ranges left out, followed by the ranges: per scan a count, then either `0` and the
//!   ranges in whole millimetres as zig-zag varint differences from the previous beam (when every
//!   range is an exact number of millimetres below 4 000 km, as a scanner reports them), or `1`
//!   and the raw `f32`s. Lossless either way; a 600 s drill of 1081-beam scans shrinks about
//!   fivefold.
//!
//! Changing the types of `src/drill.rs` changes the encoding: bump [`VERSION`] with them (a test
//! reads a committed version-1 bundle to catch this). Decoding allocates only as the input
//! actually holds data, inflation stops at [`MAX_INFLATED`], every list is refused at its length
//! prefix when it is longer than a drill may hold ([`super::capacity`]) or, for the truth's rings
//! and paths, shorter than one can be (so a byte of input never becomes tens of bytes of empty
//! items), and the decoded drill is checked before use.

use std::cell::{Cell, RefCell};
use std::io::Write;
use std::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, SeqAccess, Visitor};

use super::capacity;
use super::error::{At, ErrorKind, FormatError};
use crate::drill::{BeaconEvent, Drill, DrillConfig, NodeInfo, Polygon, PositionFix, Ranges, Scan, Truth};

pub const MAGIC: &[u8; 8] = b"RMAPDRL\0";
/// The newest bundle format this build writes and reads.
pub const VERSION: u16 = 2;
const HEADER_LEN: usize = MAGIC.len() + 2;
/// The largest drill a version-2 bundle may inflate to.
pub const MAX_INFLATED: u64 = 1 << 30;

/// The bundle of a drill (the newest version).
pub fn write(d: &Drill) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    let mut z = flate2::write::ZlibEncoder::new(out, flate2::Compression::new(6));
    // Writing into a Vec cannot fail, and postcard only fails for sequences of unknown length
    // and for serializers that report custom errors; the derived types of `Drill` have neither.
    #[allow(clippy::expect_used)]
    {
        let shell = Shell::of(d);
        let head = postcard::to_allocvec(&shell).expect("a Drill always encodes");
        z.write_all(&head).expect("writing to memory");
        let mut block = Vec::new();
        for scan in &d.scans {
            // The packed ranges are already in the bundle's encoding.
            block.extend_from_slice(scan.ranges_m.encoded());
            if block.len() > 1 << 20 {
                z.write_all(&block).expect("writing to memory");
                block.clear();
            }
        }
        z.write_all(&block).expect("writing to memory");
        z.finish().expect("writing to memory")
    }
}

/// A drill's fields in encoding order, with each scan's ranges left out: what is written.
#[derive(serde::Serialize)]
struct Shell<'a> {
    config: &'a DrillConfig,
    nodes: &'a [NodeInfo],
    fixes: &'a [PositionFix],
    beacons: &'a [BeaconEvent],
    scans: Vec<ScanShell>,
    truth: Option<&'a Truth>,
}

/// What is read: the same fields in the same encoding, every list bounded. `S` is a version-2
/// [`ScanShell`] or a version-1 [`Scan`] with its ranges in place.
#[derive(serde::Deserialize)]
struct Incoming<S> {
    config: DrillConfig,
    nodes: Bounded<NodeInfo, Nodes>,
    fixes: Bounded<PositionFix, Fixes>,
    beacons: Bounded<BeaconEvent, Beacons>,
    scans: Bounded<S, Scans>,
    truth: Option<IncomingTruth>,
}

/// [`Truth`] as read: rings of at least 3 points and paths of at least 2, as in `truth.geojson`.
#[derive(serde::Deserialize)]
struct IncomingTruth {
    obstacles: Vec<IncomingPolygon>,
    paths: Vec<Bounded<[f64; 2], Path>>,
}

#[derive(serde::Deserialize)]
struct IncomingPolygon {
    exterior: Bounded<[f64; 2], Ring>,
    holes: Vec<Bounded<[f64; 2], Ring>>,
}

impl IncomingTruth {
    fn into_truth(self) -> Truth {
        Truth {
            obstacles: self
                .obstacles
                .into_iter()
                .map(|p| Polygon { exterior: p.exterior.0, holes: p.holes.into_iter().map(|h| h.0).collect() })
                .collect(),
            paths: self.paths.into_iter().map(|p| p.0).collect(),
        }
    }
}

impl<S> Incoming<S> {
    /// The scans as read, and the drill of everything else (its scans still to come).
    fn split(self) -> (Vec<S>, Drill) {
        let drill = Drill {
            config: self.config,
            nodes: self.nodes.0,
            fixes: self.fixes.0,
            beacons: self.beacons.0,
            scans: Vec::new(),
            truth: self.truth.map(IncomingTruth::into_truth),
        };
        (self.scans.0, drill)
    }
}

/// How many items a list of a bundle may have.
trait Bound {
    const MIN: usize = 0;
    const MAX: usize = usize::MAX;
    /// The items, plural ("nodes").
    const WHAT: &'static str;
}

enum Nodes {}
impl Bound for Nodes {
    const MAX: usize = capacity::MAX_NODES;
    const WHAT: &'static str = "nodes";
}

enum Fixes {}
impl Bound for Fixes {
    const MAX: usize = capacity::MAX_FIXES;
    const WHAT: &'static str = "position fixes";
}

enum Beacons {}
impl Bound for Beacons {
    const MAX: usize = capacity::MAX_BEACON_EVENTS;
    const WHAT: &'static str = "beacon events";
}

enum Scans {}
impl Bound for Scans {
    const MAX: usize = capacity::MAX_SCANS;
    const WHAT: &'static str = "scans";
}

enum Ring {}
impl Bound for Ring {
    const MIN: usize = 3;
    const WHAT: &'static str = "points in a truth ring";
}

enum Path {}
impl Bound for Path {
    const MIN: usize = 2;
    const WHAT: &'static str = "points in a truth path";
}

thread_local! {
    /// Why the last bounded list was refused: postcard keeps only that the decoder reported an
    /// error of its own, so the reason travels here to the message.
    static REFUSED: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// A list of a bundle, refused by its length when it has fewer than `B::MIN` or more than
/// `B::MAX` items: at its prefix, before any item is allocated, when the input holds as many
/// bytes as it declares items (postcard does not pass a length on otherwise, and the list then
/// runs out of input or passes the bound as it is read).
struct Bounded<T, B>(Vec<T>, PhantomData<B>);

impl<'de, T: Deserialize<'de>, B: Bound> Deserialize<'de> for Bounded<T, B> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Items<T, B>(PhantomData<(T, B)>);
        impl<'de, T: Deserialize<'de>, B: Bound> Visitor<'de> for Items<T, B> {
            type Value = Bounded<T, B>;

            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "a list of {}", B::WHAT)
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let refuse = |n: usize| {
                    let why = if n > B::MAX {
                        capacity::too_many(B::WHAT, B::MAX)
                    } else {
                        format!("{n} {}, fewer than {}", B::WHAT, B::MIN)
                    };
                    REFUSED.with(|r| *r.borrow_mut() = Some(why.clone()));
                    <A::Error as serde::de::Error>::custom(why)
                };
                let declared = seq.size_hint();
                if let Some(n) = declared.filter(|n| !(B::MIN..=B::MAX).contains(n)) {
                    return Err(refuse(n));
                }
                // At most a mebibyte ahead of the items actually read.
                let ahead = (1 << 20) / std::mem::size_of::<T>().max(1);
                let mut items = Vec::with_capacity(declared.unwrap_or(0).min(ahead));
                while let Some(item) = seq.next_element()? {
                    if items.len() == B::MAX {
                        return Err(refuse(B::MAX + 1));
                    }
                    items.push(item);
                }
                if items.len() < B::MIN {
                    return Err(refuse(items.len()));
                }
                Ok(Bounded(items, PhantomData))
            }
        }
        deserializer.deserialize_seq(Items(PhantomData))
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct ScanShell {
    t_s: f64,
    node: crate::drill::NodeId,
    yaw_rad: f64,
    pitch_rad: f32,
    roll_rad: f32,
    angle_min_rad: f64,
    angle_step_rad: f64,
    xy: Option<[f64; 2]>,
}

impl<'a> Shell<'a> {
    fn of(d: &'a Drill) -> Shell<'a> {
        Shell {
            config: &d.config,
            nodes: &d.nodes,
            fixes: &d.fixes,
            beacons: &d.beacons,
            scans: d
                .scans
                .iter()
                .map(|s| ScanShell {
                    t_s: s.t_s,
                    node: s.node,
                    yaw_rad: s.yaw_rad,
                    pitch_rad: s.pitch_rad,
                    roll_rad: s.roll_rad,
                    angle_min_rad: s.angle_min_rad,
                    angle_step_rad: s.angle_step_rad,
                    xy: s.xy,
                })
                .collect(),
            truth: d.truth.as_ref(),
        }
    }
}

/// A postcard input that remembers how far decoding got, for the byte offset in errors.
struct Counting<'de> {
    data: &'de [u8],
    pos: &'de Cell<usize>,
}

impl<'de> postcard::de_flavors::Flavor<'de> for Counting<'de> {
    type Remainder = usize;
    type Source = &'de [u8];

    fn pop(&mut self) -> postcard::Result<u8> {
        let p = self.pos.get();
        let b = *self.data.get(p).ok_or(postcard::Error::DeserializeUnexpectedEnd)?;
        self.pos.set(p + 1);
        Ok(b)
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.data.len().saturating_sub(self.pos.get()))
    }

    fn try_take_n(&mut self, ct: usize) -> postcard::Result<&'de [u8]> {
        let p = self.pos.get();
        let end = p.checked_add(ct).ok_or(postcard::Error::DeserializeUnexpectedEnd)?;
        let s = self.data.get(p..end).ok_or(postcard::Error::DeserializeUnexpectedEnd)?;
        self.pos.set(end);
        Ok(s)
    }

    fn finalize(self) -> postcard::Result<usize> {
        Ok(self.data.len().saturating_sub(self.pos.get()))
    }
}

/// True when `bytes` start like a bundle.
pub fn is_bundle(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

/// Reads a bundle. `name` is only for messages.
pub fn read(name: &str, bytes: &[u8]) -> Result<Drill, FormatError> {
    let mut decoding = Decoding::new(name, bytes)?;
    loop {
        if let Some(drill) = decoding.step(usize::MAX)? {
            return Ok(drill);
        }
    }
}

/// How much of the compressed input one unit of [`Decoding::step`]'s work is: about a millisecond
/// of inflating natively.
pub const STEP_BYTES: usize = 1 << 18;

/// A bundle read a slice at a time, so that a viewer can draw between slices; [`read`] runs
/// one to its end in a single call, and the two give the same drill and the same errors. The
/// stages follow the layout: the header (checked by [`Decoding::new`]), the zlib stream
/// (inflated `work` compressed bytes a step), the drill's fields, each scan's ranges (`work`
/// inflated bytes a step), and last the checks of the whole drill.
pub struct Decoding<B: AsRef<[u8]>> {
    name: String,
    bytes: B,
    stage: Stage,
}

impl<B: AsRef<[u8]>> std::fmt::Debug for Decoding<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Decoding").field("name", &self.name).field("progress", &self.progress()).finish()
    }
}

enum Stage {
    /// Version 1: the drill encoded in place, decoded in one step.
    Plain,
    /// Version 2: the zlib stream and what it has inflated to so far.
    Inflating {
        z: flate2::Decompress,
        inflated: Vec<u8>,
    },
    /// Version 2: the scans whose ranges are still to be parsed, out of the shared buffer.
    Ranges {
        drill: Drill,
        shells: std::iter::Enumerate<std::vec::IntoIter<ScanShell>>,
        ranges: RangesAt,
    },
    /// The drill is decoded; the last step checks it.
    Check(Drill),
    Done,
}

/// The inflated ranges of every scan (the inflated data after the drill's fields), where
/// parsing has got to in them, and where they began in the inflated data (for messages).
struct RangesAt {
    data: std::sync::Arc<Vec<u8>>,
    pos: usize,
    start: usize,
}

impl<B: AsRef<[u8]>> Decoding<B> {
    /// Checks the header; the work is left to [`Decoding::step`].
    pub fn new(name: &str, bytes: B) -> Result<Decoding<B>, FormatError> {
        let b = bytes.as_ref();
        if b.is_empty() {
            return Err(FormatError::empty(name, "a rescuemap bundle"));
        }
        if !b.starts_with(MAGIC.get(..b.len().min(MAGIC.len())).unwrap_or(MAGIC)) {
            return Err(FormatError::new(
                name,
                At::Byte(0),
                ErrorKind::Corrupt,
                "not a rescuemap bundle: expected it to start with RMAPDRL",
            ));
        }
        let Some(version) = b.get(MAGIC.len()..HEADER_LEN) else {
            return Err(FormatError::new(
                name,
                At::Byte(b.len() as u64),
                ErrorKind::Truncated,
                format!("the file ends inside the {HEADER_LEN}-byte header (truncated?)"),
            ));
        };
        let version = u16::from_le_bytes([version.first().copied().unwrap_or(0), version.get(1).copied().unwrap_or(0)]);
        if version > VERSION {
            return Err(FormatError::new(
                name,
                At::Byte(MAGIC.len() as u64),
                ErrorKind::NewerVersion,
                format!("made by a newer rescuemap: bundle format {version}, this build reads up to {VERSION}"),
            ));
        }
        if version == 0 {
            return Err(FormatError::new(
                name,
                At::Byte(MAGIC.len() as u64),
                ErrorKind::Corrupt,
                "bundle format 0 does not exist",
            ));
        }
        let stage = if version == 1 {
            Stage::Plain
        } else {
            Stage::Inflating { z: flate2::Decompress::new(true), inflated: Vec::new() }
        };
        Ok(Decoding { name: name.to_string(), bytes, stage })
    }

    /// The share of the work done, 0 to 1 (inflating is most of it).
    pub fn progress(&self) -> f32 {
        let body = self.bytes.as_ref().len().saturating_sub(HEADER_LEN).max(1) as f64;
        let done = match &self.stage {
            Stage::Plain => 0.0,
            Stage::Inflating { z, .. } => 0.8 * (z.total_in() as f64 / body).min(1.0),
            Stage::Ranges { ranges, .. } => 0.8 + 0.15 * (ranges.pos as f64 / ranges.data.len().max(1) as f64).min(1.0),
            Stage::Check(_) => 0.95,
            Stage::Done => 1.0,
        };
        done as f32
    }

    /// Does about `work` bytes of the work ([`STEP_BYTES`] is a millisecond or so); the drill
    /// once it is read and checked. After an error or the drill, there is nothing left to do.
    pub fn step(&mut self, work: usize) -> Result<Option<Drill>, FormatError> {
        let name = self.name.as_str();
        let body = self.bytes.as_ref().get(HEADER_LEN..).unwrap_or_default();
        let work = work.max(1);
        match std::mem::replace(&mut self.stage, Stage::Done) {
            Stage::Plain => self.stage = Stage::Check(decode_v1(name, body)?),
            Stage::Inflating { mut z, mut inflated } => {
                if inflate(name, body, &mut z, &mut inflated, work)? {
                    self.stage = decode_v2(name, inflated)?;
                } else {
                    self.stage = Stage::Inflating { z, inflated };
                }
            }
            Stage::Ranges { mut drill, mut shells, mut ranges } => {
                let until = ranges.pos.saturating_add(work);
                for (i, s) in shells.by_ref() {
                    drill.scans.push(scan_with_ranges(name, i, s, &mut ranges)?);
                    if ranges.pos >= until {
                        break;
                    }
                }
                if shells.len() > 0 {
                    self.stage = Stage::Ranges { drill, shells, ranges };
                } else if ranges.pos != ranges.data.len() {
                    return Err(FormatError::new(
                        name,
                        data_at(true, ranges.start + ranges.pos),
                        ErrorKind::Corrupt,
                        format!("{} unexpected bytes after the drill data", ranges.data.len() - ranges.pos),
                    ));
                } else {
                    self.stage = Stage::Check(drill);
                }
            }
            Stage::Check(mut drill) => {
                super::assembly::validate_drill(name, &drill)?;
                // As drill.json's name is read.
                drill.config.name = super::text::printable(&drill.config.name);
                drill.sort();
                return Ok(Some(drill));
            }
            Stage::Done => {}
        }
        Ok(None)
    }
}

/// Inflates about `work` more bytes of `body` into `inflated`; true once the stream has ended.
/// Errors name where the decoder stopped reading: for a file cut short, its end; for damaged
/// data, the block in which the damage was found.
fn inflate(
    name: &str,
    body: &[u8],
    z: &mut flate2::Decompress,
    inflated: &mut Vec<u8>,
    work: usize,
) -> Result<bool, FormatError> {
    let damaged = |z: &flate2::Decompress, kind: ErrorKind, why: &str| {
        FormatError::new(
            name,
            At::Byte(HEADER_LEN as u64 + z.total_in()),
            kind,
            format!("the compressed drill data (from byte {HEADER_LEN}) is damaged or cut short: {why}"),
        )
    };
    let end = (z.total_in() as usize).saturating_add(work).min(body.len());
    // Output goes straight into `inflated`, a window at a time: only the window is zeroed
    // before the decoder writes it, not all of the capacity that doubling leaves spare.
    const WINDOW: usize = 1 << 20;
    loop {
        let at = z.total_in() as usize;
        let input = body.get(at..end).unwrap_or_default();
        let len = inflated.len();
        // About what this input inflates to, and never more than one byte past what a bundle
        // may inflate to.
        let window =
            input.len().saturating_mul(8).clamp(4096, WINDOW).min((MAX_INFLATED as usize + 1).saturating_sub(len));
        inflated.resize(len + window, 0);
        let out_before = z.total_out();
        let status = z.decompress(input, inflated.get_mut(len..).unwrap_or_default(), flate2::FlushDecompress::None);
        let written = (z.total_out() - out_before) as usize;
        inflated.truncate(len + written);
        let status = status.map_err(|_| damaged(z, ErrorKind::Corrupt, "corrupt deflate stream"))?;
        if inflated.len() as u64 > MAX_INFLATED {
            return Err(FormatError::new(
                name,
                At::Byte(HEADER_LEN as u64),
                ErrorKind::TooLarge,
                format!("the drill inflates to more than {} bytes, more than this viewer holds", MAX_INFLATED),
            ));
        }
        let full = written == window;
        match status {
            flate2::Status::StreamEnd => return Ok(true),
            // All of this step's input is taken in and the window had room left: the step is
            // over, or, at the end of the file, the stream is cut short.
            _ if z.total_in() as usize >= end && !full => {
                if end < body.len() {
                    return Ok(false);
                }
                return Err(damaged(z, ErrorKind::Truncated, "incomplete deflate stream"));
            }
            // No progress with input left and room for output.
            flate2::Status::BufError if z.total_in() as usize == at && written == 0 => {
                return Err(damaged(z, ErrorKind::Corrupt, "corrupt deflate stream"));
            }
            _ => {}
        }
    }
}

/// One version-2 scan, its ranges parsed from where the last one's ended.
fn scan_with_ranges(name: &str, i: usize, s: ScanShell, ranges: &mut RangesAt) -> Result<Scan, FormatError> {
    let ranges_m = Ranges::parse(&ranges.data, &mut ranges.pos).ok_or_else(|| {
        FormatError::new(
            name,
            At::Item(format!("scan {i}")),
            ErrorKind::Corrupt,
            format!(
                "the ranges of scan {i} are damaged (at byte {} of the decompressed data)",
                ranges.start + ranges.pos
            ),
        )
    })?;
    Ok(Scan {
        t_s: s.t_s,
        node: s.node,
        yaw_rad: s.yaw_rad,
        pitch_rad: s.pitch_rad,
        roll_rad: s.roll_rad,
        angle_min_rad: s.angle_min_rad,
        angle_step_rad: s.angle_step_rad,
        ranges_m,
        xy: s.xy,
    })
}

/// Where a position in a bundle's drill data lies: a byte of the file (version 1), or of the
/// data decompressed from it (version 2), past the end of the file as often as not.
fn data_at(inflated: bool, pos: usize) -> At {
    if inflated {
        At::Item(format!("byte {pos} of the decompressed data"))
    } else {
        At::Byte((HEADER_LEN + pos) as u64)
    }
}

/// Decodes postcard data, naming the byte where it went wrong.
fn decode_postcard<T: serde::de::DeserializeOwned>(
    name: &str,
    body: &[u8],
    inflated: bool,
    what: &str,
) -> Result<(T, usize), FormatError> {
    let pos = Cell::new(0usize);
    let mut de = postcard::Deserializer::from_flavor(Counting { data: body, pos: &pos });
    REFUSED.with(|r| r.borrow_mut().take());
    let decoded = T::deserialize(&mut de);
    let at = data_at(inflated, pos.get());
    let value = decoded.map_err(|e| match (e, REFUSED.with(|r| r.borrow_mut().take())) {
        // Decompressed data that end early came from a complete compressed stream: damage, not
        // a cut file (a cut file ends the stream first).
        (postcard::Error::DeserializeUnexpectedEnd, _) if inflated => {
            FormatError::new(name, at.clone(), ErrorKind::Corrupt, format!("the {what} end early (a damaged bundle)"))
        }
        (postcard::Error::DeserializeUnexpectedEnd, _) => FormatError::new(
            name,
            at.clone(),
            ErrorKind::Truncated,
            format!("the file ends inside the {what} (truncated download or copy?)"),
        ),
        (postcard::Error::SerdeDeCustom, Some(why)) => {
            FormatError::new(name, at.clone(), ErrorKind::Corrupt, format!("the {what} hold {why}"))
        }
        (e, _) => FormatError::new(name, at.clone(), ErrorKind::Corrupt, format!("damaged {what}: {e}")),
    })?;
    Ok((value, pos.get()))
}

fn decode_v1(name: &str, body: &[u8]) -> Result<Drill, FormatError> {
    let (incoming, used): (Incoming<Scan>, usize) = decode_postcard(name, body, false, "drill data")?;
    let (scans, mut drill) = incoming.split();
    drill.scans = scans;
    let left = body.len() - used.min(body.len());
    if left > 0 {
        return Err(FormatError::new(
            name,
            data_at(false, used),
            ErrorKind::Corrupt,
            format!("{left} unexpected bytes after the drill data"),
        ));
    }
    Ok(drill)
}

/// The drill's fields out of the inflated data; the scans' ranges are what follows them.
fn decode_v2(name: &str, mut inflated: Vec<u8>) -> Result<Stage, FormatError> {
    let (incoming, used): (Incoming<ScanShell>, usize) = decode_postcard(name, &inflated, true, "drill data")?;
    // The scans' ranges stay in the inflated buffer, which they share (without the part the
    // drill's other fields were decoded from).
    inflated.drain(..used.min(inflated.len()));
    inflated.shrink_to_fit();
    let (shells, mut drill) = incoming.split();
    drill.scans.reserve_exact(shells.len());
    let ranges = RangesAt { data: std::sync::Arc::new(inflated), pos: 0, start: used };
    Ok(Stage::Ranges { drill, shells: shells.into_iter().enumerate(), ranges })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::drill::{NodeInfo, PositionFix};

    fn tiny() -> Drill {
        Drill {
            nodes: vec![NodeInfo { name: "n01".into(), lrs: false }],
            fixes: vec![PositionFix { t_s: 0.5, node: 0, xy: Some([1.0, 2.0]), indoor: false }],
            ..Drill::default()
        }
    }

    #[test]
    fn round_trip_and_header() {
        let b = write(&tiny());
        assert_eq!(&b[..8], MAGIC);
        assert_eq!(u16::from_le_bytes([b[8], b[9]]), 2);
        assert_eq!(read("d.rmap", &b).unwrap(), tiny());
    }

    #[test]
    fn ranges_round_trip_exactly_in_both_encodings() {
        let mut d = tiny();
        let scan = |ranges: Vec<f32>| crate::drill::Scan {
            t_s: 0.5,
            node: 0,
            yaw_rad: 0.1,
            pitch_rad: 0.0,
            roll_rad: 0.0,
            angle_min_rad: -1.0,
            angle_step_rad: 0.01,
            ranges_m: ranges.into(),
            xy: None,
        };
        // Whole millimetres (as a scanner reports), then arbitrary floats, then an empty scan.
        d.scans.push(scan(vec![4.321, 4.322, 0.0, 29.999, 0.001]));
        d.scans.push(scan(vec![1.0 / 3.0, f32::MAX, -0.0, f32::MIN_POSITIVE]));
        d.scans.push(scan(vec![]));
        let b = write(&d);
        let back = read("d.rmap", &b).unwrap();
        for (a, b) in d.scans.iter().zip(&back.scans) {
            let bits = |s: &crate::drill::Scan| s.ranges_m.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(a), bits(b));
        }
        // A scan in millimetres takes about a byte a beam before compression.
        let mut block = Vec::new();
        crate::drill::ranges::encode(&[4.321, 4.322, 4.320], &mut block);
        assert_eq!(block, vec![3, 0, 0xc2, 0x43, 2, 3]); // 4321 mm, +1, −2
    }

    #[test]
    fn newer_truncated_and_foreign_are_told_apart() {
        let mut b = write(&tiny());
        b[8] = 3;
        let e = read("d.rmap", &b).unwrap_err();
        assert_eq!(
            e.to_string(),
            "d.rmap byte 8: made by a newer rescuemap: bundle format 3, this build reads up to 2"
        );
        let b = write(&tiny());
        let e = read("d.rmap", &b[..b.len() - 3]).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
        // The place named is where the data ran out, the end of what is there.
        assert_eq!(e.at, At::Byte(b.len() as u64 - 3));
        assert_eq!(read("d.rmap", b"PK\x03\x04").unwrap_err().kind, ErrorKind::Corrupt);
        assert_eq!(read("d.rmap", b"RMAP").unwrap_err().kind, ErrorKind::Truncated);
    }

    /// A bundle of `version` whose drill data are `parts` one after the other (compressed for
    /// version 2): the manifest values first, then the lists as they are encoded.
    fn bundle_of(version: u16, parts: &[&[u8]]) -> Vec<u8> {
        let data = parts.concat();
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&version.to_le_bytes());
        if version == 1 {
            out.extend_from_slice(&data);
            return out;
        }
        let mut z = flate2::write::ZlibEncoder::new(out, flate2::Compression::new(6));
        z.write_all(&data).unwrap();
        z.finish().unwrap()
    }

    fn varint(n: usize) -> Vec<u8> {
        postcard::to_allocvec(&(n as u64)).unwrap()
    }

    #[test]
    fn lists_longer_or_shorter_than_a_drill_holds_are_refused_at_their_length() {
        let config = postcard::to_allocvec(&DrillConfig::default()).unwrap();
        let node = postcard::to_allocvec(&NodeInfo { name: "n01".into(), lrs: false }).unwrap();
        let (none, one) = (varint(0), varint(1));
        let point = postcard::to_allocvec(&[1.0f64, 2.0]).unwrap();
        for version in [1, 2] {
            // (the encoded lists after the manifest values, where decoding must stop, the reason)
            let too_many = |n: usize| varint(n + 1);
            let (nodes, fixes) = (too_many(capacity::MAX_NODES), too_many(capacity::MAX_FIXES));
            let (beacons, scans) = (too_many(capacity::MAX_BEACON_EVENTS), too_many(capacity::MAX_SCANS));
            // One node, no measurements, and a truth that begins with `t`.
            let before_truth = [&one[..], &node, &none, &none, &none, &[1]].concat();
            let truth = |t: &[&[u8]]| [&before_truth[..], &t.concat()].concat();
            let cases: Vec<(Vec<u8>, usize, &str)> = vec![
                (nodes.clone(), nodes.len(), "more than 65536 nodes, more than a drill in this viewer holds"),
                ([&one[..], &node, &fixes].concat(), 1 + node.len() + fixes.len(), "more than 10000000 position fixes"),
                ([&none[..], &none, &beacons].concat(), 2 + beacons.len(), "more than 20000000 beacon events"),
                ([&none[..], &none, &none, &scans].concat(), 3 + scans.len(), "more than 4000000 scans"),
                // No obstacles, one path of one point; one obstacle whose outline has two.
                (truth(&[&none, &one, &one, &point]), before_truth.len() + 3, "1 points in a truth path, fewer than 2"),
                (
                    truth(&[&one, &varint(2), &point, &point]),
                    before_truth.len() + 2,
                    "2 points in a truth ring, fewer than 3",
                ),
            ];
            // Postcard passes a list's length on only when as many bytes follow: the padding
            // makes every length one the decoder could believe.
            let padding = vec![0; capacity::MAX_BEACON_EVENTS + 2];
            for (lists, stop, why) in cases {
                let e = read("d.rmap", &bundle_of(version, &[&config, &lists, &padding])).unwrap_err();
                // Version 2's positions are in the decompressed data, and said so.
                let at = match version {
                    1 => At::Byte((HEADER_LEN + config.len() + stop) as u64),
                    _ => At::Item(format!("byte {} of the decompressed data", config.len() + stop)),
                };
                assert_eq!((e.kind, &e.at), (ErrorKind::Corrupt, &at), "version {version}: {e}");
                assert!(e.to_string().contains(&format!("the drill data hold {why}")), "{e}");
            }
            // Data that end inside the node list: cut short in version 1 (the file ends), damage
            // in version 2 (its compressed stream was whole).
            let e = read("d.rmap", &bundle_of(version, &[&config, &one])).unwrap_err();
            let (kind, why) = match version {
                1 => (ErrorKind::Truncated, "the file ends inside the drill data"),
                _ => (ErrorKind::Corrupt, "the drill data end early (a damaged bundle)"),
            };
            assert_eq!(e.kind, kind, "{e}");
            assert!(e.to_string().contains(why), "{e}");
            // A path of two points is a truth.
            let d = read("d.rmap", &bundle_of(version, &[&config, &truth(&[&none, &one, &varint(2), &point, &point])]));
            assert_eq!(d.unwrap().truth.unwrap().paths, vec![vec![[1.0, 2.0], [1.0, 2.0]]]);
        }
    }

    /// A drill of a few hundred scans, so that reading it in slices takes many steps.
    fn scanned() -> Drill {
        let mut d = tiny();
        d.nodes[0].lrs = true;
        let mut rng = crate::rng::Rng::new(3);
        for k in 0..300 {
            let ranges: Vec<f32> = (0..400).map(|_| (rng.range(0.1, 30.0) * 1000.0).round() as f32 / 1000.0).collect();
            d.scans.push(crate::drill::Scan {
                t_s: k as f64 * 0.1,
                node: 0,
                yaw_rad: rng.range(-3.0, 3.0),
                pitch_rad: 0.0,
                roll_rad: 0.0,
                angle_min_rad: -2.3,
                angle_step_rad: 0.01,
                ranges_m: ranges.into(),
                xy: None,
            });
        }
        d
    }

    /// Reads `bytes` in steps of `work`, checking that progress only grows; the result and the
    /// number of steps taken.
    fn in_steps(bytes: &[u8], work: usize) -> (Result<Drill, FormatError>, usize) {
        let mut decoding = match Decoding::new("d.rmap", bytes) {
            Ok(d) => d,
            Err(e) => return (Err(e), 0),
        };
        let mut last = decoding.progress();
        for steps in 1.. {
            match decoding.step(work) {
                Ok(Some(d)) => return (Ok(d), steps),
                Err(e) => return (Err(e), steps),
                Ok(None) => {}
            }
            let p = decoding.progress();
            assert!((last..=1.0).contains(&p), "progress {last} then {p}");
            last = p;
        }
        unreachable!()
    }

    #[test]
    fn a_bundle_read_in_slices_is_the_bundle_read_at_once() {
        let d = scanned();
        let b = write(&d);
        assert_eq!(read("d.rmap", &b).unwrap(), d);
        for work in [3, 1000, STEP_BYTES, usize::MAX] {
            let (r, steps) = in_steps(&b, work);
            assert_eq!(r.unwrap(), d, "steps of {work}");
            assert!(steps > b.len().div_ceil(work).min(50), "{steps} steps of {work} bytes for {} bytes", b.len());
        }
        // Damage is found, and named, in the same place whatever the steps.
        let mut flipped = b.clone();
        flipped[b.len() / 2] ^= 0x55;
        for bad in [&b[..b.len() / 3], &b[..b.len() - 1], &flipped[..]] {
            let at_once = read("d.rmap", bad).unwrap_err();
            for work in [1, 13, 4096] {
                assert_eq!(in_steps(bad, work).0.unwrap_err(), at_once, "steps of {work}");
            }
        }
        // Version 1 is read in one step.
        let v1 = bundle_of(1, &[&postcard::to_allocvec(&d).unwrap()]);
        assert_eq!(in_steps(&v1, 1), (Ok(d), 2));
    }

    #[test]
    fn a_node_id_out_of_range_is_refused() {
        let mut d = tiny();
        d.fixes[0].node = 7;
        assert_eq!(read("d.rmap", &write(&d)).unwrap_err().kind, ErrorKind::Corrupt);
    }
}
