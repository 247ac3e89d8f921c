//! Uniform-grid neighbour search.
//!
//! Points are binned into cubic cells of edge at least the search radius and sorted by cell
//! (x fastest, then y, then z) with a stable counting sort, so that the particles of one cell, and
//! of a row of cells along x, are contiguous in memory. A neighbour query scans the rows of
//! cells that reach the query ball, each clipped to the ball, as contiguous spans. Cells are
//! half the search radius, so the spans hold about 2.5 times the points in the ball. The grid covers the bounding box of the points it was built from; its cells
//! grow when the box is very sparse (a few particles thrown far away), so the cell array never
//! exceeds a small multiple of the number of points.

use crate::math::Vector;

/// A dense uniform grid over the bounding box of a point set, with the points sorted by cell.
#[derive(Debug, Clone, Default)]
pub struct UniformGrid {
    origin: Vector,
    cell: f32,
    inv_cell: f32,
    dims: [u32; 3],
    /// `cell_start[c]..cell_start[c + 1]` are the sorted indices of the points in cell `c`.
    cell_start: Vec<u32>,
}

/// Scratch space of a grid build, kept between builds so that rebuilding allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct GridScratch {
    keys: Vec<u32>,
    cursor: Vec<u32>,
}

impl UniformGrid {
    /// Edge length of a cell.
    pub fn cell_size(&self) -> f32 {
        self.cell
    }

    /// Number of cells along x, y and z.
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// Number of points the grid was built from.
    pub fn len(&self) -> usize {
        self.cell_start.last().copied().unwrap_or(0) as usize
    }

    /// Whether the grid holds no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes held by the grid's arrays.
    pub fn heap_bytes(&self) -> usize {
        self.cell_start.capacity() * 4
    }

    /// Rebuilds the grid for `n` points given by `pos(i)`, with cells of edge at least
    /// `min_cell`. Writes into `order` the permutation that sorts the points by cell:
    /// `order[k]` is the index of the point that goes to sorted position `k`. The sort is stable.
    pub fn build(
        &mut self,
        n: usize,
        pos: impl Fn(usize) -> Vector + Sync,
        min_cell: f32,
        scratch: &mut GridScratch,
        order: &mut Vec<u32>,
    ) {
        order.clear();
        if n == 0 {
            self.dims = [0; 3];
            self.cell_start.clear();
            self.cell_start.push(0);
            return;
        }
        let (lo, hi) = bounding_box(n, &pos);
        let extent = (hi - lo).max(Vector::splat(min_cell * 1e-3));
        // Keep the number of cells at most about 4 n + 64: grow the cell for sparse sets.
        let mut cell = min_cell;
        let max_cells = 4.0 * n as f64 + 64.0;
        loop {
            let c = cells_along(extent, cell);
            if (c[0] as f64) * (c[1] as f64) * (c[2] as f64) <= max_cells {
                break;
            }
            cell *= 1.25;
        }
        self.origin = lo;
        self.cell = cell;
        self.inv_cell = 1.0 / cell;
        self.dims = cells_along(extent, cell);
        let ncells = self.dims.iter().map(|&d| d as usize).product::<usize>();

        scratch.keys.resize(n, 0);
        {
            use rayon::prelude::*;
            let this = &*self;
            scratch
                .keys
                .par_chunks_mut(4096)
                .enumerate()
                .for_each(|(c, keys)| {
                    for (k, key) in keys.iter_mut().enumerate() {
                        *key = this.linear(this.cell_of(pos(c * 4096 + k)));
                    }
                });
        }
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        for &k in &scratch.keys {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        scratch.cursor.clear();
        scratch.cursor.extend_from_slice(&self.cell_start[..ncells]);
        order.resize(n, 0);
        for (i, &k) in scratch.keys.iter().enumerate() {
            let slot = &mut scratch.cursor[k as usize];
            order[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Integer cell coordinates of a point, clamped to the grid.
    #[inline(always)]
    pub fn cell_of(&self, p: Vector) -> [u32; 3] {
        let f = (p - self.origin) * self.inv_cell;
        [
            clamp_cell(f.x, self.dims[0]),
            clamp_cell(f.y, self.dims[1]),
            clamp_cell(f.z, self.dims[2]),
        ]
    }

    #[inline(always)]
    fn linear(&self, c: [u32; 3]) -> u32 {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Calls `f(start, end)` for contiguous spans of sorted indices that together hold every
    /// point closer than `radius` to `p` (and some farther ones). Needs `radius <= 2 * cell`.
    /// Rows of cells along x are clipped to the part of the ball they cross, and rows that miss
    /// the ball are skipped. For a point outside the grid the spans cover the nearest cells,
    /// which is still exact.
    #[inline(always)]
    pub fn for_each_span(&self, p: Vector, radius: f32, mut f: impl FnMut(usize, usize)) {
        if self.dims[0] == 0 {
            return;
        }
        debug_assert!(radius <= 2.0 * self.cell * 1.0001);
        let q = (p - self.origin) * self.inv_cell;
        let rc = radius * self.inv_cell;
        let rc2 = rc * rc;
        let range = |v: f32, d: u32| -> Option<(u32, u32)> {
            let lo = (v - rc).floor();
            let hi = (v + rc).floor();
            if hi < 0.0 || lo > (d - 1) as f32 {
                return None;
            }
            Some((lo.max(0.0) as u32, (hi as u32).min(d - 1)))
        };
        let Some((y0, y1)) = range(q.y, self.dims[1]) else {
            return;
        };
        let Some((z0, z1)) = range(q.z, self.dims[2]) else {
            return;
        };
        // distance (in cells) from coordinate v to the cell [c, c + 1]
        let gap = |v: f32, c: u32| -> f32 {
            let c = c as f32;
            if v < c {
                c - v
            } else if v > c + 1.0 {
                v - c - 1.0
            } else {
                0.0
            }
        };
        for z in z0..=z1 {
            let gz = gap(q.z, z);
            let gz2 = gz * gz;
            for y in y0..=y1 {
                let gy = gap(q.y, y);
                let d2 = gz2 + gy * gy;
                if d2 >= rc2 {
                    continue;
                }
                let ex = (rc2 - d2).sqrt();
                let lo = (q.x - ex).floor();
                let hi = (q.x + ex).floor();
                if hi < 0.0 || lo > (self.dims[0] - 1) as f32 {
                    continue;
                }
                let x0 = lo.max(0.0) as u32;
                let x1 = (hi as u32).min(self.dims[0] - 1);
                let a = self.cell_start[self.linear([x0, y, z]) as usize] as usize;
                let b = self.cell_start[self.linear([x1, y, z]) as usize + 1] as usize;
                if b > a {
                    f(a, b);
                }
            }
        }
    }
}

impl UniformGrid {
    /// Calls `f(start, end)` for contiguous spans of sorted indices that hold every point in
    /// the box `lo..hi` (one span per row of cells along x that the box touches).
    #[inline(always)]
    pub fn for_each_span_in_box(&self, lo: Vector, hi: Vector, mut f: impl FnMut(usize, usize)) {
        if self.dims[0] == 0 {
            return;
        }
        let a = (lo - self.origin) * self.inv_cell;
        let b = (hi - self.origin) * self.inv_cell;
        let range = |lo: f32, hi: f32, d: u32| -> Option<(u32, u32)> {
            let lo = lo.floor();
            let hi = hi.floor();
            if hi < 0.0 || lo > (d - 1) as f32 {
                return None;
            }
            Some((lo.max(0.0) as u32, (hi as u32).min(d - 1)))
        };
        let Some((x0, x1)) = range(a.x, b.x, self.dims[0]) else {
            return;
        };
        let Some((y0, y1)) = range(a.y, b.y, self.dims[1]) else {
            return;
        };
        let Some((z0, z1)) = range(a.z, b.z, self.dims[2]) else {
            return;
        };
        for z in z0..=z1 {
            for y in y0..=y1 {
                let s = self.cell_start[self.linear([x0, y, z]) as usize] as usize;
                let e = self.cell_start[self.linear([x1, y, z]) as usize + 1] as usize;
                if e > s {
                    f(s, e);
                }
            }
        }
    }

    /// The box covered by the cell that holds `p` (clamped to the grid).
    #[inline(always)]
    pub fn cell_box(&self, p: Vector) -> (Vector, Vector) {
        let c = self.cell_of(p);
        let lo = self.origin + Vector::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell;
        (lo, lo + Vector::splat(self.cell))
    }

    /// The cell of this grid's lattice (not clamped to the grid) that holds `p`, with its box.
    /// Consecutive points sharing it share their neighbour candidates.
    #[inline(always)]
    pub fn lattice_cell(&self, p: Vector) -> ([i32; 3], Vector, Vector) {
        let f = (p - self.origin) * self.inv_cell;
        let c = [f.x.floor() as i32, f.y.floor() as i32, f.z.floor() as i32];
        let lo = self.origin + Vector::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell;
        (c, lo, lo + Vector::splat(self.cell))
    }

    /// Linear index of the cell that holds `p`.
    #[inline(always)]
    pub fn cell_index(&self, p: Vector) -> u32 {
        self.linear(self.cell_of(p))
    }
}

#[inline(always)]
fn clamp_cell(f: f32, d: u32) -> u32 {
    if f.is_nan() || f <= 0.0 {
        0
    } else {
        (f as u32).min(d - 1)
    }
}

fn cells_along(extent: Vector, cell: f32) -> [u32; 3] {
    let c = |e: f32| ((e / cell).floor() as u32).saturating_add(1).max(1);
    [c(extent.x), c(extent.y), c(extent.z)]
}

/// Bounding box of `n` points; non-finite coordinates are ignored.
pub fn bounding_box(n: usize, pos: &(impl Fn(usize) -> Vector + Sync)) -> (Vector, Vector) {
    use rayon::prelude::*;
    let empty = (
        Vector::splat(f32::INFINITY),
        Vector::splat(f32::NEG_INFINITY),
    );
    let (lo, hi) = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .fold(
            || empty,
            |(lo, hi), i| {
                let p = pos(i);
                if p.is_finite() {
                    (lo.min(p), hi.max(p))
                } else {
                    (lo, hi)
                }
            },
        )
        .reduce(|| empty, |a, b| (a.0.min(b.0), a.1.max(b.1)));
    if lo.x > hi.x {
        (Vector::ZERO, Vector::ZERO)
    } else {
        (lo, hi)
    }
}
