//! Matrix products for the trainer: matrixmultiply's kernels on both cores, split so that the result does not
//! depend on the number of threads.
//!
//! Every product C = α A B + β C is cut into fixed-size blocks of rows (or, when C has few rows, of columns),
//! and each block is one matrixmultiply call with the whole inner dimension. A block's arithmetic is the same
//! whichever thread runs it, so a training run gives the same bits on 1 or 16 threads. (matrixmultiply picks
//! its SIMD kernel at run time, so bits may differ between CPUs with and without FMA; a run resumed on the
//! same machine continues bit-identically.)

use rayon::prelude::*;

/// Rows (or columns) per parallel block.
const BLOCK: usize = 128;
/// Rows per block of a whole batch's product (tens of thousands of rows). Every block packs all of B again,
/// so larger blocks pack less; the blocks still number in the hundreds for the two cores. A block's size does
/// not change its arithmetic (each element is the same dot product over the whole inner dimension).
const BATCH_BLOCK: usize = 512;

/// Rows per block of an m-row product: small ones (one time step's rows) still split across threads.
fn row_block(m: usize) -> usize {
    if m >= 16 * BATCH_BLOCK {
        BATCH_BLOCK
    } else {
        BLOCK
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

    fn offset(&self, r: usize, c: usize) -> usize {
        (r as isize * self.rs + c as isize * self.cs) as usize
    }
}

/// C (row-major m × n) = α A B + β C.
pub fn gemm(alpha: f32, a: Mat<'_>, b: Mat<'_>, beta: f32, c: &mut [f32], n_cols: usize) {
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
    let run = |c_block: &mut [f32], r0: usize, rows: usize, c0: usize, cols: usize| {
        // SAFETY: the pointers cover the described sub-matrices: `a` rows r0..r0+rows, `b` columns c0..c0+cols,
        // and `c_block` is exactly the destination rows (with row stride n) starting at column c0; the
        // offsets are within the slices checked above, and the blocks of C handed to threads are disjoint.
        unsafe {
            matrixmultiply::sgemm(
                rows,
                k,
                cols,
                alpha,
                a.data.as_ptr().add(a.offset(r0, 0)),
                a.rs,
                a.cs,
                b.data.as_ptr().add(b.offset(0, c0)),
                b.rs,
                b.cs,
                beta,
                c_block.as_mut_ptr().add(c0),
                n as isize,
                1,
            );
        }
    };
    if m >= n || m > BLOCK {
        let rows = row_block(m);
        c[..m * n].par_chunks_mut(rows * n).enumerate().for_each(|(i, block)| {
            let r0 = i * rows;
            run(block, r0, block.len() / n, 0, n);
        });
    } else {
        // Few rows, many columns (weight gradients of the first layers): split the columns instead. Each
        // block writes its own columns of every row; the rows are interleaved, so give each block a private
        // copy and merge.
        let blocks: Vec<(usize, Vec<f32>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|j| {
                let c0 = j * BLOCK;
                let cols = BLOCK.min(n - c0);
                let mut local = vec![0.0f32; m * cols];
                if beta != 0.0 {
                    for r in 0..m {
                        local[r * cols..(r + 1) * cols].copy_from_slice(&c[r * n + c0..r * n + c0 + cols]);
                    }
                }
                // SAFETY: as above, with the destination a private m × cols row-major buffer.
                unsafe {
                    matrixmultiply::sgemm(
                        m,
                        k,
                        cols,
                        alpha,
                        a.data.as_ptr(),
                        a.rs,
                        a.cs,
                        b.data.as_ptr().add(b.offset(0, c0)),
                        b.rs,
                        b.cs,
                        beta,
                        local.as_mut_ptr(),
                        cols as isize,
                        1,
                    );
                }
                (c0, local)
            })
            .collect();
        for (c0, local) in blocks {
            let cols = local.len() / m;
            for r in 0..m {
                c[r * n + c0..r * n + c0 + cols].copy_from_slice(&local[r * cols..(r + 1) * cols]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|l| a[i * k + l] as f64 * b[l * n + j] as f64).sum::<f64>() as f32;
            }
        }
        c
    }

    /// A batch's product (blocks of BATCH_BLOCK rows) gives the bits of the same rows computed 100 at a time
    /// (blocks of BLOCK): the block size is free to choose for speed. k = 300 crosses matrixmultiply's inner
    /// blocking, β = 1 accumulates.
    #[test]
    fn the_block_size_does_not_change_the_bits() {
        let (m, k, n) = (16 * BATCH_BLOCK + 37, 300, 64);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 37) % 19) as f32 / 9.0 - 1.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 11) % 23) as f32 / 11.0 - 1.0).collect();
        let c0: Vec<f32> = (0..m * n).map(|i| ((i * 7) % 13) as f32 / 6.0 - 1.0).collect();
        let mut whole = c0.clone();
        gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 1.0, &mut whole, n);
        let mut pieces = c0;
        for r0 in (0..m).step_by(100) {
            let rows = 100.min(m - r0);
            let a_rows = &a[r0 * k..(r0 + rows) * k];
            gemm(
                1.0,
                Mat::new(a_rows, rows, k),
                Mat::new(&b, k, n),
                1.0,
                &mut pieces[r0 * n..(r0 + rows) * n],
                n,
            );
        }
        assert!(whole.iter().zip(&pieces).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    fn products_and_transposes_match_a_naive_loop_on_any_thread_count() {
        for &(m, k, n) in &[(300, 21, 256), (21, 300, 256), (5, 7, 3), (256, 130, 64)] {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 37) % 19) as f32 / 9.0 - 1.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| ((i * 11) % 23) as f32 / 11.0 - 1.0).collect();
            let want = naive(&a, &b, m, k, n);
            let mut results = Vec::new();
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let mut c = vec![0.0f32; m * n];
                pool.install(|| gemm(1.0, Mat::new(&a, m, k), Mat::new(&b, k, n), 0.0, &mut c, n));
                for (x, y) in c.iter().zip(want.iter()) {
                    assert!((x - y).abs() < 1e-4 * (1.0 + y.abs()), "{m}x{k}x{n}: {x} vs {y}");
                }
                results.push(c);
            }
            assert!(results
                .iter()
                .all(|r| r.iter().zip(results[0].iter()).all(|(x, y)| x.to_bits() == y.to_bits())));
            // Aᵀ-shaped operand: (Aᵀ)ᵀ B via the transposed view of a k × m buffer.
            let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
            let mut c = vec![1.0f32; m * n];
            gemm(2.0, Mat::new(&at, k, m).t(), Mat::new(&b, k, n), 1.0, &mut c, n);
            for (x, y) in c.iter().zip(want.iter()) {
                assert!((x - (2.0 * y + 1.0)).abs() < 1e-3 * (1.0 + y.abs()));
            }
        }
    }
}
