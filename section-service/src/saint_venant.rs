//! Closed-form Saint-Venant torsion of a solid rectangle: the reference of the GJ benchmarks and tests.

/// Saint-Venant torsion constant J (m⁴) of a solid `width` x `height` rectangle, by the series of the
/// seed paper's eq. (18) (Pollayi and Harursampath; `docs/README.md`), with a the short
/// and b the long side:
///
/// `J = b a³/3 − (64 a⁴/π⁵) Σ_{n≥0} tanh((2n+1)π b / (2a)) / (2n+1)⁵`
///
/// (equivalently `J = β b a³`, β of `docs/theory/section-analysis.md` §4.1). Terms are summed until they no longer
/// change the sum (the series converges like n⁻⁵; tanh → 1), so the value is exact to round-off.
/// Returns NaN unless both sides are finite and positive.
pub fn rectangle_torsion_constant(width: f64, height: f64) -> f64 {
    if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
        return f64::NAN;
    }
    let (a, b) = (width.min(height), width.max(height));
    let pi = std::f64::consts::PI;
    let mut sum = 0.0;
    for n in 0..100_000u32 {
        let m = (2 * n + 1) as f64;
        let term = (m * pi * b / (2.0 * a)).tanh() / m.powi(5);
        sum += term;
        if term < 1e-18 * sum {
            break;
        }
    }
    b * a.powi(3) / 3.0 - 64.0 * a.powi(4) / pi.powi(5) * sum
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_published_beta_table() {
        // β = J/(b a³) of docs/theory/section-analysis.md §4.1 (computed there from the same series, 6 digits).
        for (ratio, beta) in [
            (1.0, 0.140577),
            (2.0, 0.228682),
            (4.0, 0.280813),
            (10.0, 0.312325),
            (100.0, 0.331233),
        ] {
            let j = rectangle_torsion_constant(ratio, 1.0);
            assert!(
                (j / ratio - beta).abs() < 6e-7,
                "a/b = {ratio}: {}",
                j / ratio
            );
        }
        // sectionproperties validation: 100 x 50 rectangle, J = 2.858521e6 (7 digits), either orientation.
        for (w, h) in [(100.0, 50.0), (50.0, 100.0)] {
            let j = rectangle_torsion_constant(w, h);
            assert!((j / 2.858521e6 - 1.0).abs() < 5e-7, "{j}");
        }
        assert!(rectangle_torsion_constant(0.0, 1.0).is_nan());
    }
}
