//! Classification of particles into Awake, Intermediate and Asleep (paper §4.1, §4.3,
//! Algorithm 2; docs/sleeping.md).
//!
//! Runs at the start of a step on the active set (the Awake and Intermediate particles, which
//! have fresh densities, pressures and centroid distances from the last step):
//!
//! 1. every active particle evaluates the criteria; those that meet them (and those woken from
//!    outside since the last classification, `flag::WOKEN`) are Awake, and an Awake
//!    particle above the flood threshold makes all its fluid neighbours Awake (the flood fill);
//! 2. the other fluid neighbours of Awake particles are Intermediate (a particle woken by the
//!    flood fill that is not yet in the active set has no list here: the caller marks its
//!    sleeping neighbours once its list is built, in the same step);
//! 3. everything else is Asleep: it keeps position, density and pressure, with zero velocity.
//!
//! Marks are set with atomic `fetch_or` on per-particle flags, so the result does not depend on
//! the order threads run in. Particles reached for the first time (asleep, not yet in the active
//! set) are returned as newcomers; the caller builds their neighbour lists.

use super::neighbors::{CHUNK, NeighborLists};
use crate::fluid::{DEAD, FluidParticles, ParticleState, flag};
use crate::params::SleepMode;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Scales of the scale-free thresholds.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scales {
    /// `|g|` (with a floor so that zero gravity still has a scale).
    pub g: f32,
    /// Spacing.
    pub spacing: f32,
    /// Rest density.
    pub rho0: f32,
    /// `support^2`.
    pub support2: f32,
}

/// Counts of the particles in each state after a classification.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Counts {
    pub awake: usize,
    pub intermediate: usize,
}

/// Awake and Intermediate counts and what stopped, of one chunk of the classification's
/// apply pass (a scratch buffer, reused between steps).
pub(crate) type ChunkCounts = (usize, usize, Stopped);

/// Sums over the particles that stopped in one classification, per unit particle mass:
/// `sum |v|^2 / 2` and `sum v` of the velocities that were zeroed.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Stopped {
    /// Particles that stopped.
    pub count: usize,
    /// `sum |v|^2 / 2`, m²/s².
    pub half_v2: f64,
    /// `sum v`, m/s.
    pub v: [f64; 3],
}

impl Stopped {
    fn add(&mut self, o: &Stopped) {
        self.count += o.count;
        self.half_v2 += o.half_v2;
        for k in 0..3 {
            self.v[k] += o.v[k];
        }
    }
}

const AWAKE: u8 = ParticleState::Awake as u8;
const INTER: u8 = ParticleState::Intermediate as u8;
const ASLEEP: u8 = ParticleState::Asleep as u8;
/// A `flags` bit private to the classification (`crate::fluid::flag` uses 1, 2, 4): the
/// particle flooded its neighbours (set together with `MARK_AWAKE`); cleared with the marks.
const FLOODED: u8 = 8;

/// Classifies the active particles and their neighbours. `dt` is the last step's time step
/// (for the adaptive hysteresis). `outside[k]` says whether the list of the active entry at
/// position `k` may hold a particle outside the active set (see [`lists_reach_outside`]).
/// Newcomers are appended to `newcomers` (sorted, unique).
///
/// The marks are pulled where they can be: an active particle that is not Awake by its own
/// criteria looks through its own list for a flooding or an Awake neighbour. Only the Awake
/// particles whose lists reach outside the active set push marks, onto those outside
/// particles. So the neighbour lists walked each step are those of the Intermediate particles
/// and of the Awake frontier, not those of every Awake particle.
#[allow(clippy::too_many_arguments)]
pub(crate) fn classify(
    p: &mut FluidParticles,
    lists: &NeighborLists,
    active: &[u32],
    outside: &[bool],
    mode: &SleepMode,
    sc: Scales,
    dt: f32,
    newcomers: &mut Vec<u32>,
    found: &mut Vec<Vec<u32>>,
    chunk_counts: &mut Vec<ChunkCounts>,
) -> (Counts, Stopped) {
    debug_assert_eq!(outside.len(), active.len());
    let nchunks = active.len().div_ceil(CHUNK);
    found.resize_with(nchunks, Vec::new);
    for f in found.iter_mut() {
        f.clear();
    }
    let sgs = sc.g * sc.spacing;
    let any_flood;
    // 1. criteria: each active particle marks itself (no other thread writes an active
    // particle's flags in this pass, so plain loads and stores do)
    {
        let rows = &p.rows;
        let acc = &p.acc;
        let state = &p.state;
        let flags = &p.flags;
        let pressure = &p.pressure;
        let density = &p.density;
        let d = &p.sleep.d;
        let p_ref = &p.sleep.p_ref;
        let d_ref = &p.sleep.d_ref;
        let neighbours = &p.sleep.neighbours;
        let timer = super::scatter::Scatter::new(&mut p.sleep.timer);
        any_flood = active
            .par_chunks(CHUNK)
            .map(|ids| {
                let mut any_flood = false;
                for &i in ids {
                    let i = i as usize;
                    let st = state[i];
                    if st > INTER {
                        continue;
                    }
                    let v2 = rows[i].vel().length_squared();
                    let (awake, flood) = match mode {
                        SleepMode::Off => (true, false),
                        SleepMode::Paper(t) => {
                            // e / (m g s) = v^2 / (2 g s)
                            let e = 0.5 * v2 / sgs;
                            let awake = e >= t.energy
                                || pressure[i] >= t.pressure * sc.rho0 * sgs
                                || d[i] >= t.surface_distance * sc.spacing;
                            (awake, awake && e >= t.flood_energy)
                        }
                        SleepMode::Adaptive(t) => {
                            let speed = v2.sqrt() / sgs.sqrt();
                            if st == AWAKE {
                                // SAFETY: `active` names each slot once.
                                let tm = unsafe { timer.get(i) };
                                // not slow while the forces on it are out of balance
                                // (a droplet of a few particles has no compression to
                                // freeze: spray bouncing on a wall's pressure, undamped)
                                // (evaluated only below the wake speed, where it matters)
                                let pushed = || {
                                    acc[i].length_squared()
                                        >= (t.sleep_acceleration * sc.g)
                                            * (t.sleep_acceleration * sc.g)
                                        && !is_droplet(neighbours, i)
                                };
                                if speed >= t.wake_speed || pushed() {
                                    *tm = 0.0;
                                } else if speed < t.sleep_speed {
                                    *tm += dt;
                                }
                                let awake = speed >= t.wake_speed || *tm < t.time_until_sleep;
                                (awake, speed >= t.flood_speed)
                            } else {
                                // SAFETY: as above. For a particle that is not Awake the
                                // timer slot holds its density when it stopped
                                let rho_ref = unsafe { *timer.get(i) };
                                let lost = density[i] < rho_ref * (1.0 - t.density_loss);
                                let dp = (pressure[i] - p_ref[i]).abs();
                                // d_ref is NaN until the first density pass after stopping
                                let dd = if d_ref[i].is_nan() {
                                    0.0
                                } else {
                                    (d[i] - d_ref[i]).abs()
                                };
                                let awake = lost
                                    || dp >= t.pressure_change * sc.rho0 * sgs
                                    || dd >= t.surface_change * sc.spacing;
                                (awake, false)
                            }
                        }
                    };
                    let f = flags[i].load(Ordering::Relaxed);
                    // a particle woken from outside is Awake this step: it has not yet felt
                    // what woke it
                    if awake || f & flag::WOKEN != 0 {
                        let bits = if flood {
                            flag::MARK_AWAKE | FLOODED
                        } else {
                            flag::MARK_AWAKE
                        };
                        flags[i].store(f | bits, Ordering::Relaxed);
                        any_flood |= flood;
                    }
                }
                any_flood
            })
            .reduce(|| false, |a, b| a | b);
    }
    // 2. the flood fill (an Awake particle above the flood threshold makes its neighbours
    // Awake), then 3. the neighbours of Awake particles are (at least) Intermediate. Each is
    // one pass: active particles pull the mark from their own lists; Awake particles whose
    // lists reach outside the active set push it onto the outside particles. A pass reads only
    // marks the passes before it made final.
    for (pull_from, bit) in [
        (FLOODED, flag::MARK_AWAKE),
        (flag::MARK_AWAKE, flag::MARK_NEAR),
    ] {
        if pull_from == FLOODED && !any_flood {
            // no particle floods: this pass would find nothing
            continue;
        }
        let rows = &p.rows;
        let state = &p.state;
        let flags = &p.flags;
        active
            .par_chunks(CHUNK)
            .zip(found.par_iter_mut())
            .enumerate()
            .for_each(|(c, (ids, fnd))| {
                for (k, &i) in ids.iter().enumerate() {
                    let i = i as usize;
                    let pos = c * CHUNK + k;
                    if state[i] == DEAD {
                        continue;
                    }
                    let f = flags[i].load(Ordering::Relaxed);
                    if f & flag::MARK_AWAKE == 0 {
                        if pulls(lists, pos, i, rows, flags, sc, pull_from) {
                            flags[i].store(f | bit, Ordering::Relaxed);
                        }
                    } else if outside[pos] {
                        // a flooding particle pushed Awake marks in the first pass; the
                        // Intermediate marks of the second would add nothing
                        let pushes = if bit == flag::MARK_AWAKE {
                            f & FLOODED != 0
                        } else {
                            f & FLOODED == 0
                        };
                        if pushes {
                            push_outside(lists, pos, i, rows, state, flags, sc, bit, fnd);
                        }
                    }
                }
            });
    }
    newcomers.clear();
    for f in found.iter() {
        newcomers.extend_from_slice(f);
    }
    newcomers.sort_unstable();
    // 4. apply the marks to the active set and the newcomers
    let FluidParticles {
        rows,
        state,
        flags,
        pressure,
        density,
        sleep,
        ..
    } = p;
    let rows = super::scatter::Scatter::new(rows);
    let state = super::scatter::Scatter::new(state);
    let p_ref = super::scatter::Scatter::new(&mut sleep.p_ref);
    let d_ref = super::scatter::Scatter::new(&mut sleep.d_ref);
    let timer = super::scatter::Scatter::new(&mut sleep.timer);
    let (flags, pressure, density) = (&*flags, &*pressure, &*density);
    let adaptive = matches!(mode, SleepMode::Adaptive(_));
    let apply = |i: usize, stopped: &mut Stopped| -> (usize, usize) {
        // SAFETY: each slot is applied once (active entries and newcomers are disjoint), and
        // only through these scatters.
        unsafe {
            let st = state.get(i);
            let old = *st;
            if old == DEAD {
                return (0, 0);
            }
            // one writer per slot in this pass
            let f = flags[i].load(Ordering::Relaxed);
            let new = if f & flag::MARK_AWAKE != 0 {
                AWAKE
            } else if f & flag::MARK_NEAR != 0 {
                INTER
            } else {
                ASLEEP
            };
            let fell = if new == ASLEEP && old != ASLEEP {
                flag::FELL_ASLEEP
            } else {
                0
            };
            flags[i].store((f & flag::LISTED) | fell, Ordering::Relaxed);
            if old == AWAKE && new != AWAKE {
                // stops: zero velocity (counted), remember what it stopped with
                let row = rows.get(i);
                let v = row.vel();
                stopped.count += 1;
                stopped.half_v2 += 0.5 * v.length_squared() as f64;
                stopped.v[0] += v.x as f64;
                stopped.v[1] += v.y as f64;
                stopped.v[2] += v.z as f64;
                row.set_vel(crate::math::Vector::ZERO);
                *p_ref.get(i) = pressure[i];
                *d_ref.get(i) = f32::NAN;
                if adaptive {
                    // the timer is only read while Awake (and reset on waking): while not
                    // Awake its slot keeps the density at stopping, for the support-loss test
                    *timer.get(i) = density[i];
                }
            }
            if new == AWAKE && old != AWAKE {
                *timer.get(i) = 0.0;
            }
            *st = new;
            ((new == AWAKE) as usize, (new == INTER) as usize)
        }
    };
    // per chunk, then summed in chunk order: the float sums do not depend on the threads
    let mut count = |ids: &[u32], total: &mut Counts, stopped: &mut Stopped| {
        ids.par_chunks(CHUNK)
            .map(|ids| {
                let mut stopped = Stopped::default();
                let (a, b) = ids.iter().fold((0, 0), |acc, &i| {
                    let (a, b) = apply(i as usize, &mut stopped);
                    (acc.0 + a, acc.1 + b)
                });
                (a, b, stopped)
            })
            .collect_into_vec(chunk_counts);
        for (a, b, st) in chunk_counts.iter() {
            total.awake += a;
            total.intermediate += b;
            stopped.add(st);
        }
    };
    let (mut total, mut stopped) = (Counts::default(), Stopped::default());
    count(active, &mut total, &mut stopped);
    count(newcomers, &mut total, &mut stopped);
    (total, stopped)
}

/// Whether a fluid neighbour within the support of the active entry at `pos` (slot `i`)
/// carries `bit`.
#[inline(always)]
fn pulls(
    lists: &NeighborLists,
    pos: usize,
    i: usize,
    rows: &[crate::fluid::Row],
    flags: &[std::sync::atomic::AtomicU8],
    sc: Scales,
    bit: u8,
) -> bool {
    let (fl, _) = lists.of(pos);
    let x = rows[i].pos();
    fl.iter().any(|&j| {
        let j = j as usize;
        flags[j].load(Ordering::Relaxed) & bit != 0
            && (rows[j].pos() - x).length_squared() < sc.support2
    })
}

/// Sets `bit` on the fluid neighbours (within the support) of the active entry at `pos`
/// (slot `i`) that are outside the active set; those reached for the first time go to
/// `found`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn push_outside(
    lists: &NeighborLists,
    pos: usize,
    i: usize,
    rows: &[crate::fluid::Row],
    state: &[u8],
    flags: &[std::sync::atomic::AtomicU8],
    sc: Scales,
    bit: u8,
    found: &mut Vec<u32>,
) {
    let skip = flag::LISTED | flag::MARK_AWAKE | bit;
    let (fl, _) = lists.of(pos);
    let x = rows[i].pos();
    for &j in fl {
        let j = j as usize;
        // cheap checks first: most neighbours are listed or marked already
        if flags[j].load(Ordering::Relaxed) & skip != 0
            || state[j] == DEAD
            || (rows[j].pos() - x).length_squared() >= sc.support2
        {
            continue;
        }
        let old = flags[j].fetch_or(bit, Ordering::Relaxed);
        if old & (flag::LISTED | flag::MARK_AWAKE | flag::MARK_NEAR) == 0 {
            found.push(j as u32);
        }
    }
}

/// For the active entries at positions `from..` (from the start of `from`'s chunk), whether
/// their fluid lists hold a live particle outside the active set (without the `LISTED` flag).
/// Only those entries push marks in [`classify`]. Entries that join the active set later can
/// only make a `true` stale (harmless: the push finds nothing); an entry that leaves the set
/// happens only at a rebuild of every list, which recomputes all of this.
pub(crate) fn lists_reach_outside(
    lists: &NeighborLists,
    active: &[u32],
    from: usize,
    state: &[u8],
    flags: &[std::sync::atomic::AtomicU8],
    all_listed: bool,
    outside: &mut Vec<bool>,
) {
    outside.resize(active.len(), false);
    let start = from / CHUNK * CHUNK;
    let tail = &mut outside[start..];
    if all_listed {
        tail.fill(false);
        return;
    }
    tail.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
        let base = start + c * CHUNK;
        for (k, o) in out.iter_mut().enumerate() {
            let (fl, _) = lists.of(base + k);
            *o = fl.iter().any(|&j| {
                flags[j as usize].load(Ordering::Relaxed) & flag::LISTED == 0
                    && state[j as usize] != DEAD
            });
        }
    });
}

/// A particle with fewer fluid neighbours than this within the support belongs to a droplet
/// of at most this many particles (spray), exempt from the adaptive force-balance test.
pub(crate) const DROPLET_NEIGHBOURS: usize = 4;

/// Whether slot `i` had fewer than [`DROPLET_NEIGHBOURS`] live fluid neighbours within the
/// support radius at the last density pass ([`crate::fluid::SleepData::neighbours`]): a
/// splash droplet of a few particles. Every particle of such a droplet touches the wall it
/// landed on, so the pairwise artificial viscosity cannot damp their common bounce on the
/// wall's pressure (a free-slip wall has no viscosity of its own): it would bounce, and stay
/// Awake, for ever. The count comes from the density pass, which walks the list anyway:
/// walking it again here for every slow, pushed particle cost 5 % of the default scene's
/// time (docs/performance.md).
#[inline(always)]
fn is_droplet(neighbours: &[u8], i: usize) -> bool {
    (neighbours[i] as usize) < DROPLET_NEIGHBOURS
}
