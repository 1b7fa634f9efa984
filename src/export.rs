//! Writing a fused map for other tools: the ROS `map_server` pair (an 8-bit PGM image and its
//! YAML description) and the same image as a greyscale PNG.
//!
//! The image is the map after surface anti-aliasing (Section IV-D), one pixel per cell:
//! obstacle 0, movable 254, as `map_server` reads them with `negate: 0`
//! (occupancy = (255 − p) / 255, so 0 is occupied above `occupied_thresh` 0.65 and 254 is free
//! below `free_thresh` 0.196). The grid is stored from its south-west corner upwards; an image
//! starts at its top, so the first image row is the grid's last (the largest y), and the YAML
//! `origin` is the world position of the image's lower-left pixel corner, as `map_server`
//! expects. Every cell is one of the two classes: a cell no log reached (M = 0, with α = 0) is
//! obstacle, as the paper's rule M ≥ α makes it, not `map_server`'s "unknown" (205): a planner
//! reading the map treats unexplored ground as blocked, and a map early in a drill is mostly
//! black. Nothing here touches the file system or the UI: the viewer and the command line both
//! write what these functions return.

use crate::engine::{CellClass, FusedMap};
use std::io::Write;

/// The grey level of an obstacle cell.
pub const OBSTACLE_GREY: u8 = 0;
/// The grey level of a movable cell (254, not 255, as `map_server`'s own `map_saver` writes free).
pub const MOVABLE_GREY: u8 = 254;

/// One grey byte per cell, rows from the top (largest y) down.
pub fn map_grey_rows(map: &FusedMap) -> Vec<u8> {
    let (w, h) = (map.grid.width, map.grid.height);
    let classes = map.classes();
    let mut out = Vec::with_capacity(w * h);
    for row in (0..h).rev() {
        for col in 0..w {
            let class = classes.get(row * w + col).copied().unwrap_or(CellClass::Obstacle);
            out.push(if class == CellClass::Obstacle { OBSTACLE_GREY } else { MOVABLE_GREY });
        }
    }
    out
}

/// The map as a binary PGM (`P5`, maxval 255).
pub fn map_pgm(map: &FusedMap) -> Vec<u8> {
    let mut out =
        format!("P5\n# rescuemap {}\n{} {}\n255\n", map.grid.cell_m, map.grid.width, map.grid.height).into_bytes();
    out.extend(map_grey_rows(map));
    out
}

/// The `map_server` YAML that describes `image_name` (the PGM or PNG written beside it).
pub fn map_yaml(map: &FusedMap, image_name: &str) -> String {
    let g = &map.grid;
    format!(
        "image: {}\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        yaml_string(image_name),
        float(g.cell_m),
        float(g.min_x),
        float(g.min_y)
    )
}

/// The map as an 8-bit greyscale PNG (the same pixels as [`map_pgm`]).
pub fn map_png(map: &FusedMap) -> Vec<u8> {
    grey_png(map.grid.width, map.grid.height, &map_grey_rows(map))
}

/// A finite number with a decimal point, as YAML readers expect a float.
fn float(v: f64) -> String {
    if !v.is_finite() {
        return "0.0".to_string();
    }
    let s = format!("{v}");
    if s.contains(['.', 'e', 'E']) { s } else { format!("{s}.0") }
}

/// A plain YAML scalar when the name is safe, otherwise a double-quoted one.
fn yaml_string(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '/'))
        && !s.starts_with(['-', '.']);
    if plain {
        s.to_string()
    } else {
        let escaped: String = s
            .chars()
            .flat_map(|c| match c {
                '"' => vec!['\\', '"'],
                '\\' => vec!['\\', '\\'],
                c if c.is_control() => vec![' '],
                c => vec![c],
            })
            .collect();
        format!("\"{escaped}\"")
    }
}

/// A minimal PNG writer: signature, IHDR (8-bit grey), one zlib IDAT, IEND.
pub fn grey_png(width: usize, height: usize, rows: &[u8]) -> Vec<u8> {
    let mut raw = Vec::with_capacity(rows.len() + height);
    for row in rows.chunks(width.max(1)).take(height) {
        raw.push(0); // filter type None
        raw.extend_from_slice(row);
    }
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing into a Vec cannot fail.
    let idat: Vec<u8> = z.write_all(&raw).and_then(|()| z.finish()).unwrap_or_default();
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend_from_slice(&(width as u32).to_be_bytes());
    ihdr.extend_from_slice(&(height as u32).to_be_bytes());
    ihdr.extend_from_slice(&[8, 0, 0, 0, 0]); // depth 8, greyscale, deflate, no filter set, no interlace
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &idat);
    chunk(&mut out, b"IEND", &[]);
    out
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let mut crc = flate2::Crc::new();
    crc.update(kind);
    crc.update(data);
    out.extend_from_slice(&crc.sum().to_be_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{GridSpec, IndoorWeightSet, WeightSet};
    use std::io::Read;

    /// A 3 × 2 map whose only obstacle is the south-west cell (row 0, column 0).
    fn map() -> FusedMap {
        let grid = GridSpec { min_x: -4.5, min_y: 10.0, cell_m: 0.5, width: 3, height: 2 };
        let mut after = vec![CellClass::Movable; 6];
        after[0] = CellClass::Obstacle;
        FusedMap {
            grid,
            m_outdoor: vec![0.0; 6],
            m_indoor: vec![0.0; 6],
            indoor: vec![false; 6],
            before: vec![CellClass::Movable; 6],
            after,
            weights: WeightSet::default(),
            indoor_weights: IndoorWeightSet::default(),
            shrinkage: None,
        }
    }

    #[test]
    fn pgm_starts_at_the_top_row() {
        let pgm = map_pgm(&map());
        let header = b"P5\n# rescuemap 0.5\n3 2\n255\n";
        assert_eq!(&pgm[..header.len()], header);
        // The top image row is grid row 1 (all movable); the obstacle is the bottom-left pixel.
        assert_eq!(&pgm[header.len()..], &[254, 254, 254, 0, 254, 254]);
    }

    #[test]
    fn yaml_has_the_map_server_fields() {
        let y = map_yaml(&map(), "site map.pgm");
        assert_eq!(
            y,
            "image: \"site map.pgm\"\nresolution: 0.5\norigin: [-4.5, 10.0, 0.0]\nnegate: 0\n\
             occupied_thresh: 0.65\nfree_thresh: 0.196\n"
        );
        assert!(map_yaml(&map(), "map.pgm").starts_with("image: map.pgm\n"));
    }

    #[test]
    fn png_decodes_to_the_pgm_pixels() {
        let png = map_png(&map());
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        // Walk the chunks, checking each CRC, and inflate the IDAT.
        let mut at = 8;
        let mut idat = Vec::new();
        let mut kinds = Vec::new();
        while at < png.len() {
            let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
            let kind = &png[at + 4..at + 8];
            let data = &png[at + 8..at + 8 + len];
            let mut crc = flate2::Crc::new();
            crc.update(kind);
            crc.update(data);
            assert_eq!(crc.sum().to_be_bytes(), png[at + 8 + len..at + 12 + len]);
            if kind == b"IHDR" {
                // 3 × 2, 8-bit greyscale.
                assert_eq!(data, &[0, 0, 0, 3, 0, 0, 0, 2, 8, 0, 0, 0, 0]);
            }
            if kind == b"IDAT" {
                idat.extend_from_slice(data);
            }
            kinds.push(String::from_utf8_lossy(kind).into_owned());
            at += 12 + len;
        }
        assert_eq!(kinds, ["IHDR", "IDAT", "IEND"]);
        let mut raw = Vec::new();
        flate2::read::ZlibDecoder::new(&idat[..]).read_to_end(&mut raw).unwrap();
        // Each row is a filter byte (0) and three pixels.
        assert_eq!(raw, [0, 254, 254, 254, 0, 0, 254, 254]);
    }
}
