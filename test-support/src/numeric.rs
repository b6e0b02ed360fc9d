//! Numeric comparisons: each test states its tolerance with one of these.
use std::ops::Index;
use std::path::Path;

/// Relative difference `|a − b| / |b|` of `a` from the reference `b` (NaN when both are 0, so a check
/// `rel(a, b) < tol` fails on a zero reference instead of passing).
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Largest entry of `a − b` relative to the diagonal scale `sqrt(|a_ii a_jj|)` of that entry, so that
/// small couplings are compared fairly (6 × 6 sectional matrices, any type indexed by `(row, column)`).
pub fn max_rel_diff<M: Index<(usize, usize), Output = f64>>(a: &M, b: &M) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..6 {
        for j in 0..6 {
            let d = (a[(i, i)] * a[(j, j)]).abs().sqrt();
            m = m.max((a[(i, j)] - b[(i, j)]).abs() / d);
        }
    }
    m
}

/// `got` rounded to `digits` significant digits is the published `want` (printed to those digits):
/// "agrees to d digits" in the strict sense, not a relative band.
pub fn assert_sig(got: f64, want: f64, digits: i32, what: &str) {
    let d = (digits - 1).max(0) as usize;
    let (g, w) = (format!("{got:.d$e}"), format!("{want:.d$e}"));
    assert!(
        g == w,
        "{what}: got {got:.9e}, which rounds to {g}, want {w} ({digits} significant digits)"
    );
}

/// Rows of a numeric CSV file (`timeseries.csv`: `t` and the sensor columns), header skipped.
pub fn read_numeric_csv(p: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Largest difference between two time series (rows of `t` and the signal columns, same row count), each
/// column relative to the largest magnitude of that column in `reference`. Columns of `reference` at
/// round-off level (their largest magnitude at most 1e-9 of the largest value of all signal columns, e.g.
/// shear strains of a load that does not shear) carry no signal and are skipped.
pub fn series_rel_diff(reference: &[Vec<f64>], other: &[Vec<f64>]) -> f64 {
    let gmax = reference
        .iter()
        .flat_map(|r| r[1..].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst: f64 = 0.0;
    for c in 1..reference[0].len() {
        let scale = reference.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
        if scale > 1e-9 * gmax {
            let d = reference
                .iter()
                .zip(other)
                .map(|(x, y)| (x[c] - y[c]).abs())
                .fold(0.0, f64::max);
            worst = worst.max(d / scale);
        }
    }
    worst
}
