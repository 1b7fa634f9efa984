//! The ranges of one scan, packed.
//!
//! An hour of a 40 Hz scanner is half a billion beams: as `f32`s that is 2 GB, more than a
//! tablet's browser tab holds. A scanner reports whole millimetres and neighbouring beams mostly
//! see the same surface, so the ranges are kept as the `.rmap` bundle stores them (before its
//! zlib): a varint count, then either the byte `0` and each range in millimetres as a zig-zag
//! varint of its difference from the previous beam, or the byte `1` and the raw little-endian
//! `f32`s when some range is not a whole number of millimetres. Both are lossless, the values
//! read back are the `f32`s put in, bit for bit, and simulated 1081-beam scans take about
//! 1.1 bytes a beam instead of four.
//!
//! Ranges decoded from a bundle share the bundle's inflated buffer instead of copying out of it.

use crate::varint;
use serde::de::{SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::Arc;

/// One scan's ranges in metres (see the module documentation for the encoding).
#[derive(Clone)]
pub struct Ranges {
    data: Arc<Vec<u8>>,
    /// The encoding is `data[start..end]`.
    start: usize,
    end: usize,
    len: usize,
}

const MILLIMETRES: u8 = 0;
const RAW: u8 = 1;

/// The whole number of millimetres a range is, if it is exactly one (and reads back as itself).
fn as_mm(r: f32) -> Option<i64> {
    let mm = (r as f64 * 1000.0).round();
    (mm.abs() < 4e9 && (mm / 1000.0) as f32 == r && !(r == 0.0 && r.is_sign_negative())).then_some(mm as i64)
}

fn unzigzag(z: u64) -> i64 {
    ((z >> 1) as i64) ^ -((z & 1) as i64)
}

/// Appends the encoding of `values` to `out`.
pub(crate) fn encode(values: &[f32], out: &mut Vec<u8>) {
    varint::put(values.len() as u64, out);
    let mm: Option<Vec<i64>> = values.iter().map(|&r| as_mm(r)).collect();
    match mm {
        Some(mm) => {
            out.push(MILLIMETRES);
            let mut prev = 0i64;
            for v in mm {
                let d = v - prev;
                varint::put(((d << 1) ^ (d >> 63)) as u64, out);
                prev = v;
            }
        }
        None => {
            out.push(RAW);
            for r in values {
                out.extend_from_slice(&r.to_le_bytes());
            }
        }
    }
}

impl Ranges {
    /// Packs `values`.
    pub fn new(values: &[f32]) -> Ranges {
        let mut data = Vec::with_capacity(values.len() + 4);
        encode(values, &mut data);
        data.shrink_to_fit();
        let end = data.len();
        Ranges { data: Arc::new(data), start: 0, end, len: values.len() }
    }

    /// The ranges encoded at `data[*pos..]`, checked whole (every value decodes, the running
    /// millimetres stay in range), sharing `data`; moves `pos` past them. `None` when the bytes
    /// are not such an encoding.
    pub(crate) fn parse(data: &Arc<Vec<u8>>, pos: &mut usize) -> Option<Ranges> {
        let start = *pos;
        let n = varint::get(data, pos)?;
        // Every range takes at least one byte: refuse counts the data cannot hold.
        if n > data.len().saturating_sub(*pos) as u64 {
            return None;
        }
        let n = n as usize;
        match *data.get(*pos)? {
            MILLIMETRES => {
                *pos += 1;
                let mut prev = 0i64;
                for _ in 0..n {
                    prev = prev.checked_add(unzigzag(varint::get(data, pos)?))?;
                }
            }
            RAW => {
                *pos += 1;
                let end = pos.checked_add(n.checked_mul(4)?)?;
                if end > data.len() {
                    return None;
                }
                *pos = end;
            }
            _ => return None,
        }
        Some(Ranges { data: Arc::clone(data), start, end: *pos, len: n })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The ranges in beam order.
    pub fn iter(&self) -> RangesIter<'_> {
        let bytes = &self.data[self.start..self.end];
        let mut pos = 0;
        // The count was checked when the ranges were made.
        let _ = varint::get(bytes, &mut pos);
        let raw = bytes.get(pos) == Some(&RAW);
        RangesIter { bytes: bytes.get(pos + 1..).unwrap_or(&[]), raw, mm: 0, left: self.len }
    }

    /// No range is NaN or infinite. Whole millimetres are finite whatever their value (at most
    /// 2⁶³ mm), so only raw `f32`s are looked at: a bundle of millimetres is checked without
    /// decoding its millions of beams.
    pub fn all_finite(&self) -> bool {
        let mut ranges = self.iter();
        !ranges.raw || ranges.all(f32::is_finite)
    }

    /// The ranges in beam order: the values of [`Ranges::iter`], in one loop over the bytes.
    pub fn to_vec(&self) -> Vec<f32> {
        let mut it = self.iter();
        if it.raw {
            return it.collect();
        }
        // Written in place rather than pushed: no test of the capacity a range.
        let mut out = vec![0.0; self.len];
        for (k, slot) in out.iter_mut().enumerate() {
            let Some(r) = it.next_millimetres() else {
                out.truncate(k);
                return out;
            };
            *slot = r;
        }
        out
    }

    /// The encoding, as the bundle stores it.
    pub fn encoded(&self) -> &[u8] {
        &self.data[self.start..self.end]
    }

    /// Bytes of the encoding (shared buffers count the part that is this scan's).
    pub fn packed_bytes(&self) -> usize {
        self.end - self.start
    }
}

impl Default for Ranges {
    fn default() -> Ranges {
        Ranges::new(&[])
    }
}

impl From<Vec<f32>> for Ranges {
    fn from(values: Vec<f32>) -> Ranges {
        Ranges::new(&values)
    }
}

impl FromIterator<f32> for Ranges {
    fn from_iter<I: IntoIterator<Item = f32>>(iter: I) -> Ranges {
        Ranges::new(&iter.into_iter().collect::<Vec<_>>())
    }
}

/// Equal when the ranges are equal bit for bit (so NaN equals the same NaN and 0 is not −0),
/// whatever encoding a file used for them.
impl PartialEq for Ranges {
    fn eq(&self, other: &Ranges) -> bool {
        self.len == other.len
            && (self.encoded() == other.encoded() || self.iter().map(f32::to_bits).eq(other.iter().map(f32::to_bits)))
    }
}

impl std::fmt::Debug for Ranges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

/// The decoded ranges of a [`Ranges`].
#[derive(Clone, Debug)]
pub struct RangesIter<'a> {
    bytes: &'a [u8],
    raw: bool,
    mm: i64,
    left: usize,
}

impl RangesIter<'_> {
    /// The next range of an encoding in millimetres.
    #[inline(always)]
    fn next_millimetres(&mut self) -> Option<f32> {
        // One-byte varints (differences of less than 64 mm) are the common case.
        let z = match self.bytes.split_first() {
            Some((&b, rest)) if b < 0x80 => {
                self.bytes = rest;
                b as u64
            }
            _ => {
                let mut pos = 0;
                let z = varint::get(self.bytes, &mut pos)?;
                self.bytes = &self.bytes[pos..];
                z
            }
        };
        self.mm = self.mm.wrapping_add(unzigzag(z));
        Some((self.mm as f64 / 1000.0) as f32)
    }
}

impl Iterator for RangesIter<'_> {
    type Item = f32;

    #[inline]
    fn next(&mut self) -> Option<f32> {
        if self.left == 0 {
            return None;
        }
        self.left -= 1;
        if self.raw {
            let (b, rest) = self.bytes.split_first_chunk::<4>()?;
            self.bytes = rest;
            return Some(f32::from_le_bytes(*b));
        }
        self.next_millimetres()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl ExactSizeIterator for RangesIter<'_> {}

/// As a sequence of `f32` (what version-1 bundles hold).
impl Serialize for Ranges {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut seq = serializer.serialize_seq(Some(self.len))?;
        for r in self.iter() {
            seq.serialize_element(&r)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for Ranges {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Ranges, D::Error> {
        struct Floats;
        impl<'de> Visitor<'de> for Floats {
            type Value = Ranges;

            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a sequence of ranges in metres")
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Ranges, A::Error> {
                // No preallocation from the stated length: it comes from the file.
                let mut values = Vec::new();
                while let Some(r) = seq.next_element::<f32>()? {
                    values.push(r);
                }
                Ok(Ranges::new(&values))
            }
        }
        deserializer.deserialize_seq(Floats)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn bits(v: impl IntoIterator<Item = f32>) -> Vec<u32> {
        v.into_iter().map(f32::to_bits).collect()
    }

    #[test]
    fn values_come_back_bit_for_bit_in_both_encodings() {
        let mm = vec![4.321f32, 4.322, 0.0, 29.999, 0.001, 65.535, 4000.0, 0.063, 0.127];
        let odd = vec![1.0f32 / 3.0, f32::MAX, -0.0, f32::MIN_POSITIVE, f32::NAN, f32::INFINITY];
        for values in [mm.clone(), odd, vec![]] {
            let r = Ranges::new(&values);
            assert_eq!(r.len(), values.len());
            assert_eq!(bits(r.iter()), bits(values.iter().copied()));
            assert_eq!(bits(r.to_vec()), bits(values.iter().copied()));
        }
        // A wall seen by 1081 beams in whole millimetres takes a byte a beam (and the count
        // and mode: four bytes).
        let wall: Vec<f32> = (0..1081i32).map(|j| (5000 + (j - 540).abs() * 3) as f32 / 1000.0).collect();
        assert_eq!(bits(Ranges::new(&wall).iter()), bits(wall.iter().copied()));
        assert_eq!(Ranges::new(&wall).packed_bytes(), 1081 + 4);
        assert_eq!(Ranges::new(&[1.0, 2.0]), Ranges::new(&[1.0, 2.0]));
        assert_ne!(Ranges::new(&[1.0, 2.0]), Ranges::new(&[1.0, 2.001]));
    }

    #[test]
    fn parse_shares_the_buffer_and_refuses_damage() {
        let mut data = Vec::new();
        encode(&[1.0, 2.5, 0.25], &mut data);
        encode(&[0.1, f32::NAN], &mut data);
        let data = Arc::new(data);
        let mut pos = 0;
        let a = Ranges::parse(&data, &mut pos).unwrap();
        let b = Ranges::parse(&data, &mut pos).unwrap();
        assert_eq!(pos, data.len());
        assert_eq!(a.to_vec(), vec![1.0, 2.5, 0.25]);
        assert_eq!(bits(b.iter()), bits([0.1, f32::NAN]));
        assert_eq!(Ranges::parse(&data, &mut pos), None);
        // Cut short: the first record still reads, the second does not.
        let cut = Arc::new(data[..data.len() - 1].to_vec());
        let mut p = 0;
        assert_eq!(Ranges::parse(&cut, &mut p).map(|r| r.to_vec()), Some(vec![1.0, 2.5, 0.25]));
        assert_eq!(Ranges::parse(&cut, &mut p), None);
        // An unknown mode, a count larger than the bytes: not even one record.
        for bad in [&[2, 7, 1, 1][..], &[200, 1, 0, 1][..]] {
            assert_eq!(Ranges::parse(&Arc::new(bad.to_vec()), &mut 0), None, "{bad:?}");
        }
    }

    #[test]
    fn finiteness_is_read_from_raw_values_only() {
        // Whole millimetres below 4 000 km: the millimetre encoding, finite.
        let mm = Ranges::new(&[1.234, 0.0, 3e6, 30.0]);
        assert!(!mm.iter().raw && mm.all_finite());
        // A bundle's millimetres run up to 2⁶³: still finite when decoded.
        let mut data = Vec::new();
        varint::put(2, &mut data);
        data.push(MILLIMETRES);
        varint::put(u64::MAX - 1, &mut data); // +(2⁶³ − 1) mm
        varint::put(1, &mut data); // −1 mm
        let data = Arc::new(data);
        let far = Ranges::parse(&data, &mut 0).unwrap();
        assert!(far.all_finite() && far.iter().all(f32::is_finite));
        // Raw values: each one is looked at.
        assert!(Ranges::new(&[0.1234567, 2.0]).all_finite());
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let r = Ranges::new(&[1.0, bad, 2.0]);
            assert!(r.iter().raw && !r.all_finite());
        }
        assert!(Ranges::new(&[]).all_finite());
    }

    #[test]
    fn equality_is_by_value_whatever_the_encoding() {
        // 1 mm as an overlong varint (0x81 0x00) and 1.0 m in raw mode: the same values as
        // the canonical encodings, so equal.
        let overlong = Arc::new(vec![1, MILLIMETRES, 0x82, 0x00]);
        let raw = Arc::new([vec![1, RAW], 1.0f32.to_le_bytes().to_vec()].concat());
        let (mut p, mut q) = (0, 0);
        assert_eq!(Ranges::parse(&overlong, &mut p).unwrap(), Ranges::new(&[0.001]));
        assert_eq!(Ranges::parse(&raw, &mut q).unwrap(), Ranges::new(&[1.0]));
        assert_ne!(Ranges::new(&[0.0]), Ranges::new(&[-0.0]));
        assert_eq!(Ranges::new(&[f32::NAN]), Ranges::new(&[f32::NAN]));
    }

    #[test]
    fn serde_is_a_sequence_of_floats() {
        let r = Ranges::new(&[1.5, 0.001]);
        let bytes = postcard::to_allocvec(&r).unwrap();
        assert_eq!(bytes, postcard::to_allocvec(&vec![1.5f32, 0.001]).unwrap());
        let back: Ranges = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, r);
    }
}
