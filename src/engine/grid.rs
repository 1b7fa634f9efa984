//! The site grid (Section III-D): square cells of side S over the drill's bounds.
//!
//! Cell (cx, cy) covers `[min_x + cx·S, min_x + (cx+1)·S) × [min_y + cy·S, min_y + (cy+1)·S)`;
//! cells are stored row by row from the south-west corner (row 0 is the smallest y).

use crate::drill::Bounds;
use crate::num::Num;
use serde::{Deserialize, Serialize};

/// Grids larger than this are refused: 16 M cells of 12 channels is already 800 MB.
pub const MAX_CELLS: usize = 16 * 1024 * 1024;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    pub min_x: f64,
    pub min_y: f64,
    pub cell_m: f64,
    pub width: usize,
    pub height: usize,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    #[error("cell size must be a positive number of metres, got {}", Num(*.0))]
    BadCell(f64),
    #[error("the site bounds {0} (min_x, min_y, max_x, max_y) are not finite or empty")]
    BadBounds(Bounds),
    #[error(
        "a {:.0} m × {:.0} m site at {} m cells needs {} × {} cells, more than the {max} this build \
         holds: use larger cells or smaller bounds",
        Num(*.width_m),
        Num(*.height_m),
        Num(*.cell_m),
        Num(*.columns),
        Num(*.rows)
    )]
    TooLarge { width_m: f64, height_m: f64, cell_m: f64, columns: f64, rows: f64, max: usize },
}

/// Cells enough to cover `n` cell lengths: bounds a whole number of cells wide get exactly
/// that many, whatever the rounding of their difference ((16.1 − 1.1) / 1 is 15.000000000000002,
/// not a 16th column outside the bounds).
fn whole_cells(n: f64) -> f64 {
    let nearest = n.round();
    if (n - nearest).abs() <= 1e-9 * nearest.max(1.0) { nearest.max(1.0) } else { n.ceil().max(1.0) }
}

impl GridSpec {
    /// The grid of `cell_m` cells covering `bounds` (the last row and column may stick out).
    pub fn covering(bounds: Bounds, cell_m: f64) -> Result<GridSpec, GridError> {
        if !(cell_m.is_finite() && cell_m > 0.0) {
            return Err(GridError::BadCell(cell_m));
        }
        let (w, h) = (bounds.width_m(), bounds.height_m());
        if !(w.is_finite()
            && h.is_finite()
            && w > 0.0
            && h > 0.0
            && bounds.min_x.is_finite()
            && bounds.min_y.is_finite())
        {
            return Err(GridError::BadBounds(bounds));
        }
        let width = whole_cells(w / cell_m);
        let height = whole_cells(h / cell_m);
        let cells = width * height;
        if cells > MAX_CELLS as f64 {
            return Err(GridError::TooLarge {
                width_m: w,
                height_m: h,
                cell_m,
                columns: width,
                rows: height,
                max: MAX_CELLS,
            });
        }
        Ok(GridSpec {
            min_x: bounds.min_x,
            min_y: bounds.min_y,
            cell_m,
            width: width as usize,
            height: height as usize,
        })
    }

    pub fn len(&self) -> usize {
        self.width * self.height
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn bounds(&self) -> Bounds {
        Bounds {
            min_x: self.min_x,
            min_y: self.min_y,
            max_x: self.min_x + self.width as f64 * self.cell_m,
            max_y: self.min_y + self.height as f64 * self.cell_m,
        }
    }

    /// Continuous cell coordinates of a world point: cell (cx, cy) spans [cx, cx+1) × [cy, cy+1).
    pub fn cell_from_world(&self, xy: [f64; 2]) -> [f64; 2] {
        [(xy[0] - self.min_x) / self.cell_m, (xy[1] - self.min_y) / self.cell_m]
    }

    /// The world position of the centre of cell (cx, cy).
    pub fn world_from_cell(&self, cx: usize, cy: usize) -> [f64; 2] {
        [self.min_x + (cx as f64 + 0.5) * self.cell_m, self.min_y + (cy as f64 + 0.5) * self.cell_m]
    }

    /// The index of the cell holding a world point, if it is inside the grid.
    pub fn index_at(&self, xy: [f64; 2]) -> Option<usize> {
        let [u, v] = self.cell_from_world(xy);
        if u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64 {
            Some(v as usize * self.width + u as usize)
        } else {
            None
        }
    }

    pub fn index(&self, cx: usize, cy: usize) -> usize {
        cy * self.width + cx
    }

    pub fn coords(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_of_whole_cells_get_no_cell_outside_them() {
        for (min, max, cell, cells) in [
            (1.1, 16.1, 1.0, 15),
            (4.4, 64.4, 1.0, 60),
            (0.3, 0.9, 0.1, 6),
            (-7.7, 2.3, 0.5, 20),
            (0.0, 10.05, 1.0, 11),
        ] {
            let b = Bounds { min_x: min, min_y: min, max_x: max, max_y: max };
            let g = GridSpec::covering(b, cell).unwrap();
            assert_eq!((g.width, g.height), (cells, cells), "[{min}, {max}] in cells of {cell} m");
        }
    }

    #[test]
    fn covering_rounds_up_and_maps_points_to_cells() {
        let b = Bounds { min_x: -1.0, min_y: 2.0, max_x: 9.5, max_y: 7.0 };
        let g = GridSpec::covering(b, 1.0).unwrap();
        // 10.5 m → 11 columns, 5 m → 5 rows.
        assert_eq!((g.width, g.height), (11, 5));
        assert_eq!(g.index_at([-1.0, 2.0]), Some(0));
        assert_eq!(g.index_at([-0.01, 2.0]), Some(0));
        assert_eq!(g.index_at([0.0, 3.0]), Some(g.index(1, 1)));
        assert_eq!(g.index_at([-1.01, 2.0]), None);
        assert_eq!(g.world_from_cell(1, 1), [0.5, 3.5]);
        assert!(GridSpec::covering(b, 0.0).is_err());
        let huge = Bounds { min_x: 0.0, min_y: 0.0, max_x: 1e6, max_y: 1e6 };
        assert!(matches!(GridSpec::covering(huge, 1.0), Err(GridError::TooLarge { .. })));
        // Sizes past any count are said as the numbers they are, not a saturated integer.
        let e = GridSpec::covering(Bounds { min_x: 0.0, min_y: 0.0, max_x: 1e308, max_y: 1e308 }, 1.0).unwrap_err();
        assert!(e.to_string().starts_with("a 1e308 m × 1e308 m site at 1 m cells needs 1e308 × 1e308 cells"), "{e}");
        let e = GridSpec::covering(Bounds { min_x: -1e308, min_y: 0.0, max_x: 1e308, max_y: 1.0 }, 1.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the site bounds [-1e308, 0, 1e308, 1] (min_x, min_y, max_x, max_y) are not finite or empty"
        );
    }
}
