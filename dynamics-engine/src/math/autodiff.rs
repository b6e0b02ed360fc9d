//! Forward-mode automatic differentiation for the consistent Newton tangent
//! (docs/theory/time-integration.md §7: "forward-mode AD over the element and constraint routines").
//!
//! Every residual routine (beam element, node inertia, constraint) is written once, generic over
//! [`Real`], on the small fixed-size types [`G3`] (3-vector) and [`G33`] (3x3, row-major). Instantiated
//! with `f64` it gives the residual; with [`Dual`] seeded in one local unknown it gives one column of the
//! exact local Jacobian. The sectional law enters through [`Real::law_forces`], which uses
//! `ConstitutiveLaw::tangent` for the derivative part, so the law itself stays `f64`.
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Vector3, Vector6};
use vamflex_law::ConstitutiveLaw;

/// Scalar usable in the residual routines.
pub trait Real:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    fn c(v: f64) -> Self;
    fn re(self) -> f64;
    /// `law.forces(e)` with the chain rule through `law.tangent(e)`.
    fn law_forces(law: &dyn ConstitutiveLaw, e: &[Self; 6]) -> [Self; 6];
}

impl Real for f64 {
    #[inline]
    fn c(v: f64) -> Self {
        v
    }
    #[inline]
    fn re(self) -> f64 {
        self
    }
    fn law_forces(law: &dyn ConstitutiveLaw, e: &[f64; 6]) -> [f64; 6] {
        let f = law.forces(&Vector6::from_column_slice(e));
        [f[0], f[1], f[2], f[3], f[4], f[5]]
    }
}

/// Dual number `v + d ε`, ε² = 0 (one directional derivative).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dual {
    pub v: f64,
    pub d: f64,
}

impl Dual {
    pub fn var(v: f64) -> Self {
        Dual { v, d: 1.0 }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let inv = 1.0 / o.v;
        Dual {
            v: self.v * inv,
            d: (self.d - self.v * inv * o.d) * inv,
        }
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: -self.d,
        }
    }
}
impl AddAssign for Dual {
    #[inline]
    fn add_assign(&mut self, o: Dual) {
        self.v += o.v;
        self.d += o.d;
    }
}
impl SubAssign for Dual {
    #[inline]
    fn sub_assign(&mut self, o: Dual) {
        self.v -= o.v;
        self.d -= o.d;
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: f64) -> Dual {
        Dual {
            v: self.v * o,
            d: self.d * o,
        }
    }
}
impl Div<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: f64) -> Dual {
        Dual {
            v: self.v / o,
            d: self.d / o,
        }
    }
}

impl Real for Dual {
    #[inline]
    fn c(v: f64) -> Self {
        Dual { v, d: 0.0 }
    }
    #[inline]
    fn re(self) -> f64 {
        self.v
    }
    fn law_forces(law: &dyn ConstitutiveLaw, e: &[Dual; 6]) -> [Dual; 6] {
        let ev = Vector6::from_fn(|i, _| e[i].v);
        let ed = Vector6::from_fn(|i, _| e[i].d);
        let f = law.forces(&ev);
        let df = if ed.iter().all(|&x| x == 0.0) {
            Vector6::zeros()
        } else {
            law.tangent(&ev) * ed
        };
        std::array::from_fn(|i| Dual { v: f[i], d: df[i] })
    }
}

/// Number of directional derivatives carried together by [`DualN`] when the Jacobian is built. The
/// value part of a residual routine is then computed once per LANES columns instead of once per
/// column; the derivative arithmetic dominates, so wider lanes stop paying (the measurement:
/// docs/notes/solver-performance.md).
pub const LANES: usize = 4;

/// Multi-direction dual number `v + Σ_l d_l ε_l` (ε_l ε_m = 0): `N` columns of the local Jacobian in
/// one evaluation of a residual routine. Same arithmetic as [`Dual`] lane by lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualN<const N: usize> {
    pub v: f64,
    pub d: [f64; N],
}

impl<const N: usize> Default for DualN<N> {
    fn default() -> Self {
        DualN {
            v: 0.0,
            d: [0.0; N],
        }
    }
}

impl<const N: usize> Add for DualN<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        DualN {
            v: self.v + o.v,
            d: std::array::from_fn(|i| self.d[i] + o.d[i]),
        }
    }
}
impl<const N: usize> Sub for DualN<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        DualN {
            v: self.v - o.v,
            d: std::array::from_fn(|i| self.d[i] - o.d[i]),
        }
    }
}
impl<const N: usize> Mul for DualN<N> {
    type Output = Self;
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)] // product rule
    fn mul(self, o: Self) -> Self {
        DualN {
            v: self.v * o.v,
            d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]),
        }
    }
}
impl<const N: usize> Div for DualN<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.v;
        let q = self.v / o.v;
        DualN {
            v: q,
            d: std::array::from_fn(|i| (self.d[i] - q * o.d[i]) * inv),
        }
    }
}
impl<const N: usize> Neg for DualN<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        DualN {
            v: -self.v,
            d: std::array::from_fn(|i| -self.d[i]),
        }
    }
}
impl<const N: usize> AddAssign for DualN<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.v += o.v;
        for i in 0..N {
            self.d[i] += o.d[i];
        }
    }
}
impl<const N: usize> SubAssign for DualN<N> {
    #[inline]
    fn sub_assign(&mut self, o: Self) {
        self.v -= o.v;
        for i in 0..N {
            self.d[i] -= o.d[i];
        }
    }
}
impl<const N: usize> Mul<f64> for DualN<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        DualN {
            v: self.v * o,
            d: std::array::from_fn(|i| self.d[i] * o),
        }
    }
}
impl<const N: usize> Div<f64> for DualN<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        DualN {
            v: self.v / o,
            d: std::array::from_fn(|i| self.d[i] / o),
        }
    }
}

impl<const N: usize> Real for DualN<N> {
    #[inline]
    fn c(v: f64) -> Self {
        DualN { v, d: [0.0; N] }
    }
    #[inline]
    fn re(self) -> f64 {
        self.v
    }
    fn law_forces(law: &dyn ConstitutiveLaw, e: &[Self; 6]) -> [Self; 6] {
        let ev = Vector6::from_fn(|i, _| e[i].v);
        let f = law.forces(&ev);
        let mut out: [Self; 6] = std::array::from_fn(|i| Self::c(f[i]));
        if e.iter().any(|x| x.d.iter().any(|&d| d != 0.0)) {
            let k = law.tangent(&ev);
            for (r, o) in out.iter_mut().enumerate() {
                for (c, ec) in e.iter().enumerate() {
                    let kc = k[(r, c)];
                    if kc != 0.0 {
                        for l in 0..N {
                            o.d[l] += kc * ec.d[l];
                        }
                    }
                }
            }
        }
        out
    }
}

/// Generic 3-vector.
#[derive(Clone, Copy, Debug)]
pub struct G3<T>(pub [T; 3]);

/// Generic 3x3 matrix, row-major `m[r][c]`.
#[derive(Clone, Copy, Debug)]
pub struct G33<T>(pub [[T; 3]; 3]);

impl<T: Real> G3<T> {
    #[inline]
    pub fn zero() -> Self {
        G3([T::c(0.0); 3])
    }
    #[inline]
    pub fn from_f(v: &Vector3<f64>) -> Self {
        G3([T::c(v[0]), T::c(v[1]), T::c(v[2])])
    }
    #[inline]
    pub fn from_slice(s: &[T]) -> Self {
        G3([s[0], s[1], s[2]])
    }
    #[inline]
    pub fn re(&self) -> Vector3<f64> {
        Vector3::new(self.0[0].re(), self.0[1].re(), self.0[2].re())
    }
    #[inline]
    pub fn dot(&self, o: &Self) -> T {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    #[inline]
    pub fn cross(&self, o: &Self) -> Self {
        let (a, b) = (&self.0, &o.0);
        G3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    #[inline]
    pub fn scale(&self, s: T) -> Self {
        G3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    #[inline]
    pub fn scalef(&self, s: f64) -> Self {
        G3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    /// Skew matrix `a~` with `a~ b = a × b`.
    #[inline]
    pub fn skew(&self) -> G33<T> {
        let z = T::c(0.0);
        let a = &self.0;
        G33([[z, -a[2], a[1]], [a[2], z, -a[0]], [-a[1], a[0], z]])
    }
    /// Outer product `a bᵀ`.
    #[inline]
    pub fn outer(&self, o: &Self) -> G33<T> {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| self.0[r] * o.0[c])
        }))
    }
}

impl<T: Real> Add for G3<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        G3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<T: Real> Sub for G3<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        G3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<T: Real> Neg for G3<T> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        G3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl<T: Real> AddAssign for G3<T> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        for i in 0..3 {
            self.0[i] += o.0[i];
        }
    }
}

impl<T: Real> G33<T> {
    #[inline]
    pub fn zero() -> Self {
        G33([[T::c(0.0); 3]; 3])
    }
    #[inline]
    pub fn identity() -> Self {
        let mut m = Self::zero();
        for i in 0..3 {
            m.0[i][i] = T::c(1.0);
        }
        m
    }
    #[inline]
    pub fn from_f(m: &Matrix3<f64>) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| T::c(m[(r, c)]))
        }))
    }
    #[inline]
    pub fn re(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.0[r][c].re())
    }
    #[inline]
    pub fn t(&self) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| self.0[c][r])
        }))
    }
    #[inline]
    pub fn mv(&self, v: &G3<T>) -> G3<T> {
        G3(std::array::from_fn(|r| {
            self.0[r][0] * v.0[0] + self.0[r][1] * v.0[1] + self.0[r][2] * v.0[2]
        }))
    }
    /// `selfᵀ v`.
    #[inline]
    pub fn tmv(&self, v: &G3<T>) -> G3<T> {
        G3(std::array::from_fn(|c| {
            self.0[0][c] * v.0[0] + self.0[1][c] * v.0[1] + self.0[2][c] * v.0[2]
        }))
    }
    #[inline]
    pub fn mm(&self, o: &Self) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                self.0[r][0] * o.0[0][c] + self.0[r][1] * o.0[1][c] + self.0[r][2] * o.0[2][c]
            })
        }))
    }
    #[inline]
    pub fn scale(&self, s: T) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| self.0[r][c] * s)
        }))
    }
    #[inline]
    pub fn col(&self, c: usize) -> G3<T> {
        G3([self.0[0][c], self.0[1][c], self.0[2][c]])
    }
    /// Inverse by the adjugate (the matrices inverted here, `(Q_i + Q_f)/2`, are well conditioned for
    /// step rotations below π).
    pub fn inverse(&self) -> Self {
        let m = &self.0;
        let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
        let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
        let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
        let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
        let inv = T::c(1.0) / det;
        G33([
            [
                c00 * inv,
                (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv,
                (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv,
            ],
            [
                c01 * inv,
                (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv,
                (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv,
            ],
            [
                c02 * inv,
                (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv,
                (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv,
            ],
        ])
    }
}

impl<T: Real> Add for G33<T> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| self.0[r][c] + o.0[r][c])
        }))
    }
}
impl<T: Real> Sub for G33<T> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        G33(std::array::from_fn(|r| {
            std::array::from_fn(|c| self.0[r][c] - o.0[r][c])
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_quotient_rule() {
        // d/dx (x^2 + 1)/(3x) at x = 2: ((2x)(3x) - 3(x^2+1))/(9x^2) = (24 - 15)/36 = 0.25 (calculus).
        let x = Dual::var(2.0);
        let y = (x * x + Dual::c(1.0)) / (x * 3.0);
        assert!((y.v - 5.0 / 6.0).abs() < 1e-15);
        assert!((y.d - 0.25).abs() < 1e-15);
    }

    #[test]
    fn multi_lane_dual_matches_single_lane() {
        // The same rational function as above differentiated along two lanes at once must give the
        // single-lane derivatives (quotient and product rules, lane by lane).
        let x = DualN::<2> {
            v: 2.0,
            d: [1.0, 0.0],
        };
        let z = DualN::<2> {
            v: 0.5,
            d: [0.0, 1.0],
        };
        let y = (x * x + DualN::c(1.0)) / (x * 3.0) * z - z / x;
        // ∂/∂x: 0.25·z + z/x² = 0.125 + 0.125; ∂/∂z: (x²+1)/(3x) − 1/x = 5/6 − 1/2
        assert!((y.d[0] - 0.25).abs() < 1e-15);
        assert!((y.d[1] - (5.0 / 6.0 - 0.5)).abs() < 1e-15);
        assert!((y.v - (5.0 / 12.0 - 0.25)).abs() < 1e-15);
    }

    #[test]
    fn adjugate_inverse() {
        let m = Matrix3::new(2.0, 0.3, -1.0, 0.1, 1.5, 0.2, 0.4, -0.7, 3.0);
        let inv = G33::<f64>::from_f(&m).inverse().re();
        assert!((inv * m - Matrix3::identity()).norm() < 1e-14);
    }
}
