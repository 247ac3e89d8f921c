//! The loops over a particle's neighbours (density sums, force sums, neighbour lists), in a
//! portable scalar version ([`scalar`]) and an AVX2 + FMA version (`avx2`, x86-64 only), under
//! the same names; the functions here are the one place that chooses between them.
//!
//! The AVX2 path runs where the CPU has AVX2 and FMA (checked once with
//! `is_x86_feature_detected!`), the solver's mode is [`crate::SimdMode::Auto`], and the
//! environment variable `SLEEPY_SPH_NO_SIMD` is not set (any value turns it off for the whole
//! process, e.g. to run the test suite on the scalar path). The two paths compute the same
//! equations but round differently (the AVX2 path fuses multiply-adds and sums in eight lanes),
//! so runs compare bit for bit only on the same path (`tests/simd.rs` compares them).

#[cfg(target_arch = "x86_64")]
mod avx2;
pub(crate) mod scalar;

use super::eqs::{BoundaryView, DensitySums, Eqs};
use super::lists::{ChunkLists, FluidGrid};
use crate::fluid::Row;
use crate::grid::UniformGrid;
use crate::math::Vector;

/// Whether the AVX2 path can run on this machine: AVX2 and FMA present and
/// `SLEEPY_SPH_NO_SIMD` unset (checked once).
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::OnceLock;
        static HAS: OnceLock<bool> = OnceLock::new();
        *HAS.get_or_init(|| {
            std::env::var_os("SLEEPY_SPH_NO_SIMD").is_none()
                && is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("fma")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Which sums of [`density_sums`] beyond the kernel sums are wanted (the scalar loops compute
/// them all anyway).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Extra {
    /// The kernel sums only.
    None,
    /// Also the count of fluid neighbours within the support.
    Count,
    /// Also the count, the distance sum and the centroid sums.
    All,
}

/// Density sums of the particle at `p` over its fluid neighbours `fl` and boundary samples
/// `bl` (the count, distance and centroid sums as `want_extra` says).
#[inline(always)]
pub(crate) fn density_sums(
    eqs: &Eqs,
    rows: &[Row],
    brows: &[Row],
    fl: &[u32],
    bl: &[u32],
    p: Vector,
    want_extra: Extra,
) -> DensitySums {
    #[cfg(target_arch = "x86_64")]
    if eqs.simd {
        // SAFETY: `eqs.simd` is set only where `avx2()` holds; list indices are in bounds.
        return unsafe { avx2::density_sums(eqs, rows, brows, fl, bl, p, want_extra) };
    }
    scalar::density_sums(eqs, rows, brows, fl, bl, p, want_extra)
}

/// Acceleration of particle `i` (pressure `p_i`, density `rho_i`) from its fluid neighbours
/// `fl` and boundary samples `bl`, gravity excluded.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn force_sums(
    eqs: &Eqs,
    rows: &[Row],
    bview: BoundaryView,
    mean_dist: &[f32],
    fl: &[u32],
    bl: &[u32],
    i: usize,
    p_i: f32,
    rho_i: f32,
) -> Vector {
    #[cfg(target_arch = "x86_64")]
    if eqs.simd {
        // SAFETY: `eqs.simd` is set only where `avx2()` holds; list indices are in bounds.
        return unsafe { avx2::force_sums(eqs, rows, bview, mean_dist, fl, bl, i, p_i, rho_i) };
    }
    scalar::force_sums(eqs, rows, bview, mean_dist, fl, bl, i, p_i, rho_i)
}

/// Neighbour lists of the particles `ids` into `lists` (see `NeighborLists::build`), on the
/// AVX2 path if `simd`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_lists(
    simd: bool,
    ids: &[u32],
    rows: &[Row],
    grids: &[FluidGrid],
    brows: &[Row],
    bgrid: &UniformGrid,
    radius: f32,
    margin: f32,
    lists: &mut ChunkLists,
) {
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` is set only where `avx2()` holds.
        return unsafe { avx2::build_lists(ids, rows, grids, brows, bgrid, radius, margin, lists) };
    }
    let _ = simd;
    scalar::build_lists(ids, rows, grids, brows, bgrid, radius, margin, lists)
}
