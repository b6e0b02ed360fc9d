//! The reference line of a blade body given by key points (docs/scene-format.md, "Blade bodies").
//!
//! The line is the natural cubic spline (C2, zero second derivative at both ends) through the key points,
//! parametrized by the cumulative chord length `t` between them, one spline per coordinate; the twist
//! angle is a spline of the same kind through the key points' `twist_deg`. Two key points give a straight
//! line and a linear twist. The body is parametrized by its arclength `s` (computed by Gauss quadrature of
//! `|dr/dt|`, inverted by Newton's method), so its elements are equal in arclength. The section triad at
//! `s`: `e1` the unit tangent, `e2` the body's `e2` hint made orthogonal to `e1` and then turned about `e1`
//! by the twist `φ(s)` (a right-hand rotation: positive `φ` turns `e2` toward `e3`), `e3 = e1 × e2`.
use nalgebra::{Matrix3, Vector3};

type V3 = Vector3<f64>;

/// The global axis least aligned with `t` (a safe default for the section axis x2).
pub fn default_e2(t: V3) -> V3 {
    let a = t.abs();
    if a.x <= a.y && a.x <= a.z {
        V3::x()
    } else if a.y <= a.z {
        V3::y()
    } else {
        V3::z()
    }
}

/// Gauss–Legendre points and weights on [−1, 1], 6 points (exact for polynomials of degree 11).
const G6: [(f64, f64); 6] = [
    (-0.932_469_514_203_152, 0.171_324_492_379_170),
    (-0.661_209_386_466_265, 0.360_761_573_048_139),
    (-0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.238_619_186_083_197, 0.467_913_934_572_691),
    (0.661_209_386_466_265, 0.360_761_573_048_139),
    (0.932_469_514_203_152, 0.171_324_492_379_170),
];

/// Sub-intervals per key-point interval of the arclength table.
const SUB: usize = 8;

/// A natural cubic spline `y(t)` through `(t_k, y_k)`.
#[derive(Debug, Clone)]
struct Spline {
    y: Vec<f64>,
    /// Second derivatives at the knots (zero at both ends).
    m: Vec<f64>,
}

impl Spline {
    fn new(t: &[f64], y: &[f64]) -> Spline {
        let n = y.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            // Thomas algorithm on the interior equations
            // h_{k-1} M_{k-1} + 2(h_{k-1} + h_k) M_k + h_k M_{k+1} = 6 (δ_k − δ_{k-1})
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let d: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
            let ni = n - 2;
            let mut diag = vec![0.0; ni];
            let mut rhs = vec![0.0; ni];
            for i in 0..ni {
                diag[i] = 2.0 * (h[i] + h[i + 1]);
                rhs[i] = 6.0 * (d[i + 1] - d[i]);
            }
            for i in 1..ni {
                let w = h[i] / diag[i - 1];
                diag[i] -= w * h[i];
                rhs[i] -= w * rhs[i - 1];
            }
            for i in (0..ni).rev() {
                let next = if i + 1 < ni { m[i + 2] } else { 0.0 };
                m[i + 1] = (rhs[i] - h[i + 1] * next) / diag[i];
            }
        }
        Spline { y: y.to_vec(), m }
    }

    /// The second derivative on interval `k` at `u = t − t_k` (interval length `h`).
    fn second(&self, k: usize, h: f64, u: f64) -> f64 {
        let (m0, m1) = (self.m[k], self.m[k + 1]);
        m0 + u * (m1 - m0) / h
    }

    /// Value and first derivative on interval `k` at `u = t − t_k` (interval length `h`).
    fn eval(&self, k: usize, h: f64, u: f64) -> (f64, f64) {
        let (y0, y1, m0, m1) = (self.y[k], self.y[k + 1], self.m[k], self.m[k + 1]);
        let b = (y1 - y0) / h - h * (2.0 * m0 + m1) / 6.0;
        let c = (m1 - m0) / (6.0 * h);
        (
            y0 + u * (b + u * (0.5 * m0 + u * c)),
            b + u * (m0 + 3.0 * c * u),
        )
    }
}

/// Why key points do not make a curve.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyCurveError {
    /// Fewer than two key points.
    TooFew(usize),
    /// Key point `k` coincides with key point `k − 1`.
    Coincident(usize),
    /// The hint `e2` is parallel to the tangent at arclength fraction `eta`.
    HintParallel(f64),
}

/// A key-point reference line (module docs).
#[derive(Debug, Clone)]
pub struct KeyCurve {
    /// Chord parameter of each key point.
    t: Vec<f64>,
    x: [Spline; 3],
    twist: Spline,
    e2: V3,
    /// Cumulative arclength at the sub-interval ends, `SUB` per key-point interval, from 0.
    s: Vec<f64>,
}

impl KeyCurve {
    /// The curve through `points` (m) with the twist `twist_deg` per point (none: zero) and the section
    /// axis hint `e2`.
    pub fn new(
        points: &[[f64; 3]],
        twist_deg: Option<&[f64]>,
        e2: V3,
    ) -> Result<Self, KeyCurveError> {
        let n = points.len();
        if n < 2 {
            return Err(KeyCurveError::TooFew(n));
        }
        let p: Vec<V3> = points.iter().map(|a| V3::new(a[0], a[1], a[2])).collect();
        let size = p.iter().map(|q| q.norm()).fold(0.0, f64::max);
        let mut t = vec![0.0];
        for k in 1..n {
            let d = (p[k] - p[k - 1]).norm();
            if d <= 1e-9 * size.max(1e-300) {
                return Err(KeyCurveError::Coincident(k));
            }
            t.push(t[k - 1] + d);
        }
        let x = [0, 1, 2].map(|c| Spline::new(&t, &p.iter().map(|q| q[c]).collect::<Vec<_>>()));
        let tw: Vec<f64> = match twist_deg {
            Some(v) => v.iter().map(|d| d.to_radians()).collect(),
            None => vec![0.0; n],
        };
        let twist = Spline::new(&t, &tw);
        let mut c = KeyCurve {
            t,
            x,
            twist,
            e2,
            s: vec![0.0],
        };
        for k in 0..n - 1 {
            let h = (c.t[k + 1] - c.t[k]) / SUB as f64;
            for j in 0..SUB {
                let len = c.arc(k, j as f64 * h, (j + 1) as f64 * h);
                let last = *c.s.last().expect("starts at 0");
                c.s.push(last + len);
            }
        }
        // the hint must make a section axis everywhere: test it at every sub-interval end
        let l = c.length();
        for (i, &si) in c.s.clone().iter().enumerate() {
            let (k, u) = c.locate(i);
            let tan = c.tangent(k, u);
            if tan.cross(&e2).norm() <= 1e-6 * e2.norm() {
                return Err(KeyCurveError::HintParallel(si / l));
            }
        }
        Ok(c)
    }

    /// Length of the reference line, m.
    pub fn length(&self) -> f64 {
        *self.s.last().expect("at least one interval")
    }

    /// Key-point interval and local parameter of the end of sub-interval `i − 1` (`i` indexes `s`).
    fn locate(&self, i: usize) -> (usize, f64) {
        let k = (i / SUB).min(self.t.len() - 2);
        let j = i - k * SUB;
        (k, j as f64 * (self.t[k + 1] - self.t[k]) / SUB as f64)
    }

    fn h(&self, k: usize) -> f64 {
        self.t[k + 1] - self.t[k]
    }

    fn derivative(&self, k: usize, u: f64) -> V3 {
        let h = self.h(k);
        V3::new(
            self.x[0].eval(k, h, u).1,
            self.x[1].eval(k, h, u).1,
            self.x[2].eval(k, h, u).1,
        )
    }

    fn tangent(&self, k: usize, u: f64) -> V3 {
        self.derivative(k, u).normalize()
    }

    /// Arclength between local parameters `a` and `b` of interval `k` (6-point Gauss).
    fn arc(&self, k: usize, a: f64, b: f64) -> f64 {
        let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
        G6.iter()
            .map(|(x, w)| w * r * self.derivative(k, m + r * x).norm())
            .sum()
    }

    /// Interval and local parameter of arclength `s` (clamped to the line).
    fn at_arclength(&self, s: f64) -> (usize, f64) {
        let s = s.clamp(0.0, self.length());
        let i = self
            .s
            .partition_point(|&x| x <= s)
            .clamp(1, self.s.len() - 1)
            - 1;
        let (k, u0) = self.locate(i);
        let hsub = self.h(k) / SUB as f64;
        let target = s - self.s[i];
        let seg = self.s[i + 1] - self.s[i];
        let mut u = u0 + hsub * (target / seg).clamp(0.0, 1.0);
        for _ in 0..30 {
            let f = self.arc(k, u0, u) - target;
            let du = f / self.derivative(k, u).norm();
            u = (u - du).clamp(u0, u0 + hsub);
            if du.abs() <= 1e-15 * self.h(k) {
                break;
            }
        }
        (k, u)
    }

    /// Position and section triad (columns `e1, e2, e3`) at arclength `s` (m).
    pub fn frame(&self, s: f64) -> (V3, Matrix3<f64>) {
        let (k, u) = self.at_arclength(s);
        let h = self.h(k);
        let x = V3::new(
            self.x[0].eval(k, h, u).0,
            self.x[1].eval(k, h, u).0,
            self.x[2].eval(k, h, u).0,
        );
        let e1 = self.tangent(k, u);
        let b2 = (self.e2 - e1 * e1.dot(&self.e2)).normalize();
        let b3 = e1.cross(&b2);
        let (sn, cs) = self.twist.eval(k, h, u).0.sin_cos();
        let e2 = b2 * cs + b3 * sn;
        (x, Matrix3::from_columns(&[e1, e2, e1.cross(&e2)]))
    }

    /// The twist rate and curvatures `[k1, k2, k3]` (rad/m) of the section triad at arclength `s`, in
    /// the section axes: the triad turns as `e_i' = K × e_i` along the line and `k_i = K · e_i`, the
    /// convention of the section analysis's `initial_curvature` (so `k3 = e2 · e1'`, `k2 = −e3 · e1'`,
    /// `k1 = e3 · e2'`). From the spline's first and second derivatives, no differencing: with `r' =
    /// dr/dt`, `e1' = (r'' − e1 (e1 · r'')) / |r'|²`; the hint frame `(b2, b3)` turns about `e1` at
    /// `τ = b3 · b2' = −(e1 · h)(b3 · e1') / |h − e1 (e1 · h)|` and the twist adds `φ' = (dφ/dt) / |r'|`,
    /// so `k1 = φ' + τ`. A natural spline has zero second derivative at its ends, so the line's
    /// curvature is zero there.
    pub fn curvature(&self, s: f64) -> [f64; 3] {
        let (k, u) = self.at_arclength(s);
        let h = self.h(k);
        let d1 = self.derivative(k, u);
        let d2 = V3::new(
            self.x[0].second(k, h, u),
            self.x[1].second(k, h, u),
            self.x[2].second(k, h, u),
        );
        let speed = d1.norm();
        let (_, q) = self.frame(s);
        let e1 = d1 / speed;
        let de1 = (d2 - e1 * e1.dot(&d2)) / (speed * speed);
        let v = self.e2 - e1 * e1.dot(&self.e2);
        let b3 = e1.cross(&v.normalize());
        let tau = -e1.dot(&self.e2) * b3.dot(&de1) / v.norm();
        let dphi = self.twist.eval(k, h, u).1 / speed;
        let (e2, e3) = (q.column(1).into_owned(), q.column(2).into_owned());
        [dphi + tau, -e3.dot(&de1), e2.dot(&de1)]
    }

    /// The arclength fraction of each key point.
    pub fn key_eta(&self) -> Vec<f64> {
        let l = self.length();
        (0..self.t.len()).map(|k| self.s[k * SUB] / l).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_points_make_a_straight_line_with_linear_twist() {
        let c = KeyCurve::new(
            &[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]],
            Some(&[0.0, 90.0]),
            V3::z(),
        )
        .unwrap();
        assert!((c.length() - 5.0).abs() < 1e-13);
        let (x, q) = c.frame(2.5);
        assert!((x - V3::new(1.5, 2.0, 0.0)).norm() < 1e-13);
        // half way, 45° of twist from the hint z toward e1 × z
        let e1 = V3::new(0.6, 0.8, 0.0);
        let want = (V3::z() + e1.cross(&V3::z())) / 2f64.sqrt();
        assert!((q.column(1) - want).norm() < 1e-13, "{q}");
    }

    #[test]
    fn key_points_on_a_circle_give_its_length_and_radius() {
        // 13 points on a quarter circle of radius 2: the spline's length is the arc's to the
        // interpolation error of a cubic spline, O(h^4)
        let n = 13;
        let pts: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_2 * k as f64 / (n - 1) as f64;
                [2.0 * a.sin(), 2.0 * (1.0 - a.cos()), 0.0]
            })
            .collect();
        let c = KeyCurve::new(&pts, None, V3::z()).unwrap();
        let want = std::f64::consts::PI;
        assert!((c.length() - want).abs() < 1e-4 * want, "{}", c.length());
        // the inverse map: the point at half the length is on the circle at 45°
        let (x, _) = c.frame(c.length() / 2.0);
        let r = (x - V3::new(0.0, 2.0, 0.0)).norm();
        assert!((r - 2.0).abs() < 1e-5, "{r}");
        assert!((x.x - x.y * 0.0 - 2.0 * std::f64::consts::FRAC_PI_4.sin()).abs() < 1e-5);
    }

    #[test]
    fn the_triad_turns_with_the_curvature_it_reports() {
        // a helix-like spatial curve with a twist: k from the spline's derivatives against the
        // triad's own change, e_i(s + δ) − e_i(s − δ) ≈ 2δ K × e_i, K = Σ k_i e_i (central differences)
        let pts: Vec<[f64; 3]> = (0..7)
            .map(|k| {
                let a = 0.4 * k as f64;
                [a.cos(), a.sin(), 0.3 * a]
            })
            .collect();
        let c = KeyCurve::new(
            &pts,
            Some(&[0.0, 10.0, 25.0, 30.0, 20.0, 5.0, 0.0]),
            V3::x(),
        )
        .unwrap();
        let d = 1e-5;
        for &s in &[0.3, 0.9, 1.7] {
            let k = c.curvature(s);
            let (_, q) = c.frame(s);
            let big_k = q * V3::new(k[0], k[1], k[2]);
            let (_, qa) = c.frame(s - d);
            let (_, qb) = c.frame(s + d);
            for i in 0..3 {
                let fd = (qb.column(i) - qa.column(i)) / (2.0 * d);
                let want = big_k.cross(&q.column(i));
                assert!(
                    (fd - want).norm() < 1e-6,
                    "s {s} e{}: {fd} vs {want}",
                    i + 1
                );
            }
        }
        // the natural end: zero curvature, the twist rate alone
        let k0 = c.curvature(0.0);
        assert!(k0[1].abs() < 1e-12 && k0[2].abs() < 1e-12, "{k0:?}");
    }

    #[test]
    fn bad_key_points_are_named() {
        let z = V3::z();
        assert_eq!(
            KeyCurve::new(&[[0.0; 3]], None, z).unwrap_err(),
            KeyCurveError::TooFew(1)
        );
        assert_eq!(
            KeyCurve::new(&[[0.0; 3], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], None, z).unwrap_err(),
            KeyCurveError::Coincident(2)
        );
        assert!(matches!(
            KeyCurve::new(&[[0.0; 3], [0.0, 0.0, 1.0]], None, z).unwrap_err(),
            KeyCurveError::HintParallel(_)
        ));
    }
}
