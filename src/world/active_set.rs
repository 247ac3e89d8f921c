//! The active set: which particles the passes visit, how they are laid out in memory, and the
//! grids and neighbour lists that find their neighbours.
//!
//! Slots `0..n_resting` are the resting part (not Awake at the last compaction), binned in
//! `resting_grid` and never re-sorted until the next compaction; `n_resting..` is the moving
//! part, binned in `moving_grid` and re-sorted at every rebuild. With sleeping off everything
//! is moving. The members (`slots`) are the Awake and Intermediate particles, and some that
//! fell asleep since the last rebuild, which the passes skip; `lists` is indexed by position in
//! `slots`. See docs/architecture.md.

use crate::grid::{GridScratch, UniformGrid};
use crate::solver::neighbors::NeighborLists;
use crate::solver::sleep::{ChunkCounts, Counts, Stopped};

/// The particles with neighbour lists, and what finds their neighbours.
#[derive(Debug)]
pub(super) struct ActiveSet {
    /// Slots `0..n_resting` are the resting part.
    pub n_resting: usize,
    /// Grid of the resting part.
    pub resting_grid: UniformGrid,
    /// Grid of the moving part (slots `n_resting..`).
    pub moving_grid: UniformGrid,
    /// Slots of the members, in slot order after a rebuild (newcomers appended after it).
    pub slots: Vec<u32>,
    /// Ids that must join the set at the next rebuild (added particles, neighbours of removed
    /// ones).
    pub pending: Vec<u32>,
    /// Ids woken from outside the classification (`FluidWorld::wake`) since the last step,
    /// while the lists were valid: they join the set incrementally, in the next step's
    /// classification stage, without a rebuild.
    pub woken: Vec<u32>,
    /// Slots that joined the set in this step's classification (scratch between steps).
    pub newcomers: Vec<u32>,
    /// Per-chunk scratch of the classification's flood fill.
    pub found: Vec<Vec<u32>>,
    /// Per-chunk scratch of the classification's apply pass.
    pub chunk_counts: Vec<ChunkCounts>,
    /// What the particles that stopped in this step's classification carried.
    pub stopped: Stopped,
    /// Per member: whether its fluid list reaches a particle outside the set
    /// (`sleep::lists_reach_outside`; sleeping only).
    pub outside: Vec<bool>,
    /// The next rebuild re-sorts everything (first step, particles added or removed).
    pub needs_compaction: bool,
    /// Awake and Intermediate members at the last classification or rebuild.
    pub counts: Counts,
    /// Dead slots (removed particles, and slots left by particles that moved to the moving
    /// part).
    pub n_dead: usize,
    /// Neighbour lists of the members, by position in `slots`.
    pub lists: NeighborLists,
    /// Whether `lists` describe `slots` (cleared by anything that changes the set or the
    /// layout outside a rebuild).
    pub lists_valid: bool,
    /// Upper bound of the distance any particle moved since the lists were built.
    pub drift: f32,
    /// Scratch of the grid builds.
    pub grid_scratch: GridScratch,
    /// Scratch: the sort order of the last grid build.
    pub order: Vec<u32>,
    /// Scratch bitset of the in-place permutations.
    pub visited: Vec<u64>,
}

impl Default for ActiveSet {
    fn default() -> Self {
        Self {
            n_resting: 0,
            resting_grid: UniformGrid::default(),
            moving_grid: UniformGrid::default(),
            slots: Vec::new(),
            pending: Vec::new(),
            woken: Vec::new(),
            newcomers: Vec::new(),
            found: Vec::new(),
            chunk_counts: Vec::new(),
            stopped: Stopped::default(),
            outside: Vec::new(),
            needs_compaction: true,
            counts: Counts::default(),
            n_dead: 0,
            lists: NeighborLists::default(),
            lists_valid: false,
            drift: 0.0,
            grid_scratch: GridScratch::default(),
            order: Vec::new(),
            visited: Vec::new(),
        }
    }
}
