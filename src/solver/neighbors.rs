//! Verlet neighbour lists, built from the uniform grid, stored per chunk of particles.

use crate::fluid::Row;
use crate::grid::UniformGrid;
use rayon::prelude::*;

/// Particles per chunk: the unit of parallel work. Fixed, so that results do not depend on the
/// number of threads.
pub(crate) const CHUNK: usize = 256;

/// Neighbour lists of one chunk, in compressed rows: for particle `k` of the chunk, fluid
/// neighbours are `idx[off[2k]..off[2k+1]]`, boundary neighbours `idx[off[2k+1]..off[2k+2]]`.
#[derive(Debug, Clone, Default)]
pub(crate) struct ChunkLists {
    pub off: Vec<u32>,
    pub idx: Vec<u32>,
}

/// Fluid-fluid and fluid-boundary neighbour lists of every fluid particle, with a Verlet radius.
#[derive(Debug, Clone, Default)]
pub(crate) struct NeighborLists {
    pub chunks: Vec<ChunkLists>,
}

impl NeighborLists {
    /// Builds the lists of all `rows` (sorted in `grid`'s order) against themselves and against
    /// `brows` (sorted in `bgrid`'s order), with search radius `radius`. Self is excluded.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        rows: &[Row],
        grid: &UniformGrid,
        brows: &[Row],
        bgrid: &UniformGrid,
        radius: f32,
        spacing: f32,
        simd: bool,
    ) {
        let n = rows.len();
        let nchunks = n.div_ceil(CHUNK);
        self.chunks.resize_with(nchunks, Default::default);
        let r2 = radius * radius;

        // first build of a chunk: reserve for a full ball of neighbours at rest spacing, so the
        // lists do not grow by doubling (which would double the peak memory)
        let ball = (4.0 / 3.0 * std::f32::consts::PI * (radius / spacing).powi(3)) as usize;
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, lists)| {
                let begin = c * CHUNK;
                let end = (begin + CHUNK).min(n);
                // keep the capacity close to the last size: lists are the largest array
                let last = lists.idx.len();
                lists.off.clear();
                lists.idx.clear();
                // room for one cell's candidates past the end, which the SIMD collector
                // reserves before it compacts, so that the last particle never doubles the list
                let slack = 512;
                let want = if last == 0 {
                    (end - begin) * ball + slack
                } else {
                    last + last / 16 + slack
                };
                if lists.idx.capacity() < want {
                    lists.idx.reserve_exact(want);
                }
                lists.off.push(0);
                #[cfg(target_arch = "x86_64")]
                if simd {
                    // SAFETY: AVX2 and FMA were detected.
                    unsafe {
                        super::simd::build_lists(
                            rows, grid, brows, bgrid, radius, begin, end, lists,
                        )
                    };
                }
                for i in begin..if simd { begin } else { end } {
                    let p = rows[i].pos();
                    let _ = simd;
                    grid.for_each_span(p, radius, |a, b| {
                        for (j, r) in rows[a..b].iter().enumerate() {
                            let d = p - r.pos();
                            if d.length_squared() < r2 && a + j != i {
                                lists.idx.push((a + j) as u32);
                            }
                        }
                    });
                    lists.off.push(lists.idx.len() as u32);
                    bgrid.for_each_span(p, radius, |a, b| {
                        for (j, r) in brows[a..b].iter().enumerate() {
                            let d = p - r.pos();
                            if d.length_squared() < r2 {
                                lists.idx.push((a + j) as u32);
                            }
                        }
                    });
                    lists.off.push(lists.idx.len() as u32);
                }
                if lists.idx.capacity() > lists.idx.len() + lists.idx.len() / 4 + 256 {
                    lists
                        .idx
                        .shrink_to(lists.idx.len() + lists.idx.len() / 16 + 64);
                }
            });
    }

    /// Fluid and boundary neighbour lists of particle `i`.
    #[inline(always)]
    pub fn of(&self, i: usize) -> (&[u32], &[u32]) {
        let c = &self.chunks[i / CHUNK];
        let k = i % CHUNK;
        let (a, b, e) = (
            c.off[2 * k] as usize,
            c.off[2 * k + 1] as usize,
            c.off[2 * k + 2] as usize,
        );
        (&c.idx[a..b], &c.idx[b..e])
    }

    /// Bytes held by the lists.
    pub fn heap_bytes(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| (c.off.capacity() + c.idx.capacity()) * 4)
            .sum::<usize>()
            + self.chunks.capacity() * std::mem::size_of::<ChunkLists>()
    }
}
