//! Wire representations of small matrices and their conversion to nalgebra.
//!
//! On the wire a matrix is row-major: `m[i][j]` is row `i`, column `j` (docs/conventions.md).
use nalgebra::{Matrix4, Matrix6, SMatrix, Vector6};

/// 6x6 matrix, row-major, in the order `[F1, F2, F3, M1, M2, M3]` x `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`
/// (stiffness) or `[v1, v2, v3, ω1, ω2, ω3]` (mass), unless the carrying field says otherwise.
pub type Mat6 = [[f64; 6]; 6];
/// 4x4 matrix, row-major, classical order `[γ11, κ1, κ2, κ3]`.
pub type Mat4 = [[f64; 4]; 4];
/// Positions of the classical strains `(γ11, κ1, κ2, κ3)` inside `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]` (and of
/// `(F1, M1, M2, M3)` inside the forces): the rows and columns of a [`Mat4`] inside a [`Mat6`].
pub const CLASSICAL: [usize; 4] = [0, 3, 4, 5];
/// 6-vector: strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` or forces `[F1, F2, F3, M1, M2, M3]`.
pub type Vec6 = [f64; 6];

pub fn mat6_to_na(m: &Mat6) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| m[i][j])
}

pub fn mat6_from_na(m: &Matrix6<f64>) -> Mat6 {
    rows(m)
}

pub fn mat4_to_na(m: &Mat4) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| m[i][j])
}

pub fn mat4_from_na(m: &Matrix4<f64>) -> Mat4 {
    rows(m)
}

/// The row-major wire form of a square matrix.
fn rows<const N: usize>(m: &SMatrix<f64, N, N>) -> [[f64; N]; N] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

pub fn vec6_to_na(v: &Vec6) -> Vector6<f64> {
    Vector6::from_column_slice(v)
}

pub fn vec6_from_na(v: &Vector6<f64>) -> Vec6 {
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_major_round_trip() {
        let mut m = [[0.0; 6]; 6];
        m[1][4] = 3.0;
        let n = mat6_to_na(&m);
        assert_eq!(n[(1, 4)], 3.0);
        assert_eq!(n[(4, 1)], 0.0);
        assert_eq!(mat6_from_na(&n), m);
    }
}
