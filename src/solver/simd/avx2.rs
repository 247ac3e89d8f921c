//! The AVX2 + FMA loops over a particle's neighbours, under the same names as the scalar
//! loops of [`super::scalar`]: eight 32-byte particle rows are loaded with aligned 256-bit loads
//! and transposed in registers (an 8x8 transpose), so that each field becomes one vector.
//! Correctly rounded `sqrt` and division only (no approximate `rsqrt`/`rcp`), so that a CPU of
//! another vendor gives the same bits on this path.

use super::super::eqs::{BETA_MAX, BoundaryView, DensitySums, Eqs};
use super::super::lists::{ChunkLists, FluidGrid, query_cell};
use crate::fluid::Row;
use crate::math::Vector;
use std::arch::x86_64::*;

/// A row far from everything, used to pad the last group of eight: its kernel weight and
/// gradient are exactly zero and every product with it is finite.
static FAR: Row = Row([1.0e18, 1.0e18, 1.0e18, 0.0, 0.0, 0.0, 0.0, 0.0]);

/// The normal of the padding rows: no normal, no projection.
static NO_NORMAL: [f32; 4] = [0.0; 4];

/// Pointers to the rows of up to eight neighbours, padded with [`FAR`].
#[inline(always)]
unsafe fn row_ptrs(base: *const Row, idx: &[u32]) -> [*const Row; 8] {
    if idx.len() == 8 {
        return std::array::from_fn(|k| unsafe { base.add(*idx.get_unchecked(k) as usize) });
    }
    let mut p = [&FAR as *const Row; 8];
    for (k, &j) in idx.iter().enumerate() {
        p[k] = unsafe { base.add(j as usize) };
    }
    p
}

/// Transposes eight rows into eight field vectors.
#[inline(always)]
unsafe fn transpose8(p: &[*const Row; 8]) -> [__m256; 8] {
    unsafe {
        let r0 = _mm256_load_ps(p[0] as *const f32);
        let r1 = _mm256_load_ps(p[1] as *const f32);
        let r2 = _mm256_load_ps(p[2] as *const f32);
        let r3 = _mm256_load_ps(p[3] as *const f32);
        let r4 = _mm256_load_ps(p[4] as *const f32);
        let r5 = _mm256_load_ps(p[5] as *const f32);
        let r6 = _mm256_load_ps(p[6] as *const f32);
        let r7 = _mm256_load_ps(p[7] as *const f32);
        let t0 = _mm256_unpacklo_ps(r0, r1);
        let t1 = _mm256_unpackhi_ps(r0, r1);
        let t2 = _mm256_unpacklo_ps(r2, r3);
        let t3 = _mm256_unpackhi_ps(r2, r3);
        let t4 = _mm256_unpacklo_ps(r4, r5);
        let t5 = _mm256_unpackhi_ps(r4, r5);
        let t6 = _mm256_unpacklo_ps(r6, r7);
        let t7 = _mm256_unpackhi_ps(r6, r7);
        let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        [
            _mm256_permute2f128_ps::<0x20>(u0, u4),
            _mm256_permute2f128_ps::<0x20>(u1, u5),
            _mm256_permute2f128_ps::<0x20>(u2, u6),
            _mm256_permute2f128_ps::<0x20>(u3, u7),
            _mm256_permute2f128_ps::<0x31>(u0, u4),
            _mm256_permute2f128_ps::<0x31>(u1, u5),
            _mm256_permute2f128_ps::<0x31>(u2, u6),
            _mm256_permute2f128_ps::<0x31>(u3, u7),
        ]
    }
}

/// Transposes the positions only.
#[inline(always)]
unsafe fn transpose_xyz(p: &[*const Row; 8]) -> [__m256; 3] {
    unsafe {
        let lo = |k: usize| _mm256_castps256_ps128(_mm256_load_ps(p[k] as *const f32));
        // rows k and k+4 share a 256-bit register: low half row k, high half row k+4
        let r0 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(0)), lo(4));
        let r1 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(1)), lo(5));
        let r2 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(2)), lo(6));
        let r3 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(3)), lo(7));
        let t0 = _mm256_unpacklo_ps(r0, r1); // x0 x1 y0 y1 | x4 x5 y4 y5
        let t1 = _mm256_unpackhi_ps(r0, r1); // z0 z1 . .   | z4 z5 . .
        let t2 = _mm256_unpacklo_ps(r2, r3);
        let t3 = _mm256_unpackhi_ps(r2, r3);
        [
            _mm256_shuffle_ps::<0x44>(t0, t2),
            _mm256_shuffle_ps::<0xEE>(t0, t2),
            _mm256_shuffle_ps::<0x44>(t1, t3),
        ]
    }
}

/// Loads the normals of up to eight boundary samples (padded with [`NO_NORMAL`]) and
/// transposes them into `[nx, ny, nz, w]` vectors.
#[inline(always)]
unsafe fn normals8(base: *const [f32; 4], idx: &[u32]) -> [__m256; 4] {
    unsafe {
        let mut p = [&NO_NORMAL as *const [f32; 4]; 8];
        for (k, &j) in idx.iter().enumerate() {
            p[k] = base.add(j as usize);
        }
        let lo = |k: usize| _mm_loadu_ps(p[k] as *const f32);
        // rows k and k+4 share a 256-bit register: low half row k, high half row k+4
        let r0 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(0)), lo(4));
        let r1 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(1)), lo(5));
        let r2 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(2)), lo(6));
        let r3 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo(3)), lo(7));
        let t0 = _mm256_unpacklo_ps(r0, r1); // x0 x1 y0 y1 | x4 x5 y4 y5
        let t1 = _mm256_unpackhi_ps(r0, r1); // z0 z1 w0 w1 | z4 z5 w4 w5
        let t2 = _mm256_unpacklo_ps(r2, r3);
        let t3 = _mm256_unpackhi_ps(r2, r3);
        [
            _mm256_shuffle_ps::<0x44>(t0, t2),
            _mm256_shuffle_ps::<0xEE>(t0, t2),
            _mm256_shuffle_ps::<0x44>(t1, t3),
            _mm256_shuffle_ps::<0xEE>(t1, t3),
        ]
    }
}

/// `(r, 1 / r)` from `r^2`, correctly rounded (`sqrt`, then a division), so that the
/// results are the same on every x86-64 CPU: the approximate `rsqrt`/`rcp` instructions
/// are not specified bit for bit and differ between vendors (docs/performance.md gives
/// their cost). `r^2` is floored at `tiny2` so that `r = 0` gives finite values.
#[inline(always)]
unsafe fn r_and_inv(r2: __m256, tiny2: __m256) -> (__m256, __m256) {
    unsafe {
        let r = _mm256_sqrt_ps(_mm256_max_ps(r2, tiny2));
        (r, _mm256_div_ps(_mm256_set1_ps(1.0), r))
    }
}

/// `1 / x`, correctly rounded (see [`r_and_inv`]).
#[inline(always)]
unsafe fn recip(x: __m256) -> __m256 {
    unsafe { _mm256_div_ps(_mm256_set1_ps(1.0), x) }
}

#[inline(always)]
unsafe fn hsum(v: __m256) -> f32 {
    unsafe {
        let lo = _mm256_castps256_ps128(v);
        let hi = _mm256_extractf128_ps::<1>(v);
        let s = _mm_add_ps(lo, hi);
        let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
        let s = _mm_add_ss(s, _mm_shuffle_ps::<0x55>(s, s));
        _mm_cvtss_f32(s)
    }
}

/// Kernel constants as vectors.
struct K {
    inv_h: __m256,
    sigma: __m256,
    sigma_inv_h: __m256,
    two: __m256,
    one: __m256,
    quarter: __m256,
    three: __m256,
    three_q: __m256,
    zero: __m256,
    tiny2: __m256,
}

impl K {
    #[inline(always)]
    unsafe fn new(eqs: &Eqs) -> Self {
        let h = eqs.kernel.h();
        unsafe {
            Self {
                inv_h: _mm256_set1_ps(eqs.kernel.inv_h()),
                sigma: _mm256_set1_ps(eqs.kernel.sigma()),
                sigma_inv_h: _mm256_set1_ps(eqs.kernel.sigma() * eqs.kernel.inv_h()),
                two: _mm256_set1_ps(2.0),
                one: _mm256_set1_ps(1.0),
                quarter: _mm256_set1_ps(0.25),
                three: _mm256_set1_ps(3.0),
                three_q: _mm256_set1_ps(0.75),
                zero: _mm256_setzero_ps(),
                tiny2: _mm256_set1_ps(1e-12 * h * h),
            }
        }
    }

    /// `dW/dr` for distances `r`.
    #[inline(always)]
    unsafe fn dw(&self, r: __m256) -> __m256 {
        unsafe {
            let q = _mm256_mul_ps(r, self.inv_h);
            let a = _mm256_max_ps(_mm256_sub_ps(self.two, q), self.zero);
            let b = _mm256_max_ps(_mm256_sub_ps(self.one, q), self.zero);
            let a2 = _mm256_mul_ps(a, a);
            let b2 = _mm256_mul_ps(b, b);
            _mm256_mul_ps(
                self.sigma_inv_h,
                _mm256_fmsub_ps(self.three, b2, _mm256_mul_ps(self.three_q, a2)),
            )
        }
    }

    #[inline(always)]
    unsafe fn w(&self, r: __m256) -> __m256 {
        unsafe {
            let q = _mm256_mul_ps(r, self.inv_h);
            let a = _mm256_max_ps(_mm256_sub_ps(self.two, q), self.zero);
            let b = _mm256_max_ps(_mm256_sub_ps(self.one, q), self.zero);
            let a2 = _mm256_mul_ps(a, a);
            let b2 = _mm256_mul_ps(b, b);
            _mm256_mul_ps(
                self.sigma,
                _mm256_fmsub_ps(_mm256_mul_ps(self.quarter, a2), a, _mm256_mul_ps(b2, b)),
            )
        }
    }
}

/// Density sums of particle at `p`: `(sum_j W_ij over fluid, sum_b psi_b W_ib, sum_j r_ij,
/// count of fluid neighbours within the support)`.
///
/// # Safety
/// AVX2 and FMA must be available; every index must be in bounds of its rows.
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn density_sums(
    eqs: &Eqs,
    rows: &[Row],
    brows: &[Row],
    fl: &[u32],
    bl: &[u32],
    p: Vector,
    want_extra: super::Extra,
) -> DensitySums {
    unsafe {
        let k = K::new(eqs);
        let px = _mm256_set1_ps(p.x);
        let py = _mm256_set1_ps(p.y);
        let pz = _mm256_set1_ps(p.z);
        let s2 = _mm256_set1_ps(eqs.support2);
        let mut wf = _mm256_setzero_ps();
        let mut sr = _mm256_setzero_ps();
        let (mut cx, mut cy, mut cz) = (k.zero, k.zero, k.zero);
        let mut cnt = 0u32;
        let want_count = want_extra != super::Extra::None;
        let want_extra = want_extra == super::Extra::All;
        for group in fl.chunks(8) {
            let ptr = row_ptrs(rows.as_ptr(), group);
            let [x, y, z] = transpose_xyz(&ptr);
            let dx = _mm256_sub_ps(px, x);
            let dy = _mm256_sub_ps(py, y);
            let dz = _mm256_sub_ps(pz, z);
            let r2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            let (r, _) = r_and_inv(r2, k.tiny2);
            wf = _mm256_add_ps(wf, k.w(r));
            if want_count {
                let inside = _mm256_cmp_ps::<_CMP_LT_OQ>(r2, s2);
                cnt += _mm256_movemask_ps(inside).count_ones();
            }
            if want_extra {
                let inside = _mm256_cmp_ps::<_CMP_LT_OQ>(r2, s2);
                sr = _mm256_add_ps(sr, _mm256_and_ps(inside, r));
                cx = _mm256_add_ps(cx, _mm256_and_ps(inside, dx));
                cy = _mm256_add_ps(cy, _mm256_and_ps(inside, dy));
                cz = _mm256_add_ps(cz, _mm256_and_ps(inside, dz));
            }
        }
        let mut wb = _mm256_setzero_ps();
        let (mut bx, mut by, mut bz, mut bpsi) = (k.zero, k.zero, k.zero, k.zero);
        for group in bl.chunks(8) {
            let ptr = row_ptrs(brows.as_ptr(), group);
            let [x, y, z, psi, ..] = transpose8(&ptr);
            let dx = _mm256_sub_ps(px, x);
            let dy = _mm256_sub_ps(py, y);
            let dz = _mm256_sub_ps(pz, z);
            let r2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            let (r, _) = r_and_inv(r2, k.tiny2);
            wb = _mm256_fmadd_ps(psi, k.w(r), wb);
            if want_extra {
                let w = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(r2, s2), psi);
                bx = _mm256_fmadd_ps(w, dx, bx);
                by = _mm256_fmadd_ps(w, dy, by);
                bz = _mm256_fmadd_ps(w, dz, bz);
                bpsi = _mm256_add_ps(bpsi, w);
            }
        }
        DensitySums {
            wf: hsum(wf),
            wb: hsum(wb),
            sum_r: hsum(sr),
            count: cnt,
            cf: Vector::new(hsum(cx), hsum(cy), hsum(cz)),
            cb: Vector::new(hsum(bx), hsum(by), hsum(bz)),
            psi: hsum(bpsi),
        }
    }
}

/// Acceleration of particle `i` from its fluid and boundary neighbours, gravity excluded
/// (see `wcsph::force_on` for the equations).
///
/// # Safety
/// AVX2 and FMA must be available; every index must be in bounds of its rows.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn force_sums(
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
    unsafe {
        let k = K::new(eqs);
        let s_p = _mm256_set1_ps(-eqs.mass / rho_i);
        let s_v = _mm256_set1_ps(0.5 * eqs.visc * eqs.mass);
        let inv_rho_i = _mm256_set1_ps(1.0 / rho_i);
        let s_bv = _mm256_set1_ps(10.0 * eqs.inv_rho0);
        let s_bv_m = _mm256_set1_ps(2.0 * eqs.inv_rho0);
        let ri = &rows[i];
        let px = _mm256_set1_ps(ri.0[0]);
        let py = _mm256_set1_ps(ri.0[1]);
        let pz = _mm256_set1_ps(ri.0[2]);
        let vx_i = _mm256_set1_ps(ri.0[4]);
        let vy_i = _mm256_set1_ps(ri.0[5]);
        let vz_i = _mm256_set1_ps(ri.0[6]);
        let pi = _mm256_set1_ps(p_i);
        let eps = _mm256_set1_ps(eqs.eps_h2);
        let rep = eqs.repulsive();
        let rep_k = _mm256_set1_ps(eqs.rep_k);
        let md_i = if rep && eqs.rep_mean {
            mean_dist[i]
        } else {
            0.0
        };
        let pi_neg = p_i < 0.0;
        let morris = eqs.morris;
        let (mut ax, mut ay, mut az) = (k.zero, k.zero, k.zero);
        for group in fl.chunks(8) {
            let ptr = row_ptrs(rows.as_ptr(), group);
            let [x, y, z, p_rho, vx, vy, vz, inv_rho] = transpose8(&ptr);
            let dx = _mm256_sub_ps(px, x);
            let dy = _mm256_sub_ps(py, y);
            let dz = _mm256_sub_ps(pz, z);
            let r2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            let (r, inv_r) = r_and_inv(r2, k.tiny2);
            let dw = k.dw(r);
            let g = _mm256_mul_ps(dw, inv_r);
            let mut cp = _mm256_fmadd_ps(pi, inv_rho, p_rho);
            if rep {
                let neg = _mm256_cmp_ps::<_CMP_LT_OQ>(p_rho, k.zero);
                let m = _mm256_movemask_ps(neg);
                if m != 0 || pi_neg {
                    let inv_w = if eqs.rep_mean {
                        let mut md = [0.0f32; 8];
                        for (l, &j) in group.iter().enumerate() {
                            let dr = 0.5 * (md_i + mean_dist[j as usize]);
                            md[l] = eqs.inv_w_ref(dr);
                        }
                        _mm256_loadu_ps(md.as_ptr())
                    } else {
                        _mm256_set1_ps(eqs.inv_w_rest)
                    };
                    let f = _mm256_mul_ps(k.w(r), inv_w);
                    let f2 = _mm256_mul_ps(f, f);
                    let f4 = _mm256_mul_ps(f2, f2);
                    // eq 4 for the non-negative pressures, eq 7 for the negative ones
                    let pos = _mm256_fmadd_ps(
                        _mm256_max_ps(pi, k.zero),
                        inv_rho,
                        _mm256_max_ps(p_rho, k.zero),
                    );
                    let neg = _mm256_fmadd_ps(
                        _mm256_min_ps(pi, k.zero),
                        inv_rho,
                        _mm256_min_ps(p_rho, k.zero),
                    );
                    let c_rep = _mm256_fnmadd_ps(_mm256_mul_ps(rep_k, f4), neg, pos);
                    let sel = if pi_neg {
                        _mm256_castsi256_ps(_mm256_set1_epi32(-1))
                    } else {
                        neg
                    };
                    cp = _mm256_blendv_ps(cp, c_rep, sel);
                }
            }
            let vdx = _mm256_sub_ps(vx_i, vx);
            let vdy = _mm256_sub_ps(vy_i, vy);
            let vdz = _mm256_sub_ps(vz_i, vz);
            if morris {
                // Morris et al. (1997): along v_ij, weighted by r^2 / (r^2 + eps)
                let cv = _mm256_mul_ps(
                    _mm256_mul_ps(_mm256_add_ps(inv_rho_i, inv_rho), r2),
                    recip(_mm256_add_ps(r2, eps)),
                );
                let c = _mm256_mul_ps(_mm256_mul_ps(cp, s_p), g);
                let cm = _mm256_mul_ps(_mm256_mul_ps(cv, s_v), g);
                ax = _mm256_fmadd_ps(dx, c, _mm256_fmadd_ps(vdx, cm, ax));
                ay = _mm256_fmadd_ps(dy, c, _mm256_fmadd_ps(vdy, cm, ay));
                az = _mm256_fmadd_ps(dz, c, _mm256_fmadd_ps(vdz, cm, az));
                continue;
            }
            let vd = _mm256_fmadd_ps(vdx, dx, _mm256_fmadd_ps(vdy, dy, _mm256_mul_ps(vdz, dz)));
            let cv = _mm256_mul_ps(
                _mm256_mul_ps(_mm256_add_ps(inv_rho_i, inv_rho), vd),
                recip(_mm256_add_ps(r2, eps)),
            );
            let c = _mm256_mul_ps(_mm256_fmadd_ps(cp, s_p, _mm256_mul_ps(cv, s_v)), g);
            ax = _mm256_fmadd_ps(dx, c, ax);
            ay = _mm256_fmadd_ps(dy, c, ay);
            az = _mm256_fmadd_ps(dz, c, az);
        }
        // boundary
        let p_term = p_i / (rho_i * rho_i);
        let mut cpb = _mm256_set1_ps(p_term);
        if rep && pi_neg {
            // eq 7 against the boundary: |p_i| / rho_i^2 * k * f^4, computed per lane below
            cpb = _mm256_set1_ps(p_term.abs() * eqs.rep_k);
        }
        let inv_w_b = if eqs.rep_mean {
            eqs.inv_w_ref(md_i)
        } else {
            eqs.inv_w_rest
        };
        let inv_w_b = _mm256_set1_ps(inv_w_b);
        let (brows, bnormal) = (bview.rows, bview.normals);
        let beta_lim = _mm256_set1_ps(1.0 / (BETA_MAX - 1.0));
        let tiny_len = _mm256_set1_ps(eqs.tiny_len);
        let one = _mm256_set1_ps(1.0);
        for group in bl.chunks(8) {
            let ptr = row_ptrs(brows.as_ptr(), group);
            let [x, y, z, psi, vx, vy, vz, nu_b] = transpose8(&ptr);
            let [nx, ny, nz, nw] = normals8(bnormal.as_ptr(), group);
            let dx = _mm256_sub_ps(px, x);
            let dy = _mm256_sub_ps(py, y);
            let dz = _mm256_sub_ps(pz, z);
            let r2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
            let (r, inv_r) = r_and_inv(r2, k.tiny2);
            let dw = k.dw(r);
            let g = _mm256_mul_ps(dw, inv_r);
            let mut c = _mm256_mul_ps(psi, cpb);
            if rep && pi_neg {
                let f = _mm256_mul_ps(k.w(r), inv_w_b);
                let f2 = _mm256_mul_ps(f, f);
                c = _mm256_mul_ps(c, _mm256_mul_ps(f2, f2));
            }
            let vdx = _mm256_sub_ps(vx_i, vx);
            let vdy = _mm256_sub_ps(vy_i, vy);
            let vdz = _mm256_sub_ps(vz_i, vz);
            let dn = _mm256_fmadd_ps(dx, nx, _mm256_fmadd_ps(dy, ny, _mm256_mul_ps(dz, nz)));
            if morris {
                // the mirrored no-slip velocity (see `wcsph::mirror_factor`)
                let mut dep = [0.0f32; 8];
                for (l, &b) in group.iter().enumerate() {
                    dep[l] = *bview.depths.get_unchecked(b as usize);
                }
                let dep = _mm256_loadu_ps(dep.as_ptr());
                let adn = _mm256_andnot_ps(_mm256_set1_ps(-0.0), dn);
                let den = _mm256_max_ps(
                    _mm256_max_ps(_mm256_sub_ps(adn, dep), _mm256_mul_ps(dep, beta_lim)),
                    tiny_len,
                );
                let beta = _mm256_add_ps(one, _mm256_div_ps(dep, den));
                // friction in the fluid-fluid form of Morris et al. (1997), along v_ib
                let cv = _mm256_mul_ps(
                    _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(beta, nu_b), psi), r2),
                    recip(_mm256_add_ps(r2, eps)),
                );
                let cm = _mm256_mul_ps(_mm256_mul_ps(cv, s_bv_m), g);
                let cb = _mm256_mul_ps(c, g);
                ax = _mm256_fmadd_ps(vdx, cm, _mm256_fnmadd_ps(dx, cb, ax));
                ay = _mm256_fmadd_ps(vdy, cm, _mm256_fnmadd_ps(dy, cb, ay));
                az = _mm256_fmadd_ps(vdz, cm, _mm256_fnmadd_ps(dz, cb, az));
            } else {
                let vd = _mm256_fmadd_ps(vdx, dx, _mm256_fmadd_ps(vdy, dy, _mm256_mul_ps(vdz, dz)));
                let cv = _mm256_mul_ps(
                    _mm256_mul_ps(_mm256_mul_ps(nu_b, psi), vd),
                    recip(_mm256_add_ps(r2, eps)),
                );
                // -c (pressure) + s_bv cv (friction)
                let cb = _mm256_mul_ps(_mm256_fmsub_ps(cv, s_bv, c), g);
                ax = _mm256_fmadd_ps(dx, cb, ax);
                ay = _mm256_fmadd_ps(dy, cb, ay);
                az = _mm256_fmadd_ps(dz, cb, az);
            }
            // + c g w (d - (d . n) n): the pressure projected on the normal (w = 1)
            let cw = _mm256_mul_ps(_mm256_mul_ps(c, g), nw);
            ax = _mm256_fmadd_ps(_mm256_fnmadd_ps(dn, nx, dx), cw, ax);
            ay = _mm256_fmadd_ps(_mm256_fnmadd_ps(dn, ny, dy), cw, ay);
            az = _mm256_fmadd_ps(_mm256_fnmadd_ps(dn, nz, dz), cw, az);
        }
        Vector::new(hsum(ax), hsum(ay), hsum(az))
    }
}

/// Candidate neighbours of one cell, transposed, padded to a multiple of eight.
#[derive(Default)]
struct Candidates {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    idx: Vec<u32>,
    /// Real candidates; the lanes from here to the next multiple of eight are [`FAR`] padding.
    count: usize,
}

impl Candidates {
    /// Gathers the rows of `grid` in the box `lo..hi`, transposed, eight at a time.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fill(
        &mut self,
        rows: &[Row],
        grid: &crate::grid::UniformGrid,
        lo: Vector,
        hi: Vector,
    ) {
        let g = [FluidGrid { grid, offset: 0 }];
        unsafe { self.fill_from(rows, &g, lo, hi) }
    }

    /// Gathers the rows binned in `grids` in the box `lo..hi`, transposed, eight at a time.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn fill_from(&mut self, rows: &[Row], grids: &[FluidGrid], lo: Vector, hi: Vector) {
        let mut total = 0usize;
        for g in grids {
            g.grid.for_each_span_in_box(lo, hi, |a, b| total += b - a);
        }
        let cap = total + 16;
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            v.clear();
            v.reserve(cap);
        }
        self.idx.clear();
        self.idx.reserve(cap);
        let (px, py, pz, pi) = (
            self.x.as_mut_ptr(),
            self.y.as_mut_ptr(),
            self.z.as_mut_ptr(),
            self.idx.as_mut_ptr(),
        );
        let base = rows.as_ptr();
        let len = rows.len();
        let mut n = 0usize;
        for g in grids {
            let off = g.offset;
            g.grid.for_each_span_in_box(lo, hi, |a, b| unsafe {
                let (a, b) = (a + off, b + off);
                let mut j = a;
                while j < b {
                    // whole groups of eight rows load directly; the last one pads with FAR
                    let ptr: [*const Row; 8] = if j + 8 <= len {
                        std::array::from_fn(|l| base.add(j + l))
                    } else {
                        std::array::from_fn(|l| {
                            if j + l < len {
                                base.add(j + l)
                            } else {
                                &FAR as *const Row
                            }
                        })
                    };
                    let [x, y, z] = transpose_xyz(&ptr);
                    _mm256_storeu_ps(px.add(n), x);
                    _mm256_storeu_ps(py.add(n), y);
                    _mm256_storeu_ps(pz.add(n), z);
                    let ids = _mm256_add_epi32(
                        _mm256_set1_epi32(j as i32),
                        _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
                    );
                    _mm256_storeu_si256(pi.add(n) as *mut __m256i, ids);
                    let k = (b - j).min(8);
                    n += k;
                    j += k;
                }
            });
        }
        // pad to a multiple of eight with FAR
        self.count = n;
        let padded = n.div_ceil(8) * 8;
        for k in n..padded {
            unsafe {
                *px.add(k) = FAR.0[0];
                *py.add(k) = FAR.0[1];
                *pz.add(k) = FAR.0[2];
                *pi.add(k) = u32::MAX;
            }
        }
        unsafe {
            self.x.set_len(padded);
            self.y.set_len(padded);
            self.z.set_len(padded);
            self.idx.set_len(padded);
        }
    }

    /// Appends the candidates closer than `sqrt(r2)` to `p`, then removes index `skip`
    /// (the particle itself) if it was among them.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn collect(&self, p: Vector, r2: f32, skip: u32, out: &mut Vec<u32>) {
        let first = out.len();
        let n = self.x.len();
        out.reserve(n + 8);
        unsafe {
            let px = _mm256_set1_ps(p.x);
            let py = _mm256_set1_ps(p.y);
            let pz = _mm256_set1_ps(p.z);
            let lim = _mm256_set1_ps(r2);
            let (xs, ys, zs, is) = (
                self.x.as_ptr(),
                self.y.as_ptr(),
                self.z.as_ptr(),
                self.idx.as_ptr(),
            );
            let dst = out.as_mut_ptr();
            let mut len = first;
            let mut j = 0;
            while j < n {
                let dx = _mm256_sub_ps(px, _mm256_loadu_ps(xs.add(j)));
                let dy = _mm256_sub_ps(py, _mm256_loadu_ps(ys.add(j)));
                let dz = _mm256_sub_ps(pz, _mm256_loadu_ps(zs.add(j)));
                let d2 = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
                let mut m = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(d2, lim)) as usize;
                if j + 8 > self.count {
                    // never a padding lane, however large the radius
                    m &= (1usize << (self.count - j)) - 1;
                }
                // branch-free compaction: move the selected lanes' indices to the front
                let ids = _mm256_loadu_si256(is.add(j) as *const __m256i);
                let perm = _mm256_loadu_si256(COMPACT[m].as_ptr() as *const __m256i);
                let packed = _mm256_permutevar8x32_epi32(ids, perm);
                _mm256_storeu_si256(dst.add(len) as *mut __m256i, packed);
                len += m.count_ones() as usize;
                j += 8;
            }
            out.set_len(len);
        }
        if skip != u32::MAX
            && let Some(k) = out[first..].iter().position(|&k| k == skip)
        {
            out.remove(first + k);
        }
    }
}

/// `COMPACT[m]` lists the set lanes of the 8-bit mask `m` first, in increasing order.
static COMPACT: [[u32; 8]; 256] = {
    let mut t = [[0u32; 8]; 256];
    let mut m = 0;
    while m < 256 {
        let mut n = 0;
        let mut l = 0;
        while l < 8 {
            if m >> l & 1 == 1 {
                t[m][n] = l as u32;
                n += 1;
            }
            l += 1;
        }
        m += 1;
    }
    t
};

thread_local! {
    static CANDIDATES: std::cell::RefCell<(Candidates, Candidates)> =
        std::cell::RefCell::new(Default::default());
}

/// Builds the neighbour lists of the particles `ids` (see `NeighborLists::build`).
/// Consecutive particles in one cell of the query lattice share their candidates: the points
/// of the cell's box grown by the radius (and the drift margin), gathered once and
/// transposed.
///
/// # Safety
/// AVX2 and FMA must be available.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn build_lists(
    ids: &[u32],
    rows: &[Row],
    grids: &[FluidGrid],
    brows: &[Row],
    bgrid: &crate::grid::UniformGrid,
    radius: f32,
    margin: f32,
    lists: &mut ChunkLists,
) {
    let r2 = radius * radius;
    CANDIDATES.with_borrow_mut(|(fc, bc)| {
        let out = &mut lists.idx;
        let mut k = 0;
        while k < ids.len() {
            let slot = ids[k] as usize;
            let p = rows[slot].pos();
            let (cell, lo, hi) = query_cell(grids, slot, p);
            let grow = Vector::splat(radius + margin);
            let (lo, hi) = (lo - grow, hi + grow);
            unsafe {
                fc.fill_from(rows, grids, lo, hi);
                bc.fill(brows, bgrid, lo, hi);
            }
            while k < ids.len() {
                let i = ids[k];
                let p = rows[i as usize].pos();
                if query_cell(grids, i as usize, p).0 != cell {
                    break;
                }
                unsafe {
                    fc.collect(p, r2, i, out);
                    lists.off.push(out.len() as u32);
                    bc.collect(p, r2, u32::MAX, out);
                    lists.off.push(out.len() as u32);
                }
                k += 1;
            }
        }
    });
}
