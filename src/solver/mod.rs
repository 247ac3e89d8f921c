//! The WCSPH solver: neighbour lists, density and pressure, forces, time step, integration.

pub(crate) mod neighbors;
pub(crate) mod simd;
pub(crate) mod timestep;
pub(crate) mod wcsph;

/// Name of the instruction set the neighbour loops run with on this machine.
pub(crate) fn simd_name() -> &'static str {
    if simd::avx2() { "avx2+fma" } else { "scalar" }
}
