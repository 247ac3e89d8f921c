//! Stage 2, neighbours: the step's set-up (speed of sound, boundary rows, buffers), then the
//! skin check: the particles are re-sorted into cell order and every list rebuilt when
//! something moved more than the skin allows (or the lists were invalidated), and the periodic
//! ghosts attached. Also the two builders the classification shares: the rebuild of the active
//! set and the neighbour lists of part of it.

use super::super::FluidWorld;
use crate::fluid::{DEAD, ParticleState, flag};
use crate::params::{NegativePressure, RepulsionReference, SleepMode};
use crate::solver::neighbors::FluidGrid;
use crate::solver::sleep::{self, Counts};

impl FluidWorld {
    /// The step's set-up: the speed of sound (resolved once), the boundary rows if objects
    /// changed, and the per-particle buffers the step's options need. Returns the speed of
    /// sound.
    pub(super) fn prepare(&mut self) -> f32 {
        let c_s = self.resolve_speed_of_sound();
        if self.boundary.dirty {
            self.rebuild_boundary();
            self.active.lists_valid = false;
        }
        self.size_mean_distances();
        if self.sleep != SleepMode::Off {
            self.particles.enable_sleep_data();
        }
        c_s
    }

    /// Sizes the mean-neighbour-distance buffer when the repulsion needs it.
    fn size_mean_distances(&mut self) {
        let needs_md = matches!(
            self.fluid.negative_pressure,
            NegativePressure::Repulsive {
                reference: RepulsionReference::MeanNeighborDistance,
                ..
            }
        );
        if needs_md && self.particles.mean_dist.len() != self.particles.len() {
            self.particles.mean_dist.resize(self.particles.len(), 0.0);
        }
    }

    /// Rebuilds the lists (and re-sorts) when they are invalid or the drift has used up the
    /// skin, then attaches the periodic ghosts. Returns whether it rebuilt.
    pub(super) fn neighbour_stage(&mut self) -> bool {
        let skin = self.search_radius() - self.kernel.support();
        let (drift, bdrift) = (self.active.drift, self.boundary.drift);
        // fluid pairs move apart by at most twice the fluid drift, fluid-boundary pairs by the
        // fluid drift plus the boundary drift
        let rebuilt = !self.active.lists_valid || 2.0 * drift >= skin || drift + bdrift >= skin;
        if rebuilt {
            if self.boundary.n_moving > 0 && !self.boundary.dirty {
                // re-sort the moved samples into the boundary grid
                self.boundary.dirty = true;
            }
            if self.boundary.dirty {
                self.rebuild_boundary();
            }
            self.rebuild_all();
        }
        if self.periodic_on() {
            self.attach_ghosts();
        }
        self.size_mean_distances();
        rebuilt
    }

    /// Re-sorts the moving part (or, at a compaction, everything), rebuilds the active set from
    /// its live members and the pending ids, and rebuilds every neighbour list.
    fn rebuild_all(&mut self) {
        let radius = self.search_radius();
        let sleeping = self.sleep != SleepMode::Off;
        if self.periodic_on() {
            self.wrap_all();
        }
        // the next active set, by id (slots change below)
        let mut next_ids = std::mem::take(&mut self.active.newcomers);
        next_ids.clear();
        {
            let p = &self.particles;
            for &i in &self.active.slots {
                let i = i as usize;
                p.flags[i].fetch_and(!flag::LISTED, std::sync::atomic::Ordering::Relaxed);
                if p.state[i] <= ParticleState::Intermediate as u8 {
                    next_ids.push(p.id[i]);
                }
            }
        }
        next_ids.append(&mut self.active.pending);
        let n = self.particles.len();
        let compact = self.active.needs_compaction || self.active.n_dead > n / 16 + 256 || {
            // stopped particles left in the moving part make its sort cost more than the
            // awake set; fold them into the resting part
            let st = &self.particles.state[self.active.n_resting..];
            let awake = st
                .iter()
                .filter(|&&s| s == ParticleState::Awake as u8)
                .count();
            let dead_or_stopped = st.len() - awake;
            sleeping && dead_or_stopped > awake + n / 32 + 256
        };
        if compact {
            let p = &self.particles;
            let (mut resting, mut moving, mut dead) = (Vec::new(), Vec::new(), Vec::new());
            for i in 0..n {
                match p.state[i] {
                    DEAD => dead.push(i as u32),
                    s if sleeping && s != ParticleState::Awake as u8 => resting.push(i as u32),
                    _ => moving.push(i as u32),
                }
            }
            let mut full = Vec::with_capacity(n);
            let rows = &p.rows;
            self.active.resting_grid.build(
                resting.len(),
                |k| rows[resting[k] as usize].pos(),
                radius,
                &mut self.active.grid_scratch,
                &mut self.active.order,
            );
            full.extend(self.active.order.iter().map(|&k| resting[k as usize]));
            self.active.moving_grid.build(
                moving.len(),
                |k| rows[moving[k] as usize].pos(),
                radius,
                &mut self.active.grid_scratch,
                &mut self.active.order,
            );
            full.extend(self.active.order.iter().map(|&k| moving[k as usize]));
            full.extend_from_slice(&dead);
            let live = n - dead.len();
            self.particles
                .permute_range(0, &full, &mut self.active.visited);
            self.particles.truncate(live);
            self.active.n_resting = resting.len();
            self.active.n_dead = 0;
            self.active.needs_compaction = false;
        } else {
            // Awake particles still in the resting part move to the moving part; their old
            // slots become dead
            if self.active.n_resting > 0 {
                for k in 0..self.active.slots.len() {
                    let i = self.active.slots[k] as usize;
                    if i < self.active.n_resting
                        && self.particles.state[i] == ParticleState::Awake as u8
                    {
                        self.particles.push_copy(i);
                        let new = self.particles.len() - 1;
                        let id = self.particles.id[i];
                        self.particles.index_of_id.set(id, new as u32);
                        self.particles.kill(i);
                        self.active.n_dead += 1;
                    }
                }
            }
            let ns = self.active.n_resting;
            let rows = &self.particles.rows;
            self.active.moving_grid.build(
                rows.len() - ns,
                |k| rows[ns + k].pos(),
                radius,
                &mut self.active.grid_scratch,
                &mut self.active.order,
            );
            self.particles
                .permute_range(ns, &self.active.order, &mut self.active.visited);
        }
        // the active set, in slot order
        self.active.slots.clear();
        for &id in &next_ids {
            let Some(i) = self.particles.index_of_id.get(id) else {
                continue;
            };
            let f = self.particles.flags[i as usize]
                .fetch_or(flag::LISTED, std::sync::atomic::Ordering::Relaxed);
            if f & flag::LISTED == 0 {
                self.active.slots.push(i);
            }
        }
        self.active.slots.sort_unstable();
        self.active.newcomers = next_ids;
        if self.periodic_on() {
            self.build_ghosts();
        }
        self.build_lists(0, 0.0);
        let st = &self.particles.state;
        let awake = self
            .active
            .slots
            .iter()
            .filter(|&&i| st[i as usize] == ParticleState::Awake as u8)
            .count();
        let intermediate = self
            .active
            .slots
            .iter()
            .filter(|&&i| st[i as usize] == ParticleState::Intermediate as u8)
            .count();
        self.active.counts = Counts {
            awake,
            intermediate,
        };
        self.active.lists_valid = true;
        self.active.drift = 0.0;
    }

    /// Builds the neighbour lists of `active[from..]`; points may have moved `margin` since
    /// they were binned.
    pub(super) fn build_lists(&mut self, from: usize, margin: f32) {
        let radius = self.search_radius();
        let simd = self.simd();
        let grids = [
            FluidGrid {
                grid: &self.active.resting_grid,
                offset: 0,
            },
            FluidGrid {
                grid: &self.active.moving_grid,
                offset: self.active.n_resting,
            },
            FluidGrid {
                grid: &self.ghosts.grid,
                offset: self.ghosts.n_real,
            },
        ];
        let last = if self.ghosts.attached { 3 } else { 2 };
        let grids = if self.active.n_resting > 0 {
            &grids[..last]
        } else {
            &grids[1..last]
        };
        self.active.lists.build(
            &self.active.slots,
            from,
            &self.particles.rows,
            grids,
            &self.boundary.rows,
            &self.boundary.grid,
            radius,
            margin,
            self.fluid.spacing,
            simd,
        );
        if self.sleep != SleepMode::Off {
            let p = &self.particles;
            let live_active = self
                .active
                .slots
                .iter()
                .filter(|&&i| p.state[i as usize] != DEAD)
                .count();
            let all_listed = live_active == p.len() - self.active.n_dead;
            sleep::lists_reach_outside(
                &self.active.lists,
                &self.active.slots,
                from,
                &p.state,
                &p.flags,
                all_listed,
                &mut self.active.outside,
            );
        }
    }
}
