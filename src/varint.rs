//! LEB128 variable-length unsigned integers: seven bits a byte, low bits first, the high bit set
//! on every byte but the last. Scan ranges ([`crate::drill::Ranges`], and so the `.rmap`
//! bundle) and the engine's window deltas are packed with them.

/// Appends `v`.
pub fn put(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// The value at `data[*pos..]`, moving `pos` past it; `None` when the data ends inside it or it
/// runs past ten bytes.
pub fn get(data: &[u8], pos: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *data.get(*pos)?;
        *pos += 1;
        v |= ((b & 0x7f) as u64) << shift;
        if b < 0x80 {
            return Some(v);
        }
    }
    None
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn values_round_trip_and_damage_is_refused() {
        let values = [0, 1, 127, 128, 300, u32::MAX as u64, u64::MAX];
        let mut out = Vec::new();
        for &v in &values {
            put(v, &mut out);
        }
        let mut pos = 0;
        for &v in &values {
            assert_eq!(get(&out, &mut pos), Some(v));
        }
        assert_eq!(pos, out.len());
        assert_eq!(get(&out, &mut pos), None);
        assert_eq!(get(&[0x80, 0x80], &mut 0), None);
        assert_eq!(get(&[0xff; 11], &mut 0), None);
    }
}
