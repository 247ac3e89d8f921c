//! Boundaries: surfaces the fluid feels, represented by sampled boundary particles
//! (Akinci et al. 2012).
//!
//! A [`BoundarySamples`] is a set of points in an object's local frame with their Akinci volumes
//! `V_b = 1 / sum_k W_bk` (sum over the samples of the same object, itself included). In the
//! fluid's equations a sample acts with `psi_b = rho0 V_b`: density `psi_b W_ib`, pressure force
//! `-psi_b (p_i / rho_i^2) grad W_ib`, and friction through the viscosity term with the sample's
//! velocity and volume `V_b`.
//!
//! Samples are placed half a spacing inside the solid, behind the surface the fluid touches, so
//! that fluid particles, which settle about one spacing from the samples, fill the volume up to
//! the surface (the first layer of a fluid block sits half a spacing from its faces).

mod samples;
mod tank;

pub use samples::BoundarySamples;
pub use tank::box_tank_samples;
