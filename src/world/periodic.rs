//! Periodic boundaries ([`crate::params::Periodic`]) through ghost particles.
//!
//! When the neighbour lists are rebuilt, every position is wrapped into `[min, max)` along the
//! periodic axes, and each particle within the search radius of a periodic face gets a ghost:
//! a copy shifted by the period (a particle near an edge or corner of the periodic box gets one
//! per combination of shifts). The ghosts are binned in their own grid and appended after the
//! real particles in the fluid rows for the passes that read neighbours (density, pressure
//! terms, forces), then removed again, so that the neighbour loops need no change and a world
//! without periodic axes pays nothing.
//!
//! Between rebuilds each ghost is refreshed from its source every substep: its whole row
//! (position plus the shift, velocity) before the density pass, and again after the pressure
//! terms (`p / rho`, `1 / rho`) are packed. A pair that comes within the support before the next
//! rebuild was within the search radius at the rebuild (the Verlet argument), and the source of
//! any such ghost was then within the search radius of its face, so it has a ghost.

use super::FluidWorld;
use crate::fluid::{DEAD, FluidParticles, Row};
use crate::grid::{GridScratch, UniformGrid};
use crate::math::Vector;

/// The ghost particles of the periodic axes.
#[derive(Debug, Default)]
pub(super) struct Ghosts {
    /// Source slot of each ghost, in the order of `grid`.
    src: Vec<u32>,
    /// Shift (a sum of periods) of each ghost.
    shift: Vec<Vector>,
    /// The ghosts' positions at the last rebuild, binned.
    pub grid: UniformGrid,
    /// Number of real particles: the ghosts occupy the rows from here while attached.
    pub n_real: usize,
    /// Whether the ghost rows are appended to the fluid rows now.
    pub attached: bool,
    scratch: GridScratch,
    order: Vec<u32>,
    tmp_src: Vec<u32>,
    tmp_shift: Vec<Vector>,
}

impl Ghosts {
    /// Position of fluid row `j` while the ghosts are detached: a real particle's row, or the
    /// ghost's source shifted by its period.
    pub fn position(&self, rows: &[Row], j: usize) -> Vector {
        if j < self.n_real || self.src.is_empty() {
            rows[j].pos()
        } else {
            let k = j - self.n_real;
            rows[self.src[k] as usize].pos() + self.shift[k]
        }
    }
}

/// Copies every ghost's source row (shifted) into the ghost rows, and the mean neighbour
/// distance where it is kept.
pub(super) fn refresh(g: &Ghosts, p: &mut FluidParticles) {
    let n = g.n_real;
    debug_assert!(g.attached && p.rows.len() == n + g.src.len());
    let (real, ghost) = p.rows.split_at_mut(n);
    for ((row, &s), &d) in ghost.iter_mut().zip(&g.src).zip(&g.shift) {
        *row = real[s as usize];
        row.set_pos(row.pos() + d);
    }
    if p.mean_dist.len() == n + g.src.len() {
        let (real, ghost) = p.mean_dist.split_at_mut(n);
        for (m, &s) in ghost.iter_mut().zip(&g.src) {
            *m = real[s as usize];
        }
    }
}

impl FluidWorld {
    /// Whether any axis is periodic.
    #[inline]
    pub(super) fn periodic_on(&self) -> bool {
        self.solver.periodic.is_on()
    }

    /// `x` wrapped into `[min, max)` along the periodic axes.
    #[inline]
    pub(super) fn wrap_position(&self, x: Vector) -> Vector {
        let per = &self.solver.periodic;
        let mut c = x.to_array();
        for (a, v) in c.iter_mut().enumerate() {
            if per.axes[a] && v.is_finite() {
                let (lo, l) = (per.min[a], per.max[a] - per.min[a]);
                let mut w = *v - l * ((*v - lo) / l).floor();
                // rounding can land exactly on max, or a hair below min
                if w >= per.max[a] {
                    w -= l;
                }
                if w < lo {
                    w = lo;
                }
                *v = w;
            }
        }
        Vector::from_array(c)
    }

    /// Wraps every live particle's position into the periodic box (ghosts detached).
    pub(super) fn wrap_all(&mut self) {
        debug_assert!(!self.ghosts.attached);
        for i in 0..self.particles.len() {
            if self.particles.state[i] == DEAD {
                continue;
            }
            let x = self.particles.rows[i].pos();
            let w = self.wrap_position(x);
            if w != x {
                self.particles.rows[i].set_pos(w);
            }
        }
    }

    /// Finds the ghosts of the current (wrapped, sorted) particles, bins them, and appends
    /// their rows. Called when the lists are rebuilt, before they are built.
    pub(super) fn build_ghosts(&mut self) {
        debug_assert!(!self.ghosts.attached);
        let per = self.solver.periodic;
        let r = self.search_radius();
        let n = self.particles.len();
        let g = &mut self.ghosts;
        g.tmp_src.clear();
        g.tmp_shift.clear();
        let rows = &self.particles.rows;
        for (i, row) in rows.iter().enumerate() {
            if self.particles.state[i] == DEAD {
                continue;
            }
            let x = row.pos().to_array();
            // per axis: the shifts this particle's ghosts may take (0 and at most one period)
            let mut opts = [[0.0f32; 2]; 3];
            let mut cnt = [1usize; 3];
            for a in 0..3 {
                if !per.axes[a] {
                    continue;
                }
                let l = per.max[a] - per.min[a];
                if x[a] < per.min[a] + r {
                    opts[a][1] = l;
                    cnt[a] = 2;
                } else if x[a] >= per.max[a] - r {
                    opts[a][1] = -l;
                    cnt[a] = 2;
                }
            }
            if cnt == [1, 1, 1] {
                continue;
            }
            for kz in 0..cnt[2] {
                for ky in 0..cnt[1] {
                    for kx in 0..cnt[0] {
                        if kx + ky + kz == 0 {
                            continue;
                        }
                        g.tmp_src.push(i as u32);
                        g.tmp_shift
                            .push(Vector::new(opts[0][kx], opts[1][ky], opts[2][kz]));
                    }
                }
            }
        }
        let (src, shift) = (&g.tmp_src, &g.tmp_shift);
        g.grid.build(
            src.len(),
            |k| rows[src[k] as usize].pos() + shift[k],
            r,
            &mut g.scratch,
            &mut g.order,
        );
        g.src.clear();
        g.shift.clear();
        g.src.extend(g.order.iter().map(|&k| src[k as usize]));
        g.shift.extend(g.order.iter().map(|&k| shift[k as usize]));
        g.n_real = n;
        self.attach_ghosts();
    }

    /// Appends the ghost rows (refreshed from their sources) after the real ones, if they are
    /// not attached yet.
    pub(super) fn attach_ghosts(&mut self) {
        let g = &mut self.ghosts;
        if g.attached {
            return;
        }
        let p = &mut self.particles;
        debug_assert_eq!(p.rows.len(), g.n_real);
        let total = g.n_real + g.src.len();
        p.rows.resize(total, Row::default());
        if !p.mean_dist.is_empty() {
            p.mean_dist.resize(total, 0.0);
        }
        g.attached = true;
        refresh(g, p);
    }

    /// Removes the ghost rows.
    pub(super) fn detach_ghosts(&mut self) {
        let g = &mut self.ghosts;
        if !g.attached {
            return;
        }
        self.particles.rows.truncate(g.n_real);
        if self.particles.mean_dist.len() > g.n_real {
            self.particles.mean_dist.truncate(g.n_real);
        }
        g.attached = false;
    }
}
