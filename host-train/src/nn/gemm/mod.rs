//! Matrix products for the trainer, with one arithmetic on every machine and any thread count.
//!
//! Every element of C = α A B + β C is a fused multiply-add chain over the inner dimension in order
//! (acc ← fma(a_il, b_lj, acc) for l = 0, 1, ..., k-1, from acc = 0), then α·acc + β·c with separate
//! roundings (β = 0: α·acc, C not read). From k = [`REDUCE_K`] on (sums over a batch's rows) there is one
//! chain per block of [`K_BLOCK`] terms, and the blocks' sums are added in order: the rounding error grows with
//! 512 + k/512 terms, not with k. The tiles that compute it run in AVX-512 lanes, AVX2 + FMA lanes or
//! scalar `f32::mul_add`, chosen at run time ([`Isa::best`]); all three give the same bits (tested below), so
//! a training run gives the same bits on any x86_64 machine and on 1 or 16 threads: the threads split C, never
//! a sum. (Before 2026-12-17 the trainer used matrixmultiply, whose kernels, and so whose bits for long sums,
//! depend on the CPU; its products over k <= 256 had these same bits, its weight gradients did not.)
//!
//! Two loops around the tiles, both BLIS-like in miniature:
//! - k < [`REDUCE_K`] (layers, recurrent steps): B is packed once into panels of NR columns, C's rows are cut
//!   into blocks that run in parallel, and each block sweeps A's rows in place (no packing of A). A layer
//!   reuses its packed weights across calls ([`PackedB`], [`gemm_packed`]).
//! - k >= [`REDUCE_K`] (weight gradients Xᵀ dY summed over a batch's rows): C is small; its panels (and
//!   groups of its rows) run in parallel, each over the whole k in blocks of [`K_BLOCK`] rows of B packed in
//!   turn. The same chains can also be taken one block at a time ([`block_chains`] over each of
//!   [`reduction_blocks`]) and added in block order by the caller: the policy's backward pass takes its weight
//!   gradients so, each block beside the time step after the one that finished its rows, while they are in
//!   cache.
//!
//! Why not matrixmultiply (used here until 2026-12-17): it packs both operands on every call, which on the
//! trainer's shapes (k = 27-256, n = 2-256; 200 recurrent steps of 250 rows) cost as much as the arithmetic:
//! measured on an Intel Xeon (Skylake-SP, AVX-512), the products of one forward and backward pass ran at
//! 15-25 GFLOP/s of its 50 on 1024³.

use rayon::prelude::*;
use std::ops::Range;

#[cfg(target_arch = "x86_64")]
mod x86;

/// From this inner dimension on, a product takes the reduction loop.
pub const REDUCE_K: usize = 1024;
/// Rows of B packed at a time in the reduction loop (a block of 32 columns: 64 KB).
pub const K_BLOCK: usize = 512;
/// At least this many rows of C per reduction task.
const REDUCE_ROWS: usize = 48;
/// A multiple of every tile's height (12, 6 and 4 rows): a reduction task's rows end on a tile.
const TILE_ROWS: usize = 12;
/// Rows (or columns) per parallel block.
const BLOCK: usize = 128;
/// Rows per block of a whole batch's product (tens of thousands of rows).
const BATCH_BLOCK: usize = 512;

/// Rows per block of an m-row product: small ones (one time step's rows) still split across threads.
fn row_block(m: usize) -> usize {
    if m >= 16 * BATCH_BLOCK {
        BATCH_BLOCK
    } else {
        BLOCK
    }
}

pub use super::simd::Isa;

/// The tiles of each vector unit: AVX-512 12 × 32, AVX2 + FMA 6 × 16, and plain Rust's `f32::mul_add` 4 × 16
/// (on an x86_64 without FMA that is std's software fma: slow, the same bits).
impl Isa {
    /// Columns per tile (and per packed panel).
    fn nr(self) -> usize {
        match self {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => x86::NR512,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => x86::NR256,
            _ => portable::NR,
        }
    }

    /// Every tile of one panel: rows 0..m of A against the packed panel `b` (k rows of nr()).
    ///
    /// # Safety
    /// `a` covers m × k elements at its strides, `b` k·nr() values, and the sweep's pointers m rows.
    #[allow(clippy::too_many_arguments)] // a tile's operands, one register each
    unsafe fn sweep(
        self,
        m: usize,
        k: usize,
        a: *const f32,
        ars: isize,
        acs: isize,
        b: *const f32,
        cols: usize,
        s: Sweep,
    ) {
        match self {
            // SAFETY: Isa::best() only names these when the CPU has their features.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => x86::sweep512(m, k, a, ars, acs, b, cols, s),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => x86::sweep256(m, k, a, ars, acs, b, cols, s),
            _ => portable::sweep(m, k, a, ars, acs, b, cols, s),
        }
    }
}

/// α·acc + β·c with separate roundings (β = 0: C is not read), as the vector tiles compute it.
#[inline(always)]
fn epilogue(alpha: f32, acc: f32, beta: f32, c: f32) -> f32 {
    if beta != 0.0 {
        alpha * acc + beta * c
    } else {
        alpha * acc
    }
}

/// Where a tile's chain goes: through α·acc + β·c into C (row stride `rs`), or into a block sum (rows of NR
/// values: stored, or added to what is there).
#[derive(Clone, Copy)]
enum End {
    Write {
        c: *mut f32,
        rs: isize,
        alpha: f32,
        beta: f32,
    },
    Store(*mut f32),
    Add(*mut f32),
}

/// What a sweep over a panel's rows does with each tile.
#[derive(Clone, Copy)]
enum Sweep {
    /// Into C, whose row 0 (at this panel's first column) is at `c`.
    Write {
        c: *mut f32,
        rs: isize,
        alpha: f32,
        beta: f32,
    },
    /// Into sums of blocks (row stride NR): the first block stores, the others add.
    Blocks { acc: *mut f32, first: bool },
}

impl Sweep {
    /// Where the tile at row i goes.
    ///
    /// # Safety
    /// Row i is within what the pointers cover.
    unsafe fn at(self, i: usize, nr: usize) -> End {
        match self {
            Sweep::Write { c, rs, alpha, beta } => End::Write {
                c: c.offset(i as isize * rs),
                rs,
                alpha,
                beta,
            },
            Sweep::Blocks { acc, first: true } => End::Store(acc.add(i * nr)),
            Sweep::Blocks { acc, first: false } => End::Add(acc.add(i * nr)),
        }
    }
}

mod portable {
    use super::{End, Sweep};

    pub const NR: usize = 16;
    const MR: usize = 4;

    /// One tile in plain Rust: the same chain and epilogue as the vector tiles.
    ///
    /// # Safety
    /// As [`super::Isa::sweep`].
    #[inline(always)]
    unsafe fn tile<const R: usize>(
        k: usize,
        a: *const f32,
        ars: isize,
        acs: isize,
        b: *const f32,
        cols: usize,
        end: End,
    ) {
        let mut acc = [[0.0f32; NR]; R];
        for l in 0..k {
            let br = std::slice::from_raw_parts(b.add(l * NR), NR);
            for (i, row) in acc.iter_mut().enumerate() {
                let av = *a.offset(i as isize * ars + l as isize * acs);
                for (x, &bv) in row.iter_mut().zip(br) {
                    *x = av.mul_add(bv, *x);
                }
            }
        }
        match end {
            End::Store(p) => {
                for (i, row) in acc.iter().enumerate() {
                    std::slice::from_raw_parts_mut(p.add(i * NR), NR).copy_from_slice(row);
                }
            }
            End::Add(p) => {
                for (i, row) in acc.iter().enumerate() {
                    for (s, &x) in std::slice::from_raw_parts_mut(p.add(i * NR), NR).iter_mut().zip(row) {
                        *s += x;
                    }
                }
            }
            End::Write { c, rs, alpha, beta } => {
                for (i, row) in acc.iter().enumerate() {
                    let out = std::slice::from_raw_parts_mut(c.offset(i as isize * rs), cols);
                    for (o, &x) in out.iter_mut().zip(row) {
                        *o = super::epilogue(alpha, x, beta, *o);
                    }
                }
            }
        }
    }

    /// # Safety
    /// As [`super::Isa::sweep`].
    #[allow(clippy::too_many_arguments)] // a tile's operands, one register each
    pub unsafe fn sweep(
        m: usize,
        k: usize,
        a: *const f32,
        ars: isize,
        acs: isize,
        b: *const f32,
        cols: usize,
        s: Sweep,
    ) {
        let mut i = 0;
        while i < m {
            let rows = MR.min(m - i);
            let end = s.at(i, NR);
            let ap = a.offset(i as isize * ars);
            match rows {
                1 => tile::<1>(k, ap, ars, acs, b, cols, end),
                2 => tile::<2>(k, ap, ars, acs, b, cols, end),
                3 => tile::<3>(k, ap, ars, acs, b, cols, end),
                _ => tile::<4>(k, ap, ars, acs, b, cols, end),
            }
            i += rows;
        }
    }
}

/// A matrix view: pointer-free description of a row-major or transposed operand.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    /// Strides of a row and of a column in `data`.
    pub rs: isize,
    pub cs: isize,
}

impl<'a> Mat<'a> {
    /// A row-major rows × cols matrix.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(
            data.len() >= rows * cols,
            "matrix data too short: {} < {rows}x{cols}",
            data.len()
        );
        Mat {
            data,
            rows,
            cols,
            rs: cols as isize,
            cs: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Mat {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }

    fn at(&self, r: usize, c: usize) -> f32 {
        self.data[(r as isize * self.rs + c as isize * self.cs) as usize]
    }

    /// Panics unless every element (i, l) lies within `data` (the tiles read it through raw pointers).
    fn assert_in_bounds(&self) {
        if self.rows > 0 && self.cols > 0 {
            let last = (self.rows - 1) as isize * self.rs + (self.cols - 1) as isize * self.cs;
            assert!(
                (last as usize) < self.data.len(),
                "matrix data too short for {}x{}",
                self.rows,
                self.cols
            );
        }
    }

    /// Rows r0..r0+rows as a view (their data start at row r0).
    fn row_range(self, r0: usize, rows: usize) -> Self {
        let start = (r0 as isize * self.rs) as usize;
        Mat {
            data: &self.data[start..],
            rows,
            ..self
        }
    }
}

/// Rows l0..l0+rows of B's columns j0..j0+nr, packed row after row (zero past B's last column).
fn pack_panel(b: &Mat<'_>, l0: usize, rows: usize, j0: usize, nr: usize, out: &mut [f32]) {
    let cols = nr.min(b.cols - j0);
    for (l, row) in out[..rows * nr].chunks_exact_mut(nr).enumerate() {
        if b.cs == 1 {
            let s = ((l0 + l) as isize * b.rs) as usize + j0;
            copy_row(&mut row[..cols], &b.data[s..s + cols]);
        } else {
            for (j, x) in row[..cols].iter_mut().enumerate() {
                *x = b.at(l0 + l, j0 + j);
            }
        }
        row[cols..].fill(0.0);
    }
}

/// dst = src; rows of a whole tile's width are copied as fixed-size arrays (inline vector moves: a call to
/// memmove per 64 or 128 bytes cost a tenth of a pass's time).
fn copy_row(dst: &mut [f32], src: &[f32]) {
    fn fixed<const N: usize>(dst: &mut [f32], src: &[f32]) -> bool {
        match (<&mut [f32; N]>::try_from(dst), <&[f32; N]>::try_from(src)) {
            (Ok(d), Ok(s)) => {
                *d = *s;
                true
            }
            _ => false,
        }
    }
    if !(fixed::<32>(dst, src) || fixed::<16>(dst, src)) {
        dst.copy_from_slice(src);
    }
}

/// B packed into panels of the tile width, for products with many A's: a layer's weights, packed once per
/// pass instead of once per call.
pub struct PackedB {
    isa: Isa,
    k: usize,
    n: usize,
    data: Vec<f32>,
}

impl PackedB {
    pub fn new(b: Mat<'_>) -> Self {
        Self::with_isa(Isa::best(), b)
    }

    /// Rows of the packed matrix (the inner dimension of its products).
    pub fn k(&self) -> usize {
        self.k
    }

    fn with_isa(isa: Isa, b: Mat<'_>) -> Self {
        let (k, n, nr) = (b.rows, b.cols, isa.nr());
        let panels = n.div_ceil(nr);
        let mut data = vec![0.0f32; panels * k * nr];
        for p in 0..panels {
            pack_panel(&b, 0, k, p * nr, nr, &mut data[p * k * nr..(p + 1) * k * nr]);
        }
        PackedB { isa, k, n, data }
    }
}

/// C (row-major a.rows × B's columns, row stride B's columns) = α A B + β C on the calling thread (for use inside
/// a parallel loop over blocks of rows).
pub fn gemm_packed(alpha: f32, a: Mat<'_>, b: &PackedB, beta: f32, c: &mut [f32]) {
    let (m, k, n, nr) = (a.rows, a.cols, b.n, b.isa.nr());
    assert!(
        k == b.k && c.len() >= m * n,
        "gemm shapes: {m}x{k} by {}x{n} into {}",
        b.k,
        c.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    a.assert_in_bounds();
    for p in 0..n.div_ceil(nr) {
        let sweep = Sweep::Write {
            // SAFETY: p·nr < n, within row 0 of C.
            c: unsafe { c.as_mut_ptr().add(p * nr) },
            rs: n as isize,
            alpha,
            beta,
        };
        // SAFETY: A's m × k elements are within its data (checked above), the panel holds k·nr values, and
        // C's m rows of n (checked) hold every tile's columns p·nr..p·nr+cols.
        unsafe {
            b.isa.sweep(
                m,
                k,
                a.data.as_ptr(),
                a.rs,
                a.cs,
                b.data.as_ptr().add(p * k * nr),
                nr.min(n - p * nr),
                sweep,
            );
        }
    }
}

/// C (row-major m × n) = α A B + β C, on rayon's threads.
pub fn gemm(alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32], n_cols: usize) {
    gemm_with(Isa::best(), alpha, a, b, beta, c, n_cols)
}

fn gemm_with(isa: Isa, alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32], n_cols: usize) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert!(
        b.rows == k && n_cols == n && c.len() >= m * n,
        "gemm shapes: {m}x{k} by {}x{n} into {}",
        b.rows,
        c.len()
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        // Chains of no terms (a weight gradient over an empty shard): α·0 + β·c. A's data may be empty.
        for o in &mut c[..m * n] {
            *o = epilogue(alpha, 0.0, beta, *o);
        }
        return;
    }
    if k >= REDUCE_K {
        return reduce(isa, alpha, a, b, beta, c);
    }
    let packed = PackedB::with_isa(isa, b);
    let rows = row_block(m);
    c[..m * n].par_chunks_mut(rows * n).enumerate().for_each(|(i, block)| {
        gemm_packed(alpha, a.row_range(i * rows, block.len() / n), &packed, beta, block);
    });
}

/// The reduction loop (k >= REDUCE_K): C cut into a grid of (rows, panels) tasks, about two per thread, each
/// going once through k in blocks: per block, every panel of the task packs its rows of B and sweeps the
/// task's rows of A (which stay in cache across the panels).
fn reduce(isa: Isa, alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32]) {
    let (m, n) = (a.rows, b.cols);
    // The sums of the wider orientation: Cᵀ = Bᵀ Aᵀ has the same chains (a·b = b·a exactly) and, for m > n,
    // the tiles' long side along C's long side.
    let (sums, stride) = if m > n {
        (reduce_sums(isa, b.t(), a.t()), (1, m))
    } else {
        (reduce_sums(isa, a, b), (n, 1))
    };
    for i in 0..m {
        for (j, o) in c[i * n..(i + 1) * n].iter_mut().enumerate() {
            *o = epilogue(alpha, sums[i * stride.0 + j * stride.1], beta, *o);
        }
    }
}

/// The m × n chains of A B (row-major), before α and β.
fn reduce_sums(isa: Isa, a: Mat<'_>, b: Mat<'_>) -> Vec<f32> {
    reduce_sums_shared(isa, &[a], b).pop().unwrap_or_default()
}

/// The blocks of the inner dimension whose chains a product of inner dimension k sums, in order: the whole of
/// k below [`REDUCE_K`], else [`K_BLOCK`] rows at a time (the module's definition).
pub fn reduction_blocks(k: usize) -> impl DoubleEndedIterator<Item = Range<usize>> + ExactSizeIterator {
    let step = if k < REDUCE_K { k.max(1) } else { K_BLOCK };
    (0..k.div_ceil(step)).map(move |q| q * step..k.min((q + 1) * step))
}

/// Several A's (the same k) against one B, whose panels are packed once for all of them.
pub type Shared<'p, 'a> = (&'p [Mat<'a>], Mat<'a>);

/// The chains of each product Aᵢ B (β = 0, α = 1) of each [`Shared`], over the whole of their inner dimension
/// as one block, into `out` (per product, per A: row-major m_i × n), all in one parallel pass. Taken over the
/// rows of each block of [`reduction_blocks`] and added block after block in order (the first block as it
/// is), they are the bits of [`gemm`] of the whole product: a caller can take a long product's blocks as
/// their rows become ready (the policy's weight gradients, step by step through time) and add them up at the
/// end.
pub fn block_chains(products: &[Shared<'_, '_>], out: &mut [&mut [&mut [f32]]]) {
    let k = products.first().map_or(0, |(_, b)| b.rows);
    chains(Isa::best(), products, std::slice::from_ref(&(0..k)), out);
}

/// [`reduce_sums`] of several A's (the same k) against one B, whose panels are packed once for all of them:
/// the chains of each Aᵢ B, the same bits as one product at a time.
fn reduce_sums_shared(isa: Isa, a_list: &[Mat<'_>], b: Mat<'_>) -> Vec<Vec<f32>> {
    let blocks: Vec<Range<usize>> = reduction_blocks(b.rows).collect();
    let mut out: Vec<Vec<f32>> = a_list.iter().map(|a| vec![0.0f32; a.rows * b.cols]).collect();
    chains(
        isa,
        &[(a_list, b)],
        &blocks,
        &mut [&mut out.iter_mut().map(|o| &mut o[..]).collect::<Vec<_>>()],
    );
    out
}

/// One task of [`chains`]: a product, a range of its panels and a range of its A's rows (stacked).
struct ChainTask {
    product: usize,
    panels: Range<usize>,
    rows: Range<usize>,
}

/// The chains of each product of `products` over the blocks of k `blocks` (each block one chain; the first
/// block's chains stored, the next ones' added in order), written into `out` (per product, per A: row-major
/// m_i × n). Each product's A's rows are cut into tasks as if stacked (a task's rows may span two A's: a
/// tile's height does not change its chains), and every product's tasks run in one parallel pass.
fn chains(isa: Isa, products: &[Shared<'_, '_>], blocks: &[Range<usize>], out: &mut [&mut [&mut [f32]]]) {
    let nr = isa.nr();
    assert_eq!(products.len(), out.len(), "one output list per product");
    // Per product, the stacked row index i of A number q lies at starts[q] + i.
    let mut starts: Vec<Vec<usize>> = Vec::with_capacity(products.len());
    let mut tasks = Vec::new();
    let want = 2 * rayon::current_num_threads();
    for (product, ((a_list, b), o)) in products.iter().zip(out.iter()).enumerate() {
        let (k, n) = (b.rows, b.cols);
        assert_eq!(a_list.len(), o.len(), "one output per A");
        assert!(blocks.iter().all(|ks| ks.end <= k), "a block of k beyond B's rows");
        for (a, o) in a_list.iter().zip(o.iter()) {
            assert_eq!(a.cols, k, "the A's of a shared product have B's rows as their columns");
            assert!(o.len() >= a.rows * n, "chains' output too short");
            a.assert_in_bounds();
        }
        starts.push(
            a_list
                .iter()
                .scan(0, |at, a| {
                    let s = *at;
                    *at += a.rows;
                    Some(s)
                })
                .collect(),
        );
        let m: usize = a_list.iter().map(|a| a.rows).sum();
        if m == 0 || n == 0 {
            continue;
        }
        let panels = n.div_ceil(nr);
        let panel_groups = panels.min(want);
        let row_groups = want.div_ceil(panel_groups).min(m.div_ceil(REDUCE_ROWS));
        let (per_group, rows_per) = (
            panels.div_ceil(panel_groups),
            m.div_ceil(row_groups).next_multiple_of(TILE_ROWS),
        );
        for p0 in (0..panels).step_by(per_group) {
            for i0 in (0..m).step_by(rows_per) {
                tasks.push(ChainTask {
                    product,
                    panels: p0..panels.min(p0 + per_group),
                    rows: i0..m.min(i0 + rows_per),
                });
            }
        }
    }
    // The pieces of a task's stacked rows: (A number, its rows, their offset in the task).
    let pieces = |task: &ChainTask| -> Vec<(usize, Range<usize>, usize)> {
        let is = &task.rows;
        products[task.product]
            .0
            .iter()
            .zip(&starts[task.product])
            .enumerate()
            .filter_map(|(q, (a, &s))| {
                let (lo, hi) = (is.start.max(s), is.end.min(s + a.rows));
                (lo < hi).then(|| (q, lo - s..hi - s, lo - is.start))
            })
            .collect()
    };
    let depth_max = blocks.iter().map(|ks| ks.len()).max().unwrap_or(0);
    let sums: Vec<Vec<f32>> = tasks
        .par_iter()
        .map(|task| {
            let (a_list, b) = products[task.product];
            let rows = task.rows.len();
            let mut acc = vec![0.0f32; task.panels.len() * rows * nr];
            let mut panel = vec![0.0f32; depth_max * nr];
            let pieces = pieces(task);
            for (bi, ks) in blocks.iter().enumerate() {
                let (l0, depth) = (ks.start, ks.len());
                for (q, p) in task.panels.clone().enumerate() {
                    pack_panel(&b, l0, depth, p * nr, nr, &mut panel);
                    for (which, own, at) in &pieces {
                        let a = &a_list[*which];
                        let sweep = Sweep::Blocks {
                            acc: acc[(q * rows + at) * nr..].as_mut_ptr(),
                            first: bi == 0,
                        };
                        // SAFETY: this A's rows `own` and columns l0..l0+depth are within its data (checked
                        // above; the blocks lie within k), the packed panel holds depth·nr values and this
                        // panel's part of `acc`, from the piece's offset, its rows·nr.
                        unsafe {
                            isa.sweep(
                                own.len(),
                                depth,
                                a.data.as_ptr().offset(own.start as isize * a.rs + l0 as isize * a.cs),
                                a.rs,
                                a.cs,
                                panel.as_ptr(),
                                nr,
                                sweep,
                            );
                        }
                    }
                }
            }
            acc
        })
        .collect();
    for (task, acc) in tasks.iter().zip(&sums) {
        let n = products[task.product].1.cols;
        for (which, own, at) in pieces(task) {
            for (q, p) in task.panels.clone().enumerate() {
                let cols = nr.min(n - p * nr);
                let rows = task.rows.len();
                let part = &acc[(q * rows + at) * nr..(q * rows + at + own.len()) * nr];
                for (r, sums) in part.chunks_exact(nr).enumerate() {
                    out[task.product][which][(own.start + r) * n + p * nr..][..cols].copy_from_slice(&sums[..cols]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
