//! The [`FluidWorld`]'s open boundaries (inflows and outflows, [`crate::open_boundary`]): adding,
//! removing and reading them, and the two things a substep does with them — prescribing the
//! buffers' velocities after the forces, and feeding in and letting out fluid at its end.

use super::FluidWorld;
use crate::error::{SphError, SphResult};
use crate::fluid::ParticleState;
use crate::handles::OpenBoundaryHandle;
use crate::math::Vector;
use crate::open_boundary::{OpenBoundary, OpenBoundaryCounts, OpenBoundaryKind};
use crate::world::ParticleId;

/// One open boundary as the world keeps it.
#[derive(Debug, Clone)]
pub(super) struct OpenState {
    pub(super) spec: OpenBoundary,
    /// Buffer depth in whole spacings times the spacing, m.
    depth: f32,
    /// A layer's (`up`, side) offsets.
    layer: Vec<(f32, f32)>,
    /// Inflow: how far the newest layer has moved from the back of the buffer, in `[0, s)`.
    pub(super) phase: f64,
    pub(super) counts: OpenBoundaryCounts,
}

impl OpenState {
    /// The newest layer's points at `x` (along the flow from the opening).
    fn layer_points(&self, x: f32, out: &mut Vec<Vector>) {
        let b = &self.spec;
        let side = b.side();
        out.extend(
            self.layer
                .iter()
                .map(|&(y, z)| b.center + b.direction * x + b.up * y + side * z),
        );
    }
}

/// What the open boundaries did in a substep.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct OpenFlow {
    pub(super) added: usize,
    pub(super) removed: usize,
}

impl FluidWorld {
    /// Adds an inflow or outflow ([`crate::OpenBoundaryBuilder`]). An inflow's buffer is filled
    /// at once with fluid at its velocity (on the fluid's square lattice, `depth` deep). Errors
    /// name the field (`open_boundary.half_width`, ...) and add nothing.
    pub fn add_open_boundary(&mut self, boundary: OpenBoundary) -> SphResult<OpenBoundaryHandle> {
        let s = self.fluid.spacing;
        let support = self.kernel.support();
        boundary.validate("open_boundary", s, support)?;
        let n = boundary.layers(s, support);
        let mut state = OpenState {
            spec: boundary,
            depth: n as f32 * s,
            layer: match boundary.kind {
                OpenBoundaryKind::Inflow { .. } => boundary.layer_offsets(s),
                OpenBoundaryKind::Outflow => Vec::new(),
            },
            phase: 0.5 * s as f64,
            counts: OpenBoundaryCounts::default(),
        };
        if let OpenBoundaryKind::Inflow { speed } = boundary.kind {
            let mut points = Vec::with_capacity(n * state.layer.len());
            for j in 0..n {
                let x = -state.depth + (j as f32 + 0.5) * s;
                state.layer_points(x, &mut points);
            }
            let v = boundary.direction * speed;
            self.add_particles(&points, |_| v)?;
            state.counts.added = points.len() as u64;
        }
        self.open.push(Some(state));
        Ok(OpenBoundaryHandle::from_index(self.open.len() - 1))
    }

    /// Removes an open boundary: the fluid in its buffer stays as free fluid.
    pub fn remove_open_boundary(&mut self, handle: OpenBoundaryHandle) -> SphResult<()> {
        match self.open.get_mut(handle.index()) {
            Some(slot @ Some(_)) => {
                *slot = None;
                Ok(())
            }
            _ => Err(SphError::invalid(
                "open_boundary",
                format!("unknown handle {handle:?}"),
            )),
        }
    }

    /// The open boundary's description, if it exists.
    pub fn open_boundary(&self, handle: OpenBoundaryHandle) -> Option<&OpenBoundary> {
        self.open.get(handle.index())?.as_ref().map(|o| &o.spec)
    }

    /// How many particles the open boundary has added or removed since it was added.
    pub fn open_boundary_counts(&self, handle: OpenBoundaryHandle) -> Option<OpenBoundaryCounts> {
        self.open.get(handle.index())?.as_ref().map(|o| o.counts)
    }

    /// After the forces: the Awake members in an inflow's buffer get its velocity, those in an
    /// outflow's buffer the mean velocity of the fluid arriving at its opening (their own when
    /// none arrives); both lose their acceleration.
    pub(super) fn prescribe_open_buffers(&mut self) {
        if self.open.is_empty() {
            return;
        }
        let s = self.fluid.spacing;
        let awake = ParticleState::Awake as u8;
        let p = &mut self.particles;
        for o in self.open.iter().flatten() {
            let b = &o.spec;
            let (lo, hi) = match b.kind {
                // a spacing of slack behind the newest layer
                OpenBoundaryKind::Inflow { .. } => (-o.depth - s, 0.0),
                OpenBoundaryKind::Outflow => (0.0, o.depth),
            };
            let velocity = match b.kind {
                OpenBoundaryKind::Inflow { speed } => Some(b.direction * speed),
                OpenBoundaryKind::Outflow => {
                    // zero gradient: the buffer moves as the fluid arriving at the opening (the
                    // mean over the Awake members within a support upstream, in the opening)
                    let support = self.kernel.support();
                    let (mut sum, mut n) = ([0.0f64; 3], 0usize);
                    for &i in &self.active.slots {
                        let i = i as usize;
                        if p.state[i] != awake {
                            continue;
                        }
                        let l = b.local(p.rows[i].pos());
                        if l.x >= -support && l.x < 0.0 && b.in_rectangle(l) {
                            let v = p.rows[i].vel();
                            sum[0] += v.x as f64;
                            sum[1] += v.y as f64;
                            sum[2] += v.z as f64;
                            n += 1;
                        }
                    }
                    (n > 0).then(|| {
                        let n = n as f64;
                        Vector::new(
                            (sum[0] / n) as f32,
                            (sum[1] / n) as f32,
                            (sum[2] / n) as f32,
                        )
                    })
                }
            };
            for &i in &self.active.slots {
                let i = i as usize;
                if p.state[i] != awake {
                    continue;
                }
                let l = b.local(p.rows[i].pos());
                if l.x < lo || l.x >= hi || !b.in_rectangle(l) {
                    continue;
                }
                p.acc[i] = Vector::ZERO;
                if let Some(v) = velocity {
                    p.rows[i].set_vel(v);
                }
            }
        }
    }

    /// At the end of a substep of `dt`: each inflow adds the layers its buffer has made room
    /// for, each outflow removes the fluid past its buffer's far face.
    pub(super) fn open_flow_stage(&mut self, dt: f32) -> SphResult<OpenFlow> {
        if self.open.is_empty() {
            return Ok(OpenFlow::default());
        }
        let mut open = std::mem::take(&mut self.open);
        let r = self.open_flow(&mut open, dt);
        self.open = open;
        r
    }

    fn open_flow(&mut self, open: &mut [Option<OpenState>], dt: f32) -> SphResult<OpenFlow> {
        let mut flow = OpenFlow::default();
        let s = self.fluid.spacing;
        let mut points = Vec::new();
        let mut ids = Vec::new();
        for o in open.iter_mut().flatten() {
            match o.spec.kind {
                OpenBoundaryKind::Inflow { speed } => {
                    points.clear();
                    o.phase += speed as f64 * dt as f64;
                    while o.phase >= s as f64 {
                        o.phase -= s as f64;
                        o.layer_points(-o.depth + o.phase as f32, &mut points);
                    }
                    if !points.is_empty() {
                        let v = o.spec.direction * speed;
                        o.counts.added += points.len() as u64;
                        flow.added += points.len();
                        self.add_particles(&points, |_| v)?;
                    }
                }
                OpenBoundaryKind::Outflow => {
                    let p = &self.particles;
                    let awake = ParticleState::Awake as u8;
                    ids.clear();
                    ids.extend(
                        self.active
                            .slots
                            .iter()
                            .map(|&i| i as usize)
                            .filter(|&i| p.state[i] == awake)
                            .filter(|&i| {
                                let l = o.spec.local(p.rows[i].pos());
                                l.x >= o.depth && o.spec.in_rectangle(l)
                            })
                            .map(|i| ParticleId::from_raw(p.id[i])),
                    );
                    if !ids.is_empty() {
                        o.counts.removed += ids.len() as u64;
                        flow.removed += ids.len();
                        self.remove_particles(&ids)?;
                    }
                }
            }
        }
        Ok(flow)
    }
}
