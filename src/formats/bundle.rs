//! The compact bundle (`.rmap`): one drill — manifest, raw measurements and truth — in a single
//! file that loads fast in the browser.
//!
//! Layout: the 8 bytes `RMAPDRL\0`, the format version as a little-endian `u16`, then the
//! [`Drill`] encoded with postcard (variable-length integers, `f32`/`f64` as 4/8 little-endian
//! bytes, in the field order of `src/drill.rs`). Changing those types changes the encoding:
//! bump [`VERSION`] with them (a test reads a committed version-1 bundle to catch this).
//! Decoding allocates only as the input actually holds data (postcard does not trust length
//! prefixes for preallocation beyond the bytes left), and the decoded drill is checked before
//! use.

use std::cell::Cell;

use super::error::{At, ErrorKind, FormatError};
use crate::drill::Drill;

pub const MAGIC: &[u8; 8] = b"RMAPDRL\0";
/// The newest bundle format this build writes and reads.
pub const VERSION: u16 = 1;
const HEADER_LEN: usize = MAGIC.len() + 2;

/// The bundle of a drill.
pub fn write(d: &Drill) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    // postcard only fails for sequences of unknown length and for serializers that report
    // custom errors; the plain derived types of `Drill` have neither.
    #[allow(clippy::expect_used)]
    let body = postcard::to_allocvec(d).expect("a Drill always encodes");
    out.extend_from_slice(&body);
    out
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
        return Err(FormatError::file(name, ErrorKind::Empty, "the file is empty: expected a rescuemap bundle"));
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
    let pos = Cell::new(0usize);
    let mut de = postcard::Deserializer::from_flavor(Counting { data: body, pos: &pos });
    let decoded = serde::Deserialize::deserialize(&mut de);
    let at = At::Byte((HEADER_LEN + pos.get()) as u64);
    let drill: Drill = decoded.map_err(|e| match e {
        postcard::Error::DeserializeUnexpectedEnd => FormatError::new(
            name,
            at.clone(),
            ErrorKind::Truncated,
            "the file ends inside the drill data (truncated download or copy?)",
        ),
        e => FormatError::new(name, at.clone(), ErrorKind::Corrupt, format!("damaged drill data: {e}")),
    })?;
    let left = de.finalize().unwrap_or(0);
    if left > 0 {
        return Err(FormatError::new(
            name,
            at,
            ErrorKind::Corrupt,
            format!("{left} unexpected bytes after the drill data"),
        ));
    }
    super::assembly::validate_drill(name, &drill)?;
    let mut drill = drill;
    drill.sort();
    Ok(drill)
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
        assert_eq!(u16::from_le_bytes([b[8], b[9]]), 1);
        assert_eq!(read("d.rmap", &b).unwrap(), tiny());
    }

    #[test]
    fn newer_truncated_and_foreign_are_told_apart() {
        let mut b = write(&tiny());
        b[8] = 3;
        let e = read("d.rmap", &b).unwrap_err();
        assert_eq!(
            e.to_string(),
            "d.rmap byte 8: made by a newer rescuemap: bundle format 3, this build reads up to 1"
        );
        let b = write(&tiny());
        let e = read("d.rmap", &b[..b.len() - 3]).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Truncated);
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
