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
mod tests {
    use super::*;

    fn fill(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (((i + seed) * 37) % 19) as f32 / 9.0 - 1.0 + 1e-3 * (i % 7) as f32)
            .collect()
    }

    /// The module's definition, element by element: fma chains over k in order (in blocks of K_BLOCK from
    /// REDUCE_K on, their sums added in order), then α·acc + β·c.
    fn definition(alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32]) {
        for i in 0..a.rows {
            for j in 0..b.cols {
                let chain = |ls: std::ops::Range<usize>| ls.fold(0.0f32, |acc, l| a.at(i, l).mul_add(b.at(l, j), acc));
                let k = a.cols;
                let acc = if k < REDUCE_K {
                    chain(0..k)
                } else {
                    (0..k).step_by(K_BLOCK).fold(0.0f32, |s, l0| {
                        let block = chain(l0..k.min(l0 + K_BLOCK));
                        if l0 == 0 {
                            block
                        } else {
                            s + block
                        }
                    })
                };
                let o = &mut c[i * b.cols + j];
                *o = if beta != 0.0 {
                    alpha * acc + beta * *o
                } else {
                    alpha * acc
                };
            }
        }
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Every instruction set this CPU has, both loops (k across REDUCE_K), transposed operands, remainder
    /// tiles in both directions, α and β: the bits of the definition, on 1 and 3 threads.
    #[test]
    fn every_instruction_set_gives_the_bits_of_the_definition() {
        let shapes = [
            (1, 1, 1),
            (5, 7, 3),
            (13, 64, 2),
            (300, 21, 256),
            (21, 300, 33),
            (250, 64, 64),
            (64, REDUCE_K + 700, 40),
            (27, 2 * K_BLOCK + 3, 17),
            (REDUCE_ROWS + 5, REDUCE_K, 2),
            // No inner dimension (a weight gradient over an empty shard), C taller than a block of rows.
            (300, 0, 33),
        ];
        let pools: Vec<_> = [1, 3]
            .into_iter()
            .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())
            .collect();
        for &(m, k, n) in &shapes {
            let (a_data, b_data, c0) = (fill(m * k, 1), fill(k * n, 2), fill(m * n, 3));
            for (ta, tb) in [(false, false), (true, false), (false, true)] {
                let a = if ta {
                    Mat::new(&a_data, k, m).t()
                } else {
                    Mat::new(&a_data, m, k)
                };
                let b = if tb {
                    Mat::new(&b_data, n, k).t()
                } else {
                    Mat::new(&b_data, k, n)
                };
                for (alpha, beta) in [(1.0, 0.0), (1.0, 1.0), (0.5, 0.25)] {
                    let mut want = c0.clone();
                    definition(alpha, a, b, beta, &mut want);
                    for isa in Isa::available() {
                        for pool in &pools {
                            let mut c = c0.clone();
                            pool.install(|| gemm_with(isa, alpha, a, b, beta, &mut c, n));
                            assert_eq!(
                                bits(&c),
                                bits(&want),
                                "{isa:?} {m}x{k}x{n} ta {ta} tb {tb} α {alpha} β {beta}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The definition is a product: within f32 rounding of an f64 sum, also over 5,000 terms.
    #[test]
    fn products_match_a_sum_in_f64() {
        for &(m, k, n) in &[(300, 21, 256), (64, 5000, 70)] {
            let (a, b) = (fill(m * k, 4), fill(k * n, 5));
            let mut c = vec![0.0f32; m * n];
            gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 0.0, &mut c, n);
            for i in 0..m {
                for j in 0..n {
                    let want: f64 = (0..k).map(|l| a[i * k + l] as f64 * b[l * n + j] as f64).sum();
                    let scale: f64 = (0..k).map(|l| (a[i * k + l] as f64 * b[l * n + j] as f64).abs()).sum();
                    let got = c[i * n + j] as f64;
                    assert!(
                        (got - want).abs() <= 1e-6 * k as f64 * scale.max(1.0),
                        "{m}x{k}x{n} ({i},{j}): {got} vs {want}"
                    );
                }
            }
        }
    }

    /// A batch's product (blocks of BATCH_BLOCK rows) gives the bits of the same rows computed 100 at a time
    /// (blocks of BLOCK), and a packed B reused gives the bits of a fresh one: the blocking is free to choose
    /// for speed.
    #[test]
    fn the_block_size_does_not_change_the_bits() {
        let (m, k, n) = (16 * BATCH_BLOCK + 37, 300, 64);
        let (a, b, c0) = (fill(m * k, 6), fill(k * n, 7), fill(m * n, 8));
        let mut whole = c0.clone();
        gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 1.0, &mut whole, n);
        let mut pieces = c0;
        let packed = PackedB::new(Mat::new(&b, k, n));
        for r0 in (0..m).step_by(100) {
            let rows = 100.min(m - r0);
            gemm_packed(
                1.0,
                Mat::new(&a[r0 * k..], rows, k),
                &packed,
                1.0,
                &mut pieces[r0 * n..(r0 + rows) * n],
            );
        }
        assert_eq!(bits(&whole), bits(&pieces));
    }

    /// Products that share B give the bits of one product at a time: A's of different heights (remainder
    /// tiles, tasks that span two A's, A's taller than B is wide), transposed as the weight gradients are, on
    /// 1 and 3 threads.
    #[test]
    fn products_sharing_b_give_the_bits_of_one_at_a_time() {
        let pools: Vec<_> = [1, 3]
            .into_iter()
            .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())
            .collect();
        for &(heights, k, n) in &[
            (&[64usize, 64][..], REDUCE_K + 700, 256),
            (&[27, 5, 50][..], 2 * K_BLOCK + 3, 70),
            (&[3][..], REDUCE_K, 17),
            (&[40, 300][..], REDUCE_K, 64),
            (&[8, 8][..], 100, 33),
        ] {
            let b_data = fill(k * n, 9);
            let b = Mat::new(&b_data, k, n);
            let a_data: Vec<Vec<f32>> = heights.iter().enumerate().map(|(i, &m)| fill(m * k, 10 + i)).collect();
            let a: Vec<Mat<'_>> = a_data
                .iter()
                .zip(heights)
                .map(|(d, &m)| Mat::new(d, k, m).t())
                .collect();
            let mut want: Vec<Vec<f32>> = heights.iter().map(|&m| vec![0.0f32; m * n]).collect();
            for (a, c) in a.iter().zip(&mut want) {
                gemm(1.0, *a, b, 0.0, c, n);
            }
            for pool in &pools {
                let got = pool.install(|| reduce_sums_shared(Isa::best(), &a, b));
                for (g, w) in got.iter().zip(&want) {
                    assert_eq!(bits(g), bits(w), "heights {heights:?} k {k} n {n}");
                }
            }
        }
    }

    /// A product's chains taken block by block of [`reduction_blocks`] ([`block_chains`], several products
    /// at once) and added in block order are its bits, above and below `REDUCE_K`; in reverse order they are
    /// not (so the test can tell).
    #[test]
    fn chains_block_by_block_added_in_order_are_the_product() {
        for k in [REDUCE_K + 3 * K_BLOCK + 17, REDUCE_K - 1, 600] {
            let (m1, m2, n) = (30, 7, 40);
            let (a1, a2, b) = (fill(k * m1, 1), fill(k * m2, 2), fill(k * n, 3));
            let mut want1 = vec![0.0f32; m1 * n];
            gemm(1.0, Mat::new(&a1, k, m1).t(), Mat::new(&b, k, n), 0.0, &mut want1, n);
            let mut want2 = vec![0.0f32; m2 * n];
            gemm(1.0, Mat::new(&a2, k, m2).t(), Mat::new(&b, k, n), 0.0, &mut want2, n);
            let blocks: Vec<Vec<Vec<f32>>> = reduction_blocks(k)
                .map(|ks| {
                    fn rows<'d>(d: &'d [f32], w: usize, ks: &Range<usize>) -> Mat<'d> {
                        Mat::new(&d[ks.start * w..ks.end * w], ks.len(), w)
                    }
                    let (mut c1, mut c2) = (vec![0.0f32; m1 * n], vec![0.0f32; m2 * n]);
                    block_chains(
                        &[
                            (&[rows(&a1, m1, &ks).t()], rows(&b, n, &ks)),
                            (&[rows(&a2, m2, &ks).t()], rows(&b, n, &ks)),
                        ],
                        &mut [&mut [&mut c1], &mut [&mut c2]],
                    );
                    vec![c1, c2]
                })
                .collect();
            let add = |order: &mut dyn Iterator<Item = &Vec<Vec<f32>>>, which: usize| {
                let mut total: Option<Vec<f32>> = None;
                for blk in order {
                    total = Some(match total {
                        None => blk[which].clone(),
                        Some(t) => t.iter().zip(&blk[which]).map(|(s, x)| s + x).collect(),
                    });
                }
                total.unwrap_or_default()
            };
            assert_eq!(bits(&add(&mut blocks.iter(), 0)), bits(&want1), "k {k}");
            assert_eq!(bits(&add(&mut blocks.iter(), 1)), bits(&want2), "k {k}");
            if blocks.len() > 2 {
                assert_ne!(bits(&add(&mut blocks.iter().rev(), 0)), bits(&want1), "k {k}");
            }
        }
    }
}
