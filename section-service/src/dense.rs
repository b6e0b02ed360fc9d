//! Dense column kernels with a fixed summation order (reproducible bits), shared by the saddle-system
//! solves, the compliance and the classical stiffness.
use faer::Mat;

/// `Σ a_i b_i` with eight independent partial sums (a fixed order, so the result is reproducible): one
/// running sum would make every dot product of a long column wait on the add latency.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ar.iter().zip(br) {
        tail += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

pub(crate) fn dot_cols(a: &Mat<f64>, i: usize, b: &Mat<f64>, j: usize) -> f64 {
    dot(a.col_as_slice(i), b.col_as_slice(j))
}

/// `y[:, col] −= Σ_q a[:, q] c[q]` over the first 4 columns of `a`.
pub(crate) fn sub_comb4(y: &mut Mat<f64>, col: usize, a: &Mat<f64>, c: &nalgebra::Vector4<f64>) {
    for q in 0..4 {
        let cq = c[q];
        if cq == 0.0 {
            continue;
        }
        let aq = a.col_as_slice(q);
        for (yi, ai) in y.col_as_slice_mut(col).iter_mut().zip(aq) {
            *yi -= ai * cq;
        }
    }
}
