//! The x86_64 tiles: AVX-512 (12 rows × 32 columns, 24 of the 32 vector registers as accumulators) and AVX2 + FMA
//! (6 × 16, 12 of 16). Each is [`super::portable`]'s arithmetic in vector lanes: per element one fused
//! multiply-add chain over its k in order, then α·acc + β·c or a store or an add (explicit intrinsics, so
//! nothing is reassociated or contracted).

use super::End;
use std::arch::x86_64::*;

// The two tiles below are one algorithm written twice on purpose: one tile generic over a trait of lane
// operations gave the same bits and the same AVX-512 speed, but its AVX2 build ran (a) of `rpl-train bench` in
// 0.64-0.65 s against 0.44-0.58 s for this one (Skylake-SP Xeon, three interleaved runs, 2026-12-17).

pub const NR512: usize = 32;
pub const MR512: usize = 12;
pub const NR256: usize = 16;
pub const MR256: usize = 6;

/// Dispatch over the rows of a remainder tile (1..=12) to the tile compiled for exactly that many rows.
macro_rules! by_rows {
    ($rows:expr, $tile:ident, $($arg:expr),*) => {
        match $rows {
            1 => $tile::<1>($($arg),*),
            2 => $tile::<2>($($arg),*),
            3 => $tile::<3>($($arg),*),
            4 => $tile::<4>($($arg),*),
            5 => $tile::<5>($($arg),*),
            6 => $tile::<6>($($arg),*),
            7 => $tile::<7>($($arg),*),
            8 => $tile::<8>($($arg),*),
            9 => $tile::<9>($($arg),*),
            10 => $tile::<10>($($arg),*),
            11 => $tile::<11>($($arg),*),
            _ => $tile::<12>($($arg),*),
        }
    };
}

/// One tile of `MR` rows: A element (i, l) at `a[i·ars + l·acs]`, B's packed rows of 32 at `b`, the first
/// `cols` columns valid.
///
/// # Safety
/// The CPU has AVX-512F (the caller is compiled for it); the pointers cover the tile as described.
#[inline(always)]
unsafe fn tile512<const MR: usize>(
    k: usize,
    a: *const f32,
    ars: isize,
    acs: isize,
    b: *const f32,
    cols: usize,
    end: End,
) {
    let m0: __mmask16 = if cols >= 16 {
        0xffff
    } else {
        ((1u32 << cols) - 1) as u16
    };
    let m1: __mmask16 = if cols >= 32 {
        0xffff
    } else if cols > 16 {
        ((1u32 << (cols - 16)) - 1) as u16
    } else {
        0
    };
    let mut acc0 = [_mm512_setzero_ps(); MR];
    let mut acc1 = [_mm512_setzero_ps(); MR];
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let b0 = _mm512_loadu_ps(bp);
        let b1 = _mm512_loadu_ps(bp.add(16));
        for i in 0..MR {
            let av = _mm512_set1_ps(*ap.offset(i as isize * ars));
            acc0[i] = _mm512_fmadd_ps(av, b0, acc0[i]);
            acc1[i] = _mm512_fmadd_ps(av, b1, acc1[i]);
        }
        bp = bp.add(NR512);
        ap = ap.offset(acs);
    }
    match end {
        End::Store(p) => {
            for i in 0..MR {
                _mm512_storeu_ps(p.add(i * NR512), acc0[i]);
                _mm512_storeu_ps(p.add(i * NR512 + 16), acc1[i]);
            }
        }
        End::Add(p) => {
            for i in 0..MR {
                _mm512_storeu_ps(
                    p.add(i * NR512),
                    _mm512_add_ps(_mm512_loadu_ps(p.add(i * NR512)), acc0[i]),
                );
                _mm512_storeu_ps(
                    p.add(i * NR512 + 16),
                    _mm512_add_ps(_mm512_loadu_ps(p.add(i * NR512 + 16)), acc1[i]),
                );
            }
        }
        End::Write { c, rs, alpha, beta } => {
            let (va, vb) = (_mm512_set1_ps(alpha), _mm512_set1_ps(beta));
            for i in 0..MR {
                let cp = c.offset(i as isize * rs);
                let mut r0 = _mm512_mul_ps(va, acc0[i]);
                let mut r1 = _mm512_mul_ps(va, acc1[i]);
                if beta != 0.0 {
                    r0 = _mm512_add_ps(r0, _mm512_mul_ps(vb, _mm512_maskz_loadu_ps(m0, cp)));
                    r1 = _mm512_add_ps(r1, _mm512_mul_ps(vb, _mm512_maskz_loadu_ps(m1, cp.add(16))));
                }
                _mm512_mask_storeu_ps(cp, m0, r0);
                _mm512_mask_storeu_ps(cp.add(16), m1, r1);
            }
        }
    }
}

/// The AVX2 tile of `MR` rows and 16 columns (as [`tile512`]).
///
/// # Safety
/// The CPU has AVX2 and FMA; the pointers cover the tile.
#[inline(always)]
unsafe fn tile256<const MR: usize>(
    k: usize,
    a: *const f32,
    ars: isize,
    acs: isize,
    b: *const f32,
    cols: usize,
    end: End,
) {
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let m0 = _mm256_cmpgt_epi32(_mm256_set1_epi32(cols as i32), lanes);
    let m1 = _mm256_cmpgt_epi32(_mm256_set1_epi32(cols as i32 - 8), lanes);
    let mut acc0 = [_mm256_setzero_ps(); MR];
    let mut acc1 = [_mm256_setzero_ps(); MR];
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let b0 = _mm256_loadu_ps(bp);
        let b1 = _mm256_loadu_ps(bp.add(8));
        for i in 0..MR {
            let av = _mm256_set1_ps(*ap.offset(i as isize * ars));
            acc0[i] = _mm256_fmadd_ps(av, b0, acc0[i]);
            acc1[i] = _mm256_fmadd_ps(av, b1, acc1[i]);
        }
        bp = bp.add(NR256);
        ap = ap.offset(acs);
    }
    match end {
        End::Store(p) => {
            for i in 0..MR {
                _mm256_storeu_ps(p.add(i * NR256), acc0[i]);
                _mm256_storeu_ps(p.add(i * NR256 + 8), acc1[i]);
            }
        }
        End::Add(p) => {
            for i in 0..MR {
                _mm256_storeu_ps(
                    p.add(i * NR256),
                    _mm256_add_ps(_mm256_loadu_ps(p.add(i * NR256)), acc0[i]),
                );
                _mm256_storeu_ps(
                    p.add(i * NR256 + 8),
                    _mm256_add_ps(_mm256_loadu_ps(p.add(i * NR256 + 8)), acc1[i]),
                );
            }
        }
        End::Write { c, rs, alpha, beta } => {
            let (va, vb) = (_mm256_set1_ps(alpha), _mm256_set1_ps(beta));
            // A whole tile's width with plain loads and stores: masked 256-bit stores are slow on AMD cores
            // (microcoded on AMD's Jaguar, LLVM review D66801). On the AMD EPYC (Zen 3) of 2026-12-17, 43% of
            // this function's samples fell outside its 6-row inner loop (10% on the masked moves themselves),
            // 18% after; plain stores ran the trainer's 27 → 256 and 64 → 256 layers 33% and 44% faster
            // (`cargo bench -p rpl-train --bench gemm_shapes`).
            let whole = cols >= NR256;
            for i in 0..MR {
                let cp = c.offset(i as isize * rs);
                let mut r0 = _mm256_mul_ps(va, acc0[i]);
                let mut r1 = _mm256_mul_ps(va, acc1[i]);
                if whole {
                    if beta != 0.0 {
                        r0 = _mm256_add_ps(r0, _mm256_mul_ps(vb, _mm256_loadu_ps(cp)));
                        r1 = _mm256_add_ps(r1, _mm256_mul_ps(vb, _mm256_loadu_ps(cp.add(8))));
                    }
                    _mm256_storeu_ps(cp, r0);
                    _mm256_storeu_ps(cp.add(8), r1);
                } else {
                    if beta != 0.0 {
                        r0 = _mm256_add_ps(r0, _mm256_mul_ps(vb, _mm256_maskload_ps(cp, m0)));
                        r1 = _mm256_add_ps(r1, _mm256_mul_ps(vb, _mm256_maskload_ps(cp.add(8), m1)));
                    }
                    _mm256_maskstore_ps(cp, m0, r0);
                    _mm256_maskstore_ps(cp.add(8), m1, r1);
                }
            }
        }
    }
}

/// Every tile of one panel, rows 0..m, with AVX-512.
///
/// # Safety
/// The CPU has AVX-512F; `super::Sweep`'s pointers cover m rows.
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)] // a tile's operands, one register each
pub unsafe fn sweep512(
    m: usize,
    k: usize,
    a: *const f32,
    ars: isize,
    acs: isize,
    b: *const f32,
    cols: usize,
    s: super::Sweep,
) {
    let mut i = 0;
    while i < m {
        let rows = MR512.min(m - i);
        let end = s.at(i, NR512);
        let ap = a.offset(i as isize * ars);
        by_rows!(rows, tile512, k, ap, ars, acs, b, cols, end);
        i += rows;
    }
}

/// Every tile of one panel with AVX2 + FMA.
///
/// # Safety
/// The CPU has AVX2 and FMA; `super::Sweep`'s pointers cover m rows.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)] // a tile's operands, one register each
pub unsafe fn sweep256(
    m: usize,
    k: usize,
    a: *const f32,
    ars: isize,
    acs: isize,
    b: *const f32,
    cols: usize,
    s: super::Sweep,
) {
    let mut i = 0;
    while i < m {
        let rows = MR256.min(m - i);
        let end = s.at(i, NR256);
        let ap = a.offset(i as isize * ars);
        by_rows!(rows, tile256, k, ap, ars, acs, b, cols, end);
        i += rows;
    }
}
