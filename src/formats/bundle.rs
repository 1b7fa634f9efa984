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
//! actually holds data (postcard does not trust length prefixes for preallocation beyond the
//! bytes left), inflation stops at [`MAX_INFLATED`], and the decoded drill is checked before
//! use.

use std::cell::Cell;
use std::io::{Read, Write};

use super::error::{At, ErrorKind, FormatError};
use crate::drill::{Drill, Ranges};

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

/// A drill's fields in encoding order, with each scan's ranges left out.
#[derive(serde::Serialize, serde::Deserialize)]
struct Shell<'a> {
    config: std::borrow::Cow<'a, crate::drill::DrillConfig>,
    nodes: std::borrow::Cow<'a, [crate::drill::NodeInfo]>,
    fixes: std::borrow::Cow<'a, [crate::drill::PositionFix]>,
    beacons: std::borrow::Cow<'a, [crate::drill::BeaconEvent]>,
    scans: Vec<ScanShell>,
    truth: Option<std::borrow::Cow<'a, crate::drill::Truth>>,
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
        use std::borrow::Cow::Borrowed;
        Shell {
            config: Borrowed(&d.config),
            nodes: Borrowed(&d.nodes),
            fixes: Borrowed(&d.fixes),
            beacons: Borrowed(&d.beacons),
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
            truth: d.truth.as_ref().map(Borrowed),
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
    if bytes.is_empty() {
        return Err(FormatError::empty(name, "a rescuemap bundle"));
    }
    if !bytes.starts_with(MAGIC.get(..bytes.len().min(MAGIC.len())).unwrap_or(MAGIC)) {
        return Err(FormatError::new(
            name,
            At::Byte(0),
            ErrorKind::Corrupt,
            "not a rescuemap bundle: expected it to start with RMAPDRL",
        ));
    }
    let Some(version) = bytes.get(MAGIC.len()..HEADER_LEN) else {
        return Err(FormatError::new(
            name,
            At::Byte(bytes.len() as u64),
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
    let body = bytes.get(HEADER_LEN..).unwrap_or_default();
    let drill = if version == 1 { decode_v1(name, body)? } else { decode_v2(name, body)? };
    super::assembly::validate_drill(name, &drill)?;
    let mut drill = drill;
    drill.sort();
    Ok(drill)
}

/// Decodes postcard data, naming the byte where it went wrong.
fn decode_postcard<T: serde::de::DeserializeOwned>(
    name: &str,
    body: &[u8],
    offset: usize,
    what: &str,
) -> Result<(T, usize), FormatError> {
    let pos = Cell::new(0usize);
    let mut de = postcard::Deserializer::from_flavor(Counting { data: body, pos: &pos });
    let decoded = T::deserialize(&mut de);
    let at = At::Byte((offset + pos.get()) as u64);
    let value = decoded.map_err(|e| match e {
        postcard::Error::DeserializeUnexpectedEnd => FormatError::new(
            name,
            at.clone(),
            ErrorKind::Truncated,
            format!("the file ends inside the {what} (truncated download or copy?)"),
        ),
        e => FormatError::new(name, at.clone(), ErrorKind::Corrupt, format!("damaged {what}: {e}")),
    })?;
    Ok((value, pos.get()))
}

fn decode_v1(name: &str, body: &[u8]) -> Result<Drill, FormatError> {
    let (drill, used): (Drill, usize) = decode_postcard(name, body, HEADER_LEN, "drill data")?;
    let left = body.len() - used.min(body.len());
    if left > 0 {
        return Err(FormatError::new(
            name,
            At::Byte((HEADER_LEN + used) as u64),
            ErrorKind::Corrupt,
            format!("{left} unexpected bytes after the drill data"),
        ));
    }
    Ok(drill)
}

fn decode_v2(name: &str, body: &[u8]) -> Result<Drill, FormatError> {
    let mut inflated = Vec::new();
    let mut z = flate2::read::ZlibDecoder::new(body).take(MAX_INFLATED + 1);
    if let Err(e) = z.read_to_end(&mut inflated) {
        let kind =
            if e.kind() == std::io::ErrorKind::UnexpectedEof { ErrorKind::Truncated } else { ErrorKind::Corrupt };
        // Where the decoder stopped reading: for a file cut short, its end; for damaged data,
        // the block in which the damage was found.
        let stopped = HEADER_LEN as u64 + z.get_ref().total_in();
        return Err(FormatError::new(
            name,
            At::Byte(stopped),
            kind,
            format!("the compressed drill data (from byte {HEADER_LEN}) is damaged or cut short: {e}"),
        ));
    }
    if inflated.len() as u64 > MAX_INFLATED {
        return Err(FormatError::new(
            name,
            At::Byte(HEADER_LEN as u64),
            ErrorKind::TooLarge,
            format!("the drill inflates to more than {} bytes, more than this viewer holds", MAX_INFLATED),
        ));
    }
    let (shell, used): (Shell<'static>, usize) = decode_postcard(name, &inflated, 0, "drill data")?;
    // The scans' ranges stay in the inflated buffer, which they share (without the part the
    // drill's other fields were decoded from).
    inflated.drain(..used.min(inflated.len()));
    inflated.shrink_to_fit();
    let inflated = std::sync::Arc::new(inflated);
    let mut pos = 0;
    let mut scans = Vec::with_capacity(shell.scans.len().min(inflated.len()));
    for (i, s) in shell.scans.into_iter().enumerate() {
        let ranges_m = Ranges::parse(&inflated, &mut pos).ok_or_else(|| {
            FormatError::new(
                name,
                At::Item(format!("scan {i}")),
                ErrorKind::Corrupt,
                format!("the ranges of scan {i} are damaged (inflated byte {})", used + pos),
            )
        })?;
        scans.push(crate::drill::Scan {
            t_s: s.t_s,
            node: s.node,
            yaw_rad: s.yaw_rad,
            pitch_rad: s.pitch_rad,
            roll_rad: s.roll_rad,
            angle_min_rad: s.angle_min_rad,
            angle_step_rad: s.angle_step_rad,
            ranges_m,
            xy: s.xy,
        });
    }
    if pos != inflated.len() {
        return Err(FormatError::new(
            name,
            At::Byte(HEADER_LEN as u64),
            ErrorKind::Corrupt,
            format!("{} unexpected bytes after the drill data", inflated.len() - pos),
        ));
    }
    Ok(Drill {
        config: shell.config.into_owned(),
        nodes: shell.nodes.into_owned(),
        fixes: shell.fixes.into_owned(),
        beacons: shell.beacons.into_owned(),
        scans,
        truth: shell.truth.map(|t| t.into_owned()),
    })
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

    #[test]
    fn a_node_id_out_of_range_is_refused() {
        let mut d = tiny();
        d.fixes[0].node = 7;
        assert_eq!(read("d.rmap", &write(&d)).unwrap_err().kind, ErrorKind::Corrupt);
    }
}
