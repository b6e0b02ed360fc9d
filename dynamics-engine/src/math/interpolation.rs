//! Lagrange shape functions on equally spaced nodes of ξ ∈ [−1, 1] and Gauss–Legendre rules.
//! Element orders 1–3 (2–4 nodes); reduced integration uses (nodes − 1) Gauss points.

/// Gauss–Legendre points and weights on [−1, 1] for n = 1..=4 points.
pub fn gauss(n: usize) -> (Vec<f64>, Vec<f64>) {
    match n {
        1 => (vec![0.0], vec![2.0]),
        2 => {
            let a = 1.0 / 3f64.sqrt();
            (vec![-a, a], vec![1.0, 1.0])
        }
        3 => {
            let a = (0.6f64).sqrt();
            (vec![-a, 0.0, a], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
        }
        _ => {
            let a = ((3.0 - 2.0 * (1.2f64).sqrt()) / 7.0).sqrt();
            let b = ((3.0 + 2.0 * (1.2f64).sqrt()) / 7.0).sqrt();
            let wa = (18.0 + 30f64.sqrt()) / 36.0;
            let wb = (18.0 - 30f64.sqrt()) / 36.0;
            (vec![-b, -a, a, b], vec![wb, wa, wa, wb])
        }
    }
}

/// Values `h_k(ξ)` and derivatives `dh_k/dξ` of the Lagrange polynomials through `n` equally spaced
/// nodes `ξ_k = −1 + 2k/(n−1)`.
pub fn lagrange(n: usize, xi: f64) -> (Vec<f64>, Vec<f64>) {
    let nodes: Vec<f64> = (0..n)
        .map(|k| -1.0 + 2.0 * k as f64 / (n - 1) as f64)
        .collect();
    let mut h = vec![1.0; n];
    let mut dh = vec![0.0; n];
    for k in 0..n {
        for m in 0..n {
            if m != k {
                h[k] *= (xi - nodes[m]) / (nodes[k] - nodes[m]);
            }
        }
        for j in 0..n {
            if j == k {
                continue;
            }
            let mut p = 1.0 / (nodes[k] - nodes[j]);
            for m in 0..n {
                if m != k && m != j {
                    p *= (xi - nodes[m]) / (nodes[k] - nodes[m]);
                }
            }
            dh[k] += p;
        }
    }
    (h, dh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_exact_derivative() {
        for n in 2..=4 {
            for &xi in &[-0.7, 0.1, 0.93] {
                let (h, dh) = lagrange(n, xi);
                assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-14);
                assert!(dh.iter().sum::<f64>().abs() < 1e-13);
                // interpolates x(ξ) = ξ^(n-1) exactly: derivative (n-1) ξ^(n-2)
                let nodes: Vec<f64> = (0..n)
                    .map(|k| -1.0 + 2.0 * k as f64 / (n - 1) as f64)
                    .collect();
                let p = (n - 1) as i32;
                let d: f64 = (0..n).map(|k| dh[k] * nodes[k].powi(p)).sum();
                assert!((d - p as f64 * xi.powi(p - 1)).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn gauss_integrates_polynomials() {
        for n in 1..=4 {
            let (x, w) = gauss(n);
            let deg = 2 * n - 1;
            let exact = if deg % 2 == 0 {
                2.0 / (deg + 1) as f64
            } else {
                0.0
            };
            let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
            assert!((num - exact).abs() < 1e-14);
            let even: f64 = x
                .iter()
                .zip(&w)
                .map(|(x, w)| w * x.powi(2 * (n as i32 - 1)))
                .sum();
            assert!((even - 2.0 / (2 * n - 1) as f64).abs() < 1e-14);
        }
    }
}
