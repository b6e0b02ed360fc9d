//! Assembly of the six cross-section FE matrices (`docs/theory/section-analysis.md` §2.1–2.2), Giavotto/BECAS names
//! with the VABS names in brackets:
//!
//! - `E` (D_hh) = ∫ (Γ_h N)ᵀ D (Γ_h N) dA      n×n, symmetric, singular (4 rigid modes)
//! - `R` (D_hε) = ∫ (Γ_h N)ᵀ D Γ_ε dA          n×6
//! - `A` (D_εε) = ∫ Γ_εᵀ D Γ_ε dA              6×6
//! - `C` (D_hl) = ∫ (Γ_h N)ᵀ D (Γ_l N) dA      n×n, not symmetric
//! - `L` (D_lε) = ∫ (Γ_l N)ᵀ D Γ_ε dA          n×6
//! - `M` (D_ll) = ∫ (Γ_l N)ᵀ D (Γ_l N) dA      n×n, symmetric
//!
//! 3-D engineering strain, Voigt `[11, 22, 33, 23, 13, 12]`:
//! `Γ = Γ_ε ψ + Γ_h w + Γ_l ∂w/∂x1` with
//! - `Γ_h w = (0, w2,2, w3,3, w2,3 + w3,2, w1,3, w1,2)` (in-plane derivatives),
//! - `Γ_l w' = (w1', 0, 0, 0, w3', w2')`,
//! - `Γ_ε` the rigid-section strain modes for `ψ = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]` (VABS order):
//!   row 11 = `[1, 0, 0, 0, x3, −x2]`, row 13 = `[0, 0, 1, x2, 0, 0]`, row 12 = `[0, 1, 0, −x3, 0, 0]`.
//!
//! The `n×n` matrices share one pattern (node adjacency in 3x3 blocks), built and stored once
//! ([`PatternMatrix`]); element contributions
//! are added in place, so memory is O(nnz) instead of O(triplets). `R`, `L` and the constraint/rigid-mode
//! columns are `n×6` dense column blocks (never an `n×n` dense matrix).
// Index loops over small fixed arrays (nodes, dof components, strain modes) read as the equations do.
#![allow(clippy::needless_range_loop)]
use crate::element::MAX_NODES;
use crate::model::{ModelElement, QuadPoint, SectionModel};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::Mat;
use nalgebra::Matrix6;
use std::sync::Arc;

/// Number of rigid-section strains `ψ`.
pub const NPSI: usize = 6;

/// An `n×n` CSC matrix whose sparsity pattern is shared (behind an `Arc`) with the other matrices of the
/// section: `E`, `C` and `M` have the same node-adjacency pattern, so it is stored once (at 10^5 Q8
/// elements the index arrays are ~350 MB each). Same accessors as faer's `SparseColMat`.
#[derive(Debug, Clone)]
pub struct PatternMatrix {
    pattern: Arc<SymbolicSparseColMat<usize>>,
    values: Vec<f64>,
}

impl PatternMatrix {
    /// A matrix on `pattern` with `values` in its entry order.
    pub fn new(pattern: Arc<SymbolicSparseColMat<usize>>, values: Vec<f64>) -> Self {
        assert_eq!(
            pattern.row_idx().len(),
            values.len(),
            "one value per pattern entry"
        );
        Self { pattern, values }
    }
    pub fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMat::as_ref(&*self.pattern)
    }
    /// The shared pattern.
    pub fn pattern(&self) -> &Arc<SymbolicSparseColMat<usize>> {
        &self.pattern
    }
    pub fn val(&self) -> &[f64] {
        &self.values
    }
    pub fn nrows(&self) -> usize {
        self.pattern.nrows()
    }
    pub fn ncols(&self) -> usize {
        self.pattern.ncols()
    }
    pub fn as_ref(&self) -> SparseColMatRef<'_, usize, f64> {
        SparseColMatRef::new(SymbolicSparseColMat::as_ref(&*self.pattern), &self.values)
    }
    /// The values alone (this matrix's hold on the shared pattern is released).
    pub fn into_values(self) -> Vec<f64> {
        self.values
    }
    /// An owned faer copy (pattern included).
    pub fn to_sparse_col_mat(&self) -> SparseColMat<usize, f64> {
        SparseColMat::new((*self.pattern).clone(), self.values.clone())
    }
}

/// The assembled operators of one section (module doc for the definitions).
#[derive(Debug, Clone)]
pub struct SectionMatrices {
    pub e: PatternMatrix,
    pub c: PatternMatrix,
    pub m: PatternMatrix,
    pub r: Mat<f64>,
    pub l: Mat<f64>,
    pub a: Matrix6<f64>,
    /// Nodal values of the six "rigid" warping modes, columns `[w1 = 1, w2 = 1, w3 = 1,
    /// (w2, w3) = (−x3, x2), w1 = x2, w1 = x3]`. The first four span the null space of `E` (§2.3); the last
    /// two (out-of-plane rotations) are equivalent to the shear strains `2γ12`, `2γ13` of `ψ`.
    pub modes: Mat<f64>,
    /// Area-weighted constraint columns `∫ Nᵀ m_k dA` of the six modes (`H Ψ` of §2.3).
    pub constraints: Mat<f64>,
    /// Every element is split ([`split_element`]): `C` is exactly zero within `w1` and within
    /// `(w2, w3)`, `M` between them.
    pub split: bool,
}

/// Rigid-section strain matrix `Γ_ε` rows 11, 13 and 12 (the other rows are zero) at `(x2, x3)`.
#[inline]
pub fn gamma_eps_rows(x2: f64, x3: f64) -> [[f64; 6]; 3] {
    [
        [1.0, 0.0, 0.0, 0.0, x3, -x2],
        [0.0, 0.0, 1.0, x2, 0.0, 0.0],
        [0.0, 1.0, 0.0, -x3, 0.0, 0.0],
    ]
}
/// Voigt rows of the nonzero rows of `Γ_ε` (11, 13, 12).
pub const GAMMA_EPS_VOIGT: [usize; 3] = [0, 4, 5];

/// Nonzeros of column `3a + c` of `Γ_h N`: two `(voigt row, value)` pairs.
#[inline]
pub fn gamma_h_col(p: &QuadPoint, a: usize, c: usize) -> [(usize, f64); 2] {
    let [d2, d3] = p.dn[a];
    match c {
        0 => [(4, d3), (5, d2)],
        1 => [(1, d2), (3, d3)],
        _ => [(2, d3), (3, d2)],
    }
}

/// The nonzero of column `3a + c` of `Γ_l N`: `(voigt row, value)`.
#[inline]
pub fn gamma_l_col(p: &QuadPoint, a: usize, c: usize) -> (usize, f64) {
    let n = p.n[a];
    match c {
        0 => (0, n),
        1 => (5, n),
        _ => (4, n),
    }
}

/// Node-adjacency pattern of the `n×n` matrices in 3x3 blocks, in flat (CSR-like) storage: the sorted
/// neighbours of node `b` are `adj[off[b]..off[b + 1]]` (two allocations in all instead of one per node).
struct Pattern {
    adj: Vec<usize>,
    /// start of node column block `b`: entries `9·off[b] ..`
    off: Vec<usize>,
    /// Per element (stride `stride²`), entry `la·stride + lb`: the position of the element's node
    /// `la` among the sorted neighbours of its node `lb`, so that assembly finds each node-pair block
    /// without searching (see [`Pattern::element_base`]).
    elpos: Vec<u32>,
    /// Largest node count of the mesh's elements ([`max_nodes`]): a Q8 mesh keeps 81 entries per element
    /// (a fixed `MAX_NODES² = 256` would triple the array).
    stride: usize,
}

/// Largest node count of `model`'s elements.
fn max_nodes(model: &SectionModel) -> usize {
    model
        .elements
        .iter()
        .map(|el| el.nodes.len())
        .max()
        .unwrap_or(0)
}

impl Pattern {
    fn new(nn: usize, elements: &[&[usize]]) -> Self {
        // node → incident elements
        let mut start = vec![0usize; nn + 1];
        for el in elements {
            for &a in el.iter() {
                start[a + 1] += 1;
            }
        }
        for b in 0..nn {
            start[b + 1] += start[b];
        }
        let mut cursor = start.clone();
        let mut incident = vec![0usize; start[nn]];
        for (e, el) in elements.iter().enumerate() {
            for &a in el.iter() {
                incident[cursor[a]] = e;
                cursor[a] += 1;
            }
        }
        let mut mark = vec![usize::MAX; nn];
        let mut adj = Vec::with_capacity(4 * start[nn]);
        let mut off = Vec::with_capacity(nn + 1);
        let stride = elements.iter().map(|el| el.len()).max().unwrap_or(0);
        debug_assert!(stride <= MAX_NODES);
        let el_stride = stride * stride;
        let mut elpos = vec![0u32; el_stride * elements.len()];
        // position of each node in the current node's neighbour list (valid for the current list only)
        let mut pos_in_list = vec![0u32; nn];
        for b in 0..nn {
            off.push(adj.len());
            let first = adj.len();
            let incident_b = &incident[start[b]..start[b + 1]];
            for &e in incident_b {
                for &a in elements[e].iter() {
                    if mark[a] != b {
                        mark[a] = b;
                        adj.push(a);
                    }
                }
            }
            adj[first..].sort_unstable();
            for (k, &a) in adj[first..].iter().enumerate() {
                pos_in_list[a] = k as u32;
            }
            for &e in incident_b {
                let nodes = elements[e];
                for (lb, _) in nodes.iter().enumerate().filter(|(_, &x)| x == b) {
                    for (la, &a) in nodes.iter().enumerate() {
                        elpos[el_stride * e + stride * la + lb] = pos_in_list[a];
                    }
                }
            }
        }
        off.push(adj.len());
        Pattern {
            adj,
            off,
            elpos,
            stride,
        }
    }

    /// Value index of entry (row `3a + r`, column `3b + c`) for the nodes `a`, `b` at local positions
    /// `la`, `lb` of element `e`: `element_base(e, la, lb, b) + 3c·len(b) + r` (as [`Pattern::base`]).
    #[inline]
    fn element_base(&self, e: usize, la: usize, lb: usize, b: usize) -> usize {
        let s = self.stride;
        9 * self.off[b] + 3 * self.elpos[s * (s * e + la) + lb] as usize
    }

    /// Number of neighbours of node `b` (itself included).
    #[inline]
    fn len(&self, b: usize) -> usize {
        self.off[b + 1] - self.off[b]
    }

    /// Sorted neighbour nodes of node `b` (itself included).
    #[inline]
    fn neighbours(&self, b: usize) -> &[usize] {
        &self.adj[self.off[b]..self.off[b + 1]]
    }

    fn symbolic(&self) -> SymbolicSparseColMat<usize> {
        let nn = self.off.len() - 1;
        let n = 3 * nn;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(9 * self.off[nn]);
        col_ptr.push(0);
        for b in 0..nn {
            // the three columns of node `b` have the same rows: built once, copied twice
            let first = row_idx.len();
            row_idx.extend(
                self.neighbours(b)
                    .iter()
                    .flat_map(|&a| [3 * a, 3 * a + 1, 3 * a + 2]),
            );
            let end = row_idx.len();
            col_ptr.push(end);
            for _c in 1..3 {
                row_idx.extend_from_within(first..end);
                col_ptr.push(row_idx.len());
            }
        }
        // each column lists the node triples of the sorted, duplicate-free neighbours of `b`
        sorted_pattern(n, n, col_ptr, row_idx)
    }

    /// Value index of entry (row `3a + r`, column `3b + c`) is `base(a, b) + 3c·len(b) + r`.
    #[inline]
    fn base(&self, a: usize, b: usize) -> usize {
        let pos = self
            .neighbours(b)
            .binary_search(&a)
            .expect("pattern contains element pairs");
        9 * self.off[b] + 3 * pos
    }
}

/// `true` when no element's `D` couples the out-of-plane shear strains of `w1` (Voigt 13, 12) to the
/// in-plane strains of `(w2, w3)` (22, 33, 23), as for isotropic and orthotropic elements in the beam
/// axes: every `w1`–`(w2, w3)` entry of `E` is then a sum of products with a zero factor, an exact zero.
#[cfg(test)]
pub fn w1_decoupled(model: &SectionModel) -> bool {
    w1_decoupled_d(model.elements.iter().map(|el| &el.d))
}

/// [`w1_decoupled`] of the elements' beam-frame stiffness matrices `ds`.
pub fn w1_decoupled_d<'a>(mut ds: impl Iterator<Item = &'a Matrix6<f64>>) -> bool {
    ds.all(|d| {
        [4, 5]
            .iter()
            .all(|&r| [1, 2, 3].iter().all(|&c| d[(r, c)] == 0.0))
    })
}

/// Voigt row of `∂w_c/∂x_k` in `Γ_h` (`k = 0`: ∂/∂x2, `k = 1`: ∂/∂x3), as in [`gamma_h_col`].
const H_ROW: [[usize; 2]; 3] = [[5, 4], [1, 3], [3, 2]];
/// Voigt row of `w_c'` in `Γ_l`, as in [`gamma_l_col`].
const L_ROW: [usize; 3] = [0, 5, 4];

/// `Γ_ε` (rows 11, 13, 12 of [`gamma_eps_rows`]) as coefficients of `φ = (1, x2, x3)`:
/// `Γ_ε[row][q] = Σ_m G_EPS[row][q][m] φ_m`, full Voigt row index.
const fn gamma_eps_linear() -> [[[f64; 3]; 6]; 6] {
    let mut g = [[[0.0; 3]; 6]; 6];
    g[0][0][0] = 1.0; // γ11 → 1
    g[0][4][2] = 1.0; // κ2 → x3
    g[0][5][1] = -1.0; // κ3 → −x2
    g[4][2][0] = 1.0; // 2γ13 → 1
    g[4][3][1] = 1.0; // κ1 → x2
    g[5][1][0] = 1.0; // 2γ12 → 1
    g[5][3][2] = -1.0; // κ1 → −x3
    g
}
const G_EPS: [[[f64; 3]; 6]; 6] = gamma_eps_linear();

/// Gauss sums of one element that every operator is a linear combination of (`D` is constant per
/// element): with `∂_k = ∂/∂x_k` (k = 2, 3 → 0, 1) and `φ = (1, x2, x3)`,
/// `kk[2k+l][a][b] = Σ w ∂_kN_a ∂_lN_b`, `gk[k][a][b] = Σ w ∂_kN_a N_b`, `nab[a][b] = Σ w N_a N_b`,
/// `q[k][a][m] = Σ w ∂_kN_a φ_m`, `pm[a][m] = Σ w N_a φ_m`, `phi[m][m'] = Σ w φ_m φ_m'`.
/// Of the symmetric sums (`kk[0]`, `kk[3]`, `nab`) only the upper triangle `a ≤ b` is formed, and
/// `kk[2] = kk[1]ᵀ` is not stored (`EMoments::k22`, `k23`, `k33`): the element loops visit each node
/// pair once with `a ≤ b` and read the transposes they need.
/// The same Gauss rule as a point-by-point assembly, reordered: about 4x fewer flops for Q8.
/// Split in the sums `E` and `A` need ([`EMoments`]), those of `R` and the constraints ([`RMoments`])
/// and those of `C`, `M`, `L` ([`CmMoments`]), so that the groups can be assembled on two threads.
///
/// `N` is the array size (at least the element's node count, [`Width`]): [`Q8_NODES`] on meshes of
/// elements up to Q8, [`SMALL_NODES`] up to Q9, [`MAX_NODES`] on meshes with Q16 elements, so that the
/// common meshes do not zero and walk 16x16 arrays (the assembly functions dispatch once per mesh).
struct EMoments<const N: usize> {
    /// `kk[0]`, `kk[1]`, `kk[3]` of the sums above (`kk[2][a][b] = kk[1][b][a]`); of `kk[0]` and
    /// `kk[3]` only the upper triangle `a ≤ b` (the rest stays zero and is never read).
    k22: [[f64; N]; N],
    k23: [[f64; N]; N],
    k33: [[f64; N]; N],
    phi: [[f64; 3]; 3],
}

/// The sums of [`EMoments`]'s list that `R` and the constraint columns need (`q`, `pm`), apart from
/// those of `E` and `A`: a streamed assembly of one group does not form the other's.
struct RMoments<const N: usize> {
    q: [[[f64; 3]; N]; 2],
    pm: [[f64; 3]; N],
}

struct CmMoments<const N: usize> {
    gk: [[[f64; N]; N]; 2],
    /// Upper triangle `a ≤ b` only (the rest stays zero and is never read).
    nab: [[f64; N]; N],
    pm: [[f64; 3]; N],
}

/// Array size of the per-element sums on meshes whose elements have at most 9 nodes (all but Q16).
const SMALL_NODES: usize = 9;

/// Array size of the per-element sums on meshes of elements of at most 8 nodes (Q8, and Q8 mixed with
/// smaller elements): a Q8 element then runs the loops of constant length ([`EMoments::new`]).
const Q8_NODES: usize = 8;

/// The array size of the per-element sums of a mesh whose largest element has `max_nodes` nodes: the
/// assembly functions dispatch once per mesh on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Width {
    /// [`Q8_NODES`]
    Eight,
    /// [`SMALL_NODES`]
    Nine,
    /// [`MAX_NODES`]
    Sixteen,
}

impl Width {
    fn of(max_nodes: usize) -> Self {
        if max_nodes <= Q8_NODES {
            Width::Eight
        } else if max_nodes <= SMALL_NODES {
            Width::Nine
        } else {
            Width::Sixteen
        }
    }
}

/// `[∂N/∂x2]`, `[∂N/∂x3]` of a point as two arrays (first `N` nodes).
#[inline]
fn split_dn<const N: usize>(p: &QuadPoint) -> ([f64; N], [f64; N]) {
    (
        std::array::from_fn(|b| p.dn[b][0]),
        std::array::from_fn(|b| p.dn[b][1]),
    )
}

impl<const N: usize> EMoments<N> {
    fn new(points: &[QuadPoint], nn: usize) -> Self {
        // an element of exactly `N` nodes gets loops of constant length (unrolled, no bounds checks):
        // the same sums in the same order
        if nn == N {
            Self::accumulate(points, N)
        } else {
            Self::accumulate(points, nn)
        }
    }

    #[inline(always)]
    fn accumulate(points: &[QuadPoint], nn: usize) -> Self {
        debug_assert!(nn <= N);
        let mut mo = EMoments {
            k22: [[0.0; N]; N],
            k23: [[0.0; N]; N],
            k33: [[0.0; N]; N],
            phi: [[0.0; 3]; 3],
        };
        for p in points {
            let w = p.weight;
            let f = [1.0, p.x2, p.x3];
            let (d2v, d3v) = split_dn::<N>(p);
            for a in 0..nn {
                let (w2, w3) = (w * d2v[a], w * d3v[a]);
                for b in 0..nn {
                    mo.k23[a][b] += w2 * d3v[b];
                }
                // symmetric in (a, b): upper triangle only
                for b in a..nn {
                    mo.k22[a][b] += w2 * d2v[b];
                    mo.k33[a][b] += w3 * d3v[b];
                }
            }
            for m in 0..3 {
                for m2 in 0..3 {
                    mo.phi[m][m2] += w * f[m] * f[m2];
                }
            }
        }
        mo
    }
}

impl<const N: usize> RMoments<N> {
    fn new(points: &[QuadPoint], nn: usize) -> Self {
        // as `EMoments::new`
        if nn == N {
            Self::accumulate(points, N)
        } else {
            Self::accumulate(points, nn)
        }
    }

    #[inline(always)]
    fn accumulate(points: &[QuadPoint], nn: usize) -> Self {
        debug_assert!(nn <= N);
        let mut mo = RMoments {
            q: [[[0.0; 3]; N]; 2],
            pm: [[0.0; 3]; N],
        };
        for p in points {
            let w = p.weight;
            let f = [1.0, p.x2, p.x3];
            for a in 0..nn {
                let (wn, w2, w3) = (w * p.n[a], w * p.dn[a][0], w * p.dn[a][1]);
                for m in 0..3 {
                    mo.q[0][a][m] += w2 * f[m];
                    mo.q[1][a][m] += w3 * f[m];
                    mo.pm[a][m] += wn * f[m];
                }
            }
        }
        mo
    }
}

impl<const N: usize> CmMoments<N> {
    fn new(points: &[QuadPoint], nn: usize) -> Self {
        // as `EMoments::new`
        if nn == N {
            Self::accumulate(points, N)
        } else {
            Self::accumulate(points, nn)
        }
    }

    #[inline(always)]
    fn accumulate(points: &[QuadPoint], nn: usize) -> Self {
        debug_assert!(nn <= N);
        let mut mo = CmMoments {
            gk: [[[0.0; N]; N]; 2],
            nab: [[0.0; N]; N],
            pm: [[0.0; 3]; N],
        };
        for p in points {
            let w = p.weight;
            let f = [1.0, p.x2, p.x3];
            let nv = &p.n;
            let (d2v, d3v) = split_dn::<N>(p);
            for a in 0..nn {
                let (wn, w2, w3) = (w * nv[a], w * d2v[a], w * d3v[a]);
                for b in 0..nn {
                    mo.gk[0][a][b] += w2 * nv[b];
                    mo.gk[1][a][b] += w3 * nv[b];
                }
                for b in a..nn {
                    mo.nab[a][b] += wn * nv[b];
                }
                for m in 0..3 {
                    mo.pm[a][m] += wn * f[m];
                }
            }
        }
        mo
    }
}

/// The non-zero coefficients of [`G_EPS`] as `(row r, mode q, φ-index m, value)`: each `(q, m)` has at
/// most one row with a non-zero coefficient (seven in all).
const G_EPS_NONZEROS: [(usize, usize, usize, f64); 7] = [
    (0, 0, 0, 1.0),
    (0, 4, 2, 1.0),
    (0, 5, 1, -1.0),
    (4, 2, 0, 1.0),
    (4, 3, 1, 1.0),
    (5, 1, 0, 1.0),
    (5, 3, 2, -1.0),
];

/// `t[s][q][m] = Σ_r D[s, r] G_EPS[r][q][m]`: `D·Γ_ε` as `φ`-coefficients.
///
/// Only the seven non-zero coefficients of `Γ_ε` ([`G_EPS_NONZEROS`]) are visited. The sum over `r`
/// starting from `0.0` that this replaces ends, for an entry with one non-zero coefficient `g` in row
/// `r`, at `0.0 + g·D[s, r]` (the other terms are signed zeros, which leave a non-zero sum and `+0.0`
/// unchanged), and at `+0.0` for the others: the same bits (`d_gamma_eps_is_the_sum_over_the_rows`).
fn d_gamma_eps(d: &Matrix6<f64>) -> [[[f64; 3]; 6]; 6] {
    let mut t = [[[0.0; 3]; 6]; 6];
    for (s, ts) in t.iter_mut().enumerate() {
        for &(rr, q, m, g) in &G_EPS_NONZEROS {
            ts[q][m] = 0.0 + g * d[(s, rr)];
        }
    }
    t
}

/// For mode `qi`, the non-zero coefficients of `Γ_ε` in the order `r ∈ [0, 4, 5]`, then `m`:
/// `(r, m, G_EPS[r][qi][m])`, at most two per mode; `len` of them.
struct ModeCoefficients {
    len: usize,
    entries: [(usize, usize, f64); 2],
}

/// [`ModeCoefficients`] of the six modes, in the order the `A` sums of [`WarpingSums::add_parts`] visit
/// them (rows 0, 4, 5, then `φ`-index).
const fn mode_coefficients() -> [ModeCoefficients; 6] {
    let mut out = [const {
        ModeCoefficients {
            len: 0,
            entries: [(0, 0, 0.0); 2],
        }
    }; 6];
    let rows = [0usize, 4, 5];
    let mut qi = 0;
    while qi < 6 {
        let mut k = 0;
        while k < 3 {
            let rr = rows[k];
            let mut m = 0;
            while m < 3 {
                let g = G_EPS[rr][qi][m];
                if g != 0.0 {
                    let len = out[qi].len;
                    out[qi].entries[len] = (rr, m, g);
                    out[qi].len = len + 1;
                }
                m += 1;
            }
            k += 1;
        }
        qi += 1;
    }
    out
}
const MODE_COEFFICIENTS: [ModeCoefficients; 6] = mode_coefficients();

/// One element's share of `A`: `A[q][q'] = Σ_r Σ_m G_EPS[r][q][m] Σ_m' t[r][q'][m'] φφ[m][m']` with
/// `t = D·Γ_ε` ([`d_gamma_eps`]) and `φφ` the element's `φ`-moments (`EMoments::phi`).
///
/// Over the non-zero `G_EPS[r][q][m]` only ([`MODE_COEFFICIENTS`], in the order `r`, then `m`), with the
/// inner sums formed once per `(r, q', m)`: each term is the expression of a loop over every `(r, m)`
/// that skips the zero coefficients, summed in the same order, so the same bits
/// (`a_sums_are_the_loop_over_all_coefficients`).
fn a_sums(t: &[[[f64; 3]; 6]; 6], phi: &[[f64; 3]; 3]) -> [[f64; 6]; 6] {
    let mut tphi = [[[0.0; 3]; 6]; 6]; // tphi[r][q'][m] = Σ_m' t[r][q'][m'] φφ[m][m']
    for rr in [0usize, 4, 5] {
        for qj in 0..6 {
            for m in 0..3 {
                let mut tp = 0.0;
                for m2 in 0..3 {
                    tp += t[rr][qj][m2] * phi[m][m2];
                }
                tphi[rr][qj][m] = tp;
            }
        }
    }
    let mut a = [[0.0; 6]; 6];
    for (qi, coefficients) in MODE_COEFFICIENTS.iter().enumerate() {
        let coefficients = &coefficients.entries[..coefficients.len];
        for qj in 0..6 {
            let mut s = 0.0;
            for &(rr, m, gq) in coefficients {
                s += gq * tphi[rr][qj][m];
            }
            a[qi][qj] = s;
        }
    }
    a
}

/// A CSC pattern from `col_ptr` (`ncols + 1` nondecreasing offsets, the last one `row_idx.len()`) and
/// `row_idx` whose every column the caller built with strictly increasing rows below `nrows`, as faer's
/// invariants require. `new_checked` would verify that with a pass over every row index (2 % of a
/// seed-mesh analysis, docs/notes/section-speed.md); the callers guarantee it by construction (each says
/// why), and the library's unit tests, compiled with `cfg(test)`, still verify it at every call.
pub(crate) fn sorted_pattern(
    nrows: usize,
    ncols: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
) -> SymbolicSparseColMat<usize> {
    if cfg!(test) {
        return SymbolicSparseColMat::new_checked(nrows, ncols, col_ptr, None, row_idx);
    }
    // SAFETY: the invariants of `SymbolicSparseColMat` are this function's contract (above); faer
    // still checks the lengths of `col_ptr` and `row_idx`
    unsafe { SymbolicSparseColMat::new_unchecked(nrows, ncols, col_ptr, None, row_idx) }
}

/// The node-adjacency pattern that `E`, `C` and `M` share, built once per section.
pub struct SharedPattern {
    pat: Pattern,
    symbolic: Arc<SymbolicSparseColMat<usize>>,
    node_graph: SymbolicSparseColMat<usize>,
}

impl SharedPattern {
    pub fn new(model: &SectionModel) -> Self {
        let elements: Vec<&[usize]> = model.elements.iter().map(|el| &el.nodes[..]).collect();
        Self::from_connectivity(model.nodes.len(), &elements)
    }

    /// The pattern of a mesh with `nn` nodes and these element node lists (the model keeps the mesh's
    /// node and element order, so a validated mesh gives the pattern of its model).
    pub fn from_connectivity(nn: usize, elements: &[&[usize]]) -> Self {
        let pat = Pattern::new(nn, elements);
        let symbolic = Arc::new(pat.symbolic());
        // `Pattern::new` sorts each node's neighbours and keeps each once
        let node_graph = sorted_pattern(nn, nn, pat.off.clone(), pat.adj.clone());
        SharedPattern {
            pat,
            symbolic,
            node_graph,
        }
    }
    /// The `n×n` CSC pattern (node blocks of 3x3, see [`Pattern`]).
    pub fn symbolic(&self) -> &Arc<SymbolicSparseColMat<usize>> {
        &self.symbolic
    }
    /// The node adjacency (`nodes × nodes`, each node its own neighbour, sorted): neighbour `k` of node
    /// `b` has its entries in column `3b + c` at `col_ptr[3b + c] + 3k ..`.
    pub fn node_graph(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.node_graph.as_ref()
    }
    fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }
    /// Value index of the entry (row `3a + r`, column `3b + c`) of the `n×n` pattern, for the nodes
    /// `a`, `b` at local positions `la`, `lb` of element `e` (no search).
    #[inline]
    pub(crate) fn element_entry(
        &self,
        e: usize,
        la: usize,
        lb: usize,
        b: usize,
        r: usize,
        c: usize,
    ) -> usize {
        self.pat.element_base(e, la, lb, b) + 3 * c * self.pat.len(b) + r
    }
}

/// The operators of the warping problem alone, `E`, `R`, `A`, the rigid modes and the constraint
/// columns: everything the factorization needs (module doc for the definitions).
pub struct WarpingOperator {
    pub e: PatternMatrix,
    pub r: Mat<f64>,
    pub a: Matrix6<f64>,
    pub modes: Mat<f64>,
    pub constraints: Mat<f64>,
}

/// The warping operator borrowed from a [`WarpingOperator`] or a [`SectionMatrices`].
#[derive(Clone, Copy)]
pub struct WarpingView<'a> {
    pub e: &'a PatternMatrix,
    pub r: &'a Mat<f64>,
    pub a: &'a Matrix6<f64>,
    pub modes: &'a Mat<f64>,
    pub constraints: &'a Mat<f64>,
}

impl WarpingOperator {
    pub fn view(&self) -> WarpingView<'_> {
        WarpingView {
            e: &self.e,
            r: &self.r,
            a: &self.a,
            modes: &self.modes,
            constraints: &self.constraints,
        }
    }
}

impl SectionMatrices {
    pub fn warping_view(&self) -> WarpingView<'_> {
        WarpingView {
            e: &self.e,
            r: &self.r,
            a: &self.a,
            modes: &self.modes,
            constraints: &self.constraints,
        }
    }
}

/// The coupling operators `C`, `M` and `L` (module doc), assembled apart from [`WarpingOperator`].
pub struct CouplingOperators {
    pub c: PatternMatrix,
    pub m: PatternMatrix,
    pub l: Mat<f64>,
    /// Every element is split ([`split_element`]).
    pub split: bool,
}

/// Assemble all operators of `model` (sequentially; `analysis` runs the two halves on two threads).
///
/// Per element, the Gauss sums of [`EMoments`] / [`CmMoments`] are formed once and each 3x3 node-pair
/// block is `E_ab[c][d] = Σ_kl D[h(c,k), h(d,l)] kk[kl][a][b]`, `C_ab[c][d] = Σ_k D[h(c,k), l(d)] gk[k][a][b]`,
/// `M_ab[c][d] = D[l(c), l(d)] nab[a][b]` (`h`, `l` the Voigt rows of `Γ_h`, `Γ_l`); `R`, `L`, `A` and the
/// constraint columns likewise from the `φ`-moments.
pub fn assemble(model: &SectionModel) -> SectionMatrices {
    let pat = SharedPattern::new(model);
    let w = assemble_warping(model, &pat);
    let cm = assemble_coupling(model, &pat);
    SectionMatrices::from_parts(w, cm)
}

impl SectionMatrices {
    /// The six operators from their two halves.
    pub fn from_parts(w: WarpingOperator, cm: CouplingOperators) -> Self {
        SectionMatrices {
            e: w.e,
            c: cm.c,
            m: cm.m,
            r: w.r,
            l: cm.l,
            a: w.a,
            modes: w.modes,
            constraints: w.constraints,
            split: cm.split,
        }
    }
}

/// `E`, `R`, `A`, rigid modes and constraint columns of `model` on the shared pattern.
pub fn assemble_warping(model: &SectionModel, sp: &SharedPattern) -> WarpingOperator {
    assemble_warping_with(model, sp, true)
}

/// [`assemble_warping`], leaving out the exact zeros of split elements when `allow_split`.
fn assemble_warping_with(
    model: &SectionModel,
    sp: &SharedPattern,
    allow_split: bool,
) -> WarpingOperator {
    match Width::of(max_nodes(model)) {
        Width::Eight => assemble_warping_n::<Q8_NODES>(model, sp, allow_split),
        Width::Nine => assemble_warping_n::<SMALL_NODES>(model, sp, allow_split),
        Width::Sixteen => assemble_warping_n::<MAX_NODES>(model, sp, allow_split),
    }
}

/// [`assemble_warping_with`] with per-element sums of array size `N` ([`EMoments`]).
fn assemble_warping_n<const N: usize>(
    model: &SectionModel,
    sp: &SharedPattern,
    allow_split: bool,
) -> WarpingOperator {
    let mut sums = WarpingSums::new(model.ndof, sp.nnz());
    for (ie, el) in model.elements.iter().enumerate() {
        sums.add::<N>(sp, ie, el, allow_split);
    }
    sums.finish(sp, &model.nodes)
}

/// The running sums of [`assemble_warping`]: `E`'s values, `R`, `A` and the constraint columns, to which
/// elements are added one at a time ([`WarpingAssembler`] streams them).
struct WarpingSums {
    ev: Vec<f64>,
    r: Mat<f64>,
    a: Matrix6<f64>,
    cons: Mat<f64>,
}

impl WarpingSums {
    fn new(n: usize, nnz: usize) -> Self {
        Self::of_parts(n, nnz, WarpingParts::All)
    }

    /// Sums of `parts` only (the others stay empty).
    fn of_parts(n: usize, nnz: usize, parts: WarpingParts) -> Self {
        let (with_e, with_r) = parts.flags();
        let nr = if with_r { n } else { 0 };
        WarpingSums {
            ev: vec![0.0; if with_e { nnz } else { 0 }],
            r: Mat::<f64>::zeros(nr, NPSI),
            a: Matrix6::<f64>::zeros(),
            cons: Mat::<f64>::zeros(nr, NPSI),
        }
    }

    /// Add element `ie` of the mesh (its index selects its entries of the pattern).
    fn add<const N: usize>(
        &mut self,
        sp: &SharedPattern,
        ie: usize,
        el: &ModelElement,
        allow_split: bool,
    ) {
        self.add_parts::<N>(Some(&sp.pat), ie, el, allow_split, WarpingParts::All);
    }

    /// [`WarpingSums::add`] of `parts` only: each part is the same sums in the same order whatever the
    /// others.
    fn add_parts<const N: usize>(
        &mut self,
        pat: Option<&Pattern>,
        ie: usize,
        el: &ModelElement,
        allow_split: bool,
        parts: WarpingParts,
    ) {
        let (with_e, with_r) = parts.flags();
        let nn = el.nodes.len();
        let d = &el.d;
        let t = d_gamma_eps(d);
        if with_e {
            let mo = EMoments::<N>::new(&el.points, nn);
            if let Some(pat) = pat {
                let mut dh = [[[[0.0; 2]; 3]; 2]; 3]; // dh[c][k][d][l] = D[h(c,k), h(d,l)]
                for c in 0..3 {
                    for k in 0..2 {
                        for dd in 0..3 {
                            for ll in 0..2 {
                                dh[c][k][dd][ll] = d[(H_ROW[c][k], H_ROW[dd][ll])];
                            }
                        }
                    }
                }
                if allow_split && split_element(d) {
                    add_e_blocks::<true, N>(&mut self.ev, pat, ie, &el.nodes, &mo, &dh)
                } else {
                    add_e_blocks::<false, N>(&mut self.ev, pat, ie, &el.nodes, &mo, &dh)
                }
            }
            let a = a_sums(&t, &mo.phi);
            for qi in 0..6 {
                for qj in 0..6 {
                    self.a[(qi, qj)] += a[qi][qj];
                }
            }
        }
        if with_r {
            let mo = RMoments::<N>::new(&el.points, nn);
            // an element adds one term to each of its entries of `R` and of the constraint columns,
            // so the loops run column by column (on slices) with the same sums
            for qq in 0..NPSI {
                let col = self.r.col_as_slice_mut(qq);
                for (k, &node) in el.nodes.iter().enumerate() {
                    for c in 0..3 {
                        let (h0, h1) = (H_ROW[c][0], H_ROW[c][1]);
                        let mut sr = 0.0;
                        for m in 0..3 {
                            sr += t[h0][qq][m] * mo.q[0][k][m] + t[h1][qq][m] * mo.q[1][k][m];
                        }
                        col[3 * node + c] += sr;
                    }
                }
            }
            // Area-weighted constraint columns ∫ N_a m dA of the six modes (the `modes` of
            // `finish`): entry `(column, component, subtract, φ-moment m)` adds `±pm[a][m]` at
            // row `3a + component` of each node `a`.
            const CONS: [(usize, usize, bool, usize); NPSI + 1] = [
                (0, 0, false, 0),
                (1, 1, false, 0),
                (2, 2, false, 0),
                (3, 1, true, 2),
                (3, 2, false, 1),
                (4, 0, false, 1),
                (5, 0, false, 2),
            ];
            for &(q, comp, subtract, m) in &CONS {
                let col = self.cons.col_as_slice_mut(q);
                for (k, &node) in el.nodes.iter().enumerate() {
                    if subtract {
                        col[3 * node + comp] -= mo.pm[k][m];
                    } else {
                        col[3 * node + comp] += mo.pm[k][m];
                    }
                }
            }
        }
    }

    /// The operator: `E` on `sp`'s pattern, the rigid modes at `nodes`.
    fn finish(self, sp: &SharedPattern, nodes: &[[f64; 2]]) -> WarpingOperator {
        let n = self.r.nrows();
        let mut modes = Mat::<f64>::zeros(n, NPSI);
        // column by column on slices: w1 = 1, w2 = 1, w3 = 1
        for q in 0..3 {
            let col = modes.col_as_slice_mut(q);
            for i in 0..nodes.len() {
                col[3 * i + q] = 1.0;
            }
        }
        // the rotation (w2, w3) = (−x3, x2)
        let col = modes.col_as_slice_mut(3);
        for (i, x) in nodes.iter().enumerate() {
            col[3 * i + 1] = -x[1];
            col[3 * i + 2] = x[0];
        }
        // w1 = x2, w1 = x3
        for (q, coordinate) in [(4, 0), (5, 1)] {
            let col = modes.col_as_slice_mut(q);
            for (i, x) in nodes.iter().enumerate() {
                col[3 * i] = x[coordinate];
            }
        }
        WarpingOperator {
            e: PatternMatrix::new(sp.symbolic.clone(), self.ev),
            r: self.r,
            a: (self.a + self.a.transpose()) * 0.5,
            modes,
            constraints: self.cons,
        }
    }
}

/// [`assemble_warping`] of elements handed over one at a time, for an analysis that builds each
/// element's integration points, adds it and drops it instead of storing the whole model
/// (`analysis::analyze_properties`). The same sums in the same order as [`assemble_warping`] on the
/// model of those elements, so the same bits.
pub(crate) struct WarpingAssembler<'a> {
    /// The shared pattern (needed for `E` only).
    sp: Option<&'a SharedPattern>,
    width: Width,
    parts: WarpingParts,
    sums: WarpingSums,
}

/// Which sums a [`WarpingAssembler`] forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WarpingParts {
    /// `E`, `R`, `A` and the constraint columns.
    All,
    /// `E` and `A`.
    EAndA,
    /// `R` and the constraint columns.
    RAndConstraints,
}

impl WarpingParts {
    /// `(E and A, R and the constraints)`.
    fn flags(self) -> (bool, bool) {
        match self {
            WarpingParts::All => (true, true),
            WarpingParts::EAndA => (true, false),
            WarpingParts::RAndConstraints => (false, true),
        }
    }
}

impl<'a> WarpingAssembler<'a> {
    /// For `ndof` unknowns, elements of at most `max_nodes` nodes, the sums of `parts`; `E` (in
    /// `parts`) on the shared pattern `sp`.
    ///
    /// # Panics
    /// If `parts` has `E` and `sp` is `None`.
    pub(crate) fn new(
        sp: Option<&'a SharedPattern>,
        ndof: usize,
        max_nodes: usize,
        parts: WarpingParts,
    ) -> Self {
        let nnz = match (sp, parts.flags().0) {
            (Some(sp), true) => sp.nnz(),
            (None, true) => panic!("E needs the shared pattern"),
            (_, false) => 0,
        };
        WarpingAssembler {
            sp,
            width: Width::of(max_nodes),
            parts,
            sums: WarpingSums::of_parts(ndof, nnz, parts),
        }
    }

    /// Add element `ie` (the mesh's element index, in increasing order from 0).
    pub(crate) fn add(&mut self, ie: usize, el: &ModelElement) {
        let pat = self.sp.map(|sp| &sp.pat);
        let (sums, parts) = (&mut self.sums, self.parts);
        match self.width {
            Width::Eight => sums.add_parts::<Q8_NODES>(pat, ie, el, true, parts),
            Width::Nine => sums.add_parts::<SMALL_NODES>(pat, ie, el, true, parts),
            Width::Sixteen => sums.add_parts::<MAX_NODES>(pat, ie, el, true, parts),
        }
    }

    /// `E` on the shared pattern (`None` unless its part was summed), `R`, `A` (zero unless its part
    /// was summed) and the constraint columns (`n×6`, or `0×6` unless their part was summed).
    pub(crate) fn finish_parts(self) -> (Option<PatternMatrix>, Mat<f64>, Matrix6<f64>, Mat<f64>) {
        let WarpingSums { ev, r, a, cons } = self.sums;
        let e = match (self.sp, self.parts.flags().0) {
            (Some(sp), true) => Some(PatternMatrix::new(sp.symbolic.clone(), ev)),
            _ => None,
        };
        (e, r, (a + a.transpose()) * 0.5, cons)
    }
}

/// The material blocks the `C` and `M` element loops read: `dc[c][k][d] = D[h(c, k), l(d)]` and
/// `dm[c][d] = D[l(c), l(d)]` (`H_ROW`, `L_ROW`: the Voigt rows of the in-plane and axial derivatives).
fn cm_material_blocks(d: &Matrix6<f64>) -> ([[[f64; 3]; 2]; 3], [[f64; 3]; 3]) {
    let mut dc = [[[0.0; 3]; 2]; 3];
    let mut dm = [[0.0; 3]; 3];
    for c in 0..3 {
        for k in 0..2 {
            for dd in 0..3 {
                dc[c][k][dd] = d[(H_ROW[c][k], L_ROW[dd])];
            }
        }
        for dd in 0..3 {
            dm[c][dd] = d[(L_ROW[c], L_ROW[dd])];
        }
    }
    (dc, dm)
}

/// `true` when the element's `D` couples no out-of-plane shear strain of `w1` (Voigt 13, 12) to an
/// in-plane strain of `(w2, w3)` (22, 33, 23), nor `ε11` to the out-of-plane shears: isotropic and
/// orthotropic elements in the beam axes. Then every `w1`–`(w2, w3)` entry of `E`, every `w1`–`w1` and
/// `(w2, w3)`–`(w2, w3)` entry of `C` and every `w1`–`(w2, w3)` entry of `M` is a sum of products with a
/// zero factor: an exact zero, which the zeroed values already hold, so the split assembly that leaves
/// them out gives the same bits.
fn split_element(d: &Matrix6<f64>) -> bool {
    [4, 5]
        .iter()
        .all(|&r| [0, 1, 2, 3].iter().all(|&c| d[(r, c)] == 0.0))
}

/// Whether the (component `ci`, component `cj`) block entry of `E` can be non-zero; for a split element
/// ([`split_element`]) only within `w1` and within `(w2, w3)`.
#[inline(always)]
fn e_couples<const SPLIT: bool>(ci: usize, cj: usize) -> bool {
    !SPLIT || ((ci == 0) == (cj == 0))
}

/// The pattern positions of one element's node-pair blocks ([`Pattern::element_base`]) with the
/// per-node lookups done once per element instead of once per pair: `col[j] = 9·off[node j]`,
/// `len[j]` its neighbour count, and the element's slice of `Pattern::elpos`.
struct ElementBlocks<'p, const N: usize> {
    col: [usize; N],
    len: [usize; N],
    elpos: &'p [u32],
    stride: usize,
}

impl<'p, const N: usize> ElementBlocks<'p, N> {
    #[inline(always)]
    fn new(pat: &'p Pattern, ie: usize, nodes: &[usize]) -> Self {
        debug_assert!(nodes.len() <= N);
        let s = pat.stride;
        ElementBlocks {
            col: std::array::from_fn(|j| nodes.get(j).map_or(0, |&b| 9 * pat.off[b])),
            len: std::array::from_fn(|j| nodes.get(j).map_or(0, |&b| pat.len(b))),
            elpos: &pat.elpos[s * s * ie..s * s * (ie + 1)],
            stride: s,
        }
    }

    /// `Pattern::element_base(ie, la, lb, nodes[lb])`: where the block of the element's nodes `la`
    /// (row) and `lb` (column) starts.
    #[inline(always)]
    fn base(&self, la: usize, lb: usize) -> usize {
        self.col[lb] + 3 * self.elpos[self.stride * la + lb] as usize
    }
}

/// The `E` blocks of element `ie` (nodes `nodes`, Gauss sums `mo`, `dh[c][k][d][l] = D[h(c,k), h(d,l)]`).
/// `E` is symmetric (D is exactly symmetric, `kk[0]` and `kk[3]` are symmetric, `kk[2] = kk[1]ᵀ`): each
/// node pair's 3x3 block is computed once, for local nodes `in_ ≤ jn` (so from the upper triangles of
/// [`EMoments`]), and written to (a, b) and, transposed, to (b, a).
fn add_e_blocks<const SPLIT: bool, const N: usize>(
    ev: &mut [f64],
    pat: &Pattern,
    ie: usize,
    nodes: &[usize],
    mo: &EMoments<N>,
    dh: &[[[[f64; 2]; 3]; 2]; 3],
) {
    let eb = ElementBlocks::<N>::new(pat, ie, nodes);
    for (jn, &b) in nodes.iter().enumerate() {
        let lenb = eb.len[jn];
        for (in_, &ai) in nodes.iter().enumerate().take(jn + 1) {
            let lena = eb.len[in_];
            let (b_ab, b_ba) = (eb.base(in_, jn), eb.base(jn, in_));
            if cfg!(test) {
                // a binary search per node pair: checked by the library's unit tests, not in the
                // dev-profile builds that are measured (docs/notes/section-speed.md)
                assert_eq!((b_ab, b_ba), (pat.base(ai, b), pat.base(b, ai)));
            }
            // kk[0..4][in_][jn], `in_ ≤ jn`
            let kab = [
                mo.k22[in_][jn],
                mo.k23[in_][jn],
                mo.k23[jn][in_],
                mo.k33[in_][jn],
            ];
            for cj in 0..3 {
                let off = b_ab + 3 * cj * lenb;
                let off_t = b_ba + cj; // entry (row 3b + cj, col 3a + ci) at b_ba + 3·ci·lena + cj
                for ci in 0..3 {
                    if !e_couples::<SPLIT>(ci, cj) {
                        continue;
                    }
                    let h = &dh[ci];
                    let e = h[0][cj][0] * kab[0]
                        + h[0][cj][1] * kab[1]
                        + h[1][cj][0] * kab[2]
                        + h[1][cj][1] * kab[3];
                    ev[off + ci] += e;
                    if in_ != jn {
                        ev[off_t + 3 * ci * lena] += e;
                    }
                }
            }
        }
    }
}

/// The `C` and `M` blocks of element `ie` (`dc[c][k][d] = D[h(c,k), l(d)]`, `dm[c][d] = D[l(c), l(d)]`).
/// `M` is symmetric like `E` (one block per node pair, written twice); `C` is not: both of its blocks are
/// computed. For a split element ([`split_element`]) `C` only couples `w1` to `(w2, w3)` and `M` does not.
#[allow(clippy::too_many_arguments)]
fn add_cm_blocks<const SPLIT: bool, const N: usize>(
    cv: &mut [f64],
    mv: &mut [f64],
    pat: &Pattern,
    ie: usize,
    nodes: &[usize],
    mo: &CmMoments<N>,
    dc: &[[[f64; 3]; 2]; 3],
    dm: &[[f64; 3]; 3],
) {
    let eb = ElementBlocks::<N>::new(pat, ie, nodes);
    for (jn, &b) in nodes.iter().enumerate() {
        let lenb = eb.len[jn];
        for (in_, &ai) in nodes.iter().enumerate().take(jn + 1) {
            let lena = eb.len[in_];
            let (b_ab, b_ba) = (eb.base(in_, jn), eb.base(jn, in_));
            if cfg!(test) {
                // a binary search per node pair: checked by the library's unit tests, not in the
                // dev-profile builds that are measured (docs/notes/section-speed.md)
                assert_eq!((b_ab, b_ba), (pat.base(ai, b), pat.base(b, ai)));
            }
            let gab = [mo.gk[0][in_][jn], mo.gk[1][in_][jn]];
            let gba = [mo.gk[0][jn][in_], mo.gk[1][jn][in_]];
            let nab = mo.nab[in_][jn];
            for cj in 0..3 {
                let off = b_ab + 3 * cj * lenb;
                let off_t = b_ba + cj;
                for ci in 0..3 {
                    let t = off_t + 3 * ci * lena;
                    let within = e_couples::<SPLIT>(ci, cj);
                    if !SPLIT || within {
                        let m = dm[ci][cj] * nab;
                        mv[off + ci] += m;
                        if in_ != jn {
                            mv[t] += m;
                        }
                    }
                    if !SPLIT || !within {
                        cv[off + ci] += dc[ci][0][cj] * gab[0] + dc[ci][1][cj] * gab[1];
                        if in_ != jn {
                            // C_ba[cj][ci] = Σ_k D[h(cj,k), l(ci)] gk[k][b][a]
                            cv[t] += dc[cj][0][ci] * gba[0] + dc[cj][1][ci] * gba[1];
                        }
                    }
                }
            }
        }
    }
}

/// The terms of one element (nodes `nodes`, `φ`-moments `pm`, `t = D·Γ_ε` of [`d_gamma_eps`]) added to
/// `L` (n×6). The element adds one term to each of its entries, so the loops run column by column (on
/// slices) with the same sums as entry by entry.
fn add_l(l: &mut Mat<f64>, nodes: &[usize], pm: &[[f64; 3]], t: &[[[f64; 3]; 6]; 6]) {
    for qq in 0..NPSI {
        let col = l.col_as_slice_mut(qq);
        for (k, &node) in nodes.iter().enumerate() {
            for c in 0..3 {
                let lr = L_ROW[c];
                let mut sl = 0.0;
                for m in 0..3 {
                    sl += t[lr][qq][m] * pm[k][m];
                }
                col[3 * node + c] += sl;
            }
        }
    }
}

/// `C`, `M` and `L` of `model` on the shared pattern.
pub fn assemble_coupling(model: &SectionModel, sp: &SharedPattern) -> CouplingOperators {
    assemble_coupling_with(model, sp, true)
}

/// [`assemble_coupling`], leaving out the exact zeros of split elements when `allow_split`.
fn assemble_coupling_with(
    model: &SectionModel,
    sp: &SharedPattern,
    allow_split: bool,
) -> CouplingOperators {
    match Width::of(max_nodes(model)) {
        Width::Eight => assemble_coupling_n::<Q8_NODES>(model, sp, allow_split),
        Width::Nine => assemble_coupling_n::<SMALL_NODES>(model, sp, allow_split),
        Width::Sixteen => assemble_coupling_n::<MAX_NODES>(model, sp, allow_split),
    }
}

/// [`assemble_coupling_with`] with per-element sums of array size `N` ([`CmMoments`]).
fn assemble_coupling_n<const N: usize>(
    model: &SectionModel,
    sp: &SharedPattern,
    allow_split: bool,
) -> CouplingOperators {
    let n = model.ndof;
    let pat = &sp.pat;
    let (mut cv, mut mv) = (vec![0.0; sp.nnz()], vec![0.0; sp.nnz()]);
    let mut l = Mat::<f64>::zeros(n, NPSI);
    let mut split = true;
    for (ie, el) in model.elements.iter().enumerate() {
        let nn = el.nodes.len();
        let d = &el.d;
        let mo = CmMoments::<N>::new(&el.points, nn);
        let (dc, dm) = cm_material_blocks(d);
        let t = d_gamma_eps(d);
        let split_el = allow_split && split_element(d);
        split &= split_el;
        if split_el {
            add_cm_blocks::<true, N>(&mut cv, &mut mv, pat, ie, &el.nodes, &mo, &dc, &dm);
        } else {
            add_cm_blocks::<false, N>(&mut cv, &mut mv, pat, ie, &el.nodes, &mo, &dc, &dm);
        }
        add_l(&mut l, &el.nodes, &mo.pm, &t);
    }
    CouplingOperators {
        c: PatternMatrix::new(sp.symbolic.clone(), cv),
        m: PatternMatrix::new(sp.symbolic.clone(), mv),
        l,
        split,
    }
}

/// `C z`, `Cᵀ z`, `M z` for an n×4 block `z`, and `L`, without assembling `C` and `M`: each element's
/// 3x3 node-pair blocks (the same formulas as [`assemble_coupling`]) are applied to `z` and dropped, so
/// no n×n values are stored (`analysis::analyze_properties`). Elements are handed over one at a time.
/// `L` is the same sums in the same order as [`assemble_coupling`] (same bits); the products sum the
/// element contributions in element order instead of summing the assembled entries first, so they
/// agree with the products of the assembled `C`, `M` to round-off.
pub(crate) struct CouplingProducts<'z> {
    width: Width,
    z: [&'z [f64]; 4],
    cz: Mat<f64>,
    ctz: Mat<f64>,
    mz: Mat<f64>,
    l: Mat<f64>,
}

impl<'z> CouplingProducts<'z> {
    /// For the n×4 block `z`, elements of at most `max_nodes` nodes.
    pub(crate) fn new(z: &'z Mat<f64>, max_nodes: usize) -> Self {
        let n = z.nrows();
        debug_assert_eq!(z.ncols(), 4);
        CouplingProducts {
            width: Width::of(max_nodes),
            z: std::array::from_fn(|q| z.col_as_slice(q)),
            cz: Mat::<f64>::zeros(n, 4),
            ctz: Mat::<f64>::zeros(n, 4),
            mz: Mat::<f64>::zeros(n, 4),
            l: Mat::<f64>::zeros(n, NPSI),
        }
    }

    /// Add one element (in the mesh's element order, `L` is the same bits as [`assemble_coupling`]'s).
    pub(crate) fn add(&mut self, el: &ModelElement) {
        match self.width {
            Width::Eight => self.add_n::<Q8_NODES>(el),
            Width::Nine => self.add_n::<SMALL_NODES>(el),
            Width::Sixteen => self.add_n::<MAX_NODES>(el),
        }
    }

    fn add_n<const N: usize>(&mut self, el: &ModelElement) {
        let nn = el.nodes.len();
        let d = &el.d;
        let mo = CmMoments::<N>::new(&el.points, nn);
        let (dc, dm) = cm_material_blocks(d);
        let t = d_gamma_eps(d);
        if split_element(d) {
            self.apply_blocks::<true, N>(&el.nodes, &mo, &dc, &dm);
        } else {
            self.apply_blocks::<false, N>(&el.nodes, &mo, &dc, &dm);
        }
        add_l(&mut self.l, &el.nodes, &mo.pm, &t);
    }

    /// The entries of [`add_cm_blocks`], applied to `z` instead of stored.
    fn apply_blocks<const SPLIT: bool, const N: usize>(
        &mut self,
        nodes: &[usize],
        mo: &CmMoments<N>,
        dc: &[[[f64; 3]; 2]; 3],
        dm: &[[f64; 3]; 3],
    ) {
        let z = self.z;
        let (cz, ctz, mz) = (&mut self.cz, &mut self.ctz, &mut self.mz);
        let mut add = |row: usize, col: usize, c: f64, m: f64| {
            for q in 0..4 {
                cz[(row, q)] += c * z[q][col];
                ctz[(col, q)] += c * z[q][row];
                mz[(row, q)] += m * z[q][col];
            }
        };
        for (jn, &b) in nodes.iter().enumerate() {
            for (in_, &ai) in nodes.iter().enumerate().take(jn + 1) {
                let gab = [mo.gk[0][in_][jn], mo.gk[1][in_][jn]];
                let gba = [mo.gk[0][jn][in_], mo.gk[1][jn][in_]];
                let nab = mo.nab[in_][jn];
                for cj in 0..3 {
                    for ci in 0..3 {
                        let within = e_couples::<SPLIT>(ci, cj);
                        let m = if !SPLIT || within {
                            dm[ci][cj] * nab
                        } else {
                            0.0
                        };
                        let (c_ab, c_ba) = if !SPLIT || !within {
                            (
                                dc[ci][0][cj] * gab[0] + dc[ci][1][cj] * gab[1],
                                dc[cj][0][ci] * gba[0] + dc[cj][1][ci] * gba[1],
                            )
                        } else {
                            (0.0, 0.0)
                        };
                        // entry (3a + ci, 3b + cj) and, off the diagonal block, (3b + cj, 3a + ci)
                        add(3 * ai + ci, 3 * b + cj, c_ab, m);
                        if in_ != jn {
                            add(3 * b + cj, 3 * ai + ci, c_ba, m);
                        }
                    }
                }
            }
        }
    }

    /// `[C z, Cᵀ z]` (n×4 each), `zᵀ M z` (4x4, as `giavotto` forms it from `M z`) and `L` (n×6).
    pub(crate) fn finish(self) -> ([Mat<f64>; 2], nalgebra::DMatrix<f64>, Mat<f64>) {
        let z = self.z;
        let zmz = nalgebra::DMatrix::from_fn(4, 4, |i, j| {
            crate::dense::dot(z[i], self.mz.col_as_slice(j))
        });
        ([self.cz, self.ctz], zmz, self.l)
    }
}

/// `y += A x` for a CSC matrix and a dense block `x` (n×k).
pub fn spmm_add(a: &PatternMatrix, x: &Mat<f64>, y: &mut Mat<f64>) {
    let cp = a.symbolic().col_ptr();
    let ri = a.symbolic().row_idx();
    let v = a.val();
    for k in 0..x.ncols() {
        let xs = x.col_as_slice(k);
        let ys = y.col_as_slice_mut(k);
        for (j, &xj) in xs.iter().enumerate().take(a.ncols()) {
            if xj == 0.0 {
                continue;
            }
            for p in cp[j]..cp[j + 1] {
                ys[ri[p]] += v[p] * xj;
            }
        }
    }
}

/// `y += Aᵀ x` for a CSC matrix and a dense block `x`.
pub fn spmm_t_add(a: &PatternMatrix, x: &Mat<f64>, y: &mut Mat<f64>) {
    let cp = a.symbolic().col_ptr();
    let ri = a.symbolic().row_idx();
    let v = a.val();
    for k in 0..x.ncols() {
        let xs = x.col_as_slice(k);
        let ys = y.col_as_slice_mut(k);
        for (j, yj) in ys.iter_mut().enumerate().take(a.ncols()) {
            let mut s = 0.0;
            for p in cp[j]..cp[j + 1] {
                s += v[p] * xs[ri[p]];
            }
            *yj += s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh_gen::{self, ElementKind};
    use shared::Material;

    fn bits(v: &[f64]) -> Vec<u64> {
        // +0.0 and −0.0 are the same entry of an operator (a skipped `+= 0·x` may leave either)
        v.iter().map(|x| (x + 0.0).to_bits()).collect()
    }

    /// The loop over every row of `Γ_ε` that [`d_gamma_eps`] replaced (the oracle).
    fn d_gamma_eps_reference(d: &Matrix6<f64>) -> [[[f64; 3]; 6]; 6] {
        let mut t = [[[0.0; 3]; 6]; 6];
        for (s, ts) in t.iter_mut().enumerate() {
            for rr in [0usize, 4, 5] {
                let dsr = d[(s, rr)];
                for q in 0..6 {
                    for m in 0..3 {
                        ts[q][m] += dsr * G_EPS[rr][q][m];
                    }
                }
            }
        }
        t
    }

    /// The loop over every `(r, m)` that [`a_sums`] replaced (the oracle).
    fn a_sums_reference(t: &[[[f64; 3]; 6]; 6], phi: &[[f64; 3]; 3]) -> [[f64; 6]; 6] {
        let mut a = [[0.0; 6]; 6];
        for qi in 0..6 {
            for qj in 0..6 {
                let mut s = 0.0;
                for rr in [0usize, 4, 5] {
                    for m in 0..3 {
                        let gq = G_EPS[rr][qi][m];
                        if gq == 0.0 {
                            continue;
                        }
                        let mut tp = 0.0;
                        for m2 in 0..3 {
                            tp += t[rr][qj][m2] * phi[m][m2];
                        }
                        s += gq * tp;
                    }
                }
                a[qi][qj] = s;
            }
        }
        a
    }

    /// Beam-frame stiffness matrices to test the element kernels on: isotropic, an orthotropic ply in
    /// the beam axes (split), the same ply at 30° and 45° and tilted out of the plane (fully coupled),
    /// and a dense matrix with negative entries and signed zeros.
    fn test_stiffnesses() -> Vec<Matrix6<f64>> {
        let iso = crate::material::isotropic_stiffness(70e9, 0.33);
        let ply = crate::mesh_gen::test_support::cfrp();
        let ply_c = crate::material::material_stiffness("ply", &ply).unwrap();
        let mut out = vec![iso];
        for (theta1, theta3) in [(0.0, 0.0), (0.0, 30.0), (0.0, 45.0), (20.0, -60.0)] {
            out.push(crate::material::beam_frame_stiffness(
                &ply_c, theta1, theta3,
            ));
        }
        out.push(Matrix6::from_fn(|i, j| {
            let v = ((i * 7 + j * 3) % 11) as f64 - 5.0;
            if v == 0.0 {
                -0.0
            } else {
                v * 1.3e9
            }
        }));
        out
    }

    fn all_bits<const A: usize, const B: usize, const C: usize>(
        t: &[[[f64; C]; B]; A],
    ) -> Vec<u64> {
        t.iter().flatten().flatten().map(|x| x.to_bits()).collect()
    }

    /// `D·Γ_ε` from the seven non-zero coefficients is the loop over all rows, bit for bit (signed
    /// zeros included).
    #[test]
    fn d_gamma_eps_is_the_sum_over_the_rows() {
        for d in test_stiffnesses() {
            assert_eq!(
                all_bits(&d_gamma_eps(&d)),
                all_bits(&d_gamma_eps_reference(&d))
            );
        }
    }

    /// An element's share of `A` from the non-zero coefficients of `Γ_ε` is the loop over all of them,
    /// bit for bit, on the `φ`-moments of real elements (Q8, T6, Q16 on a rectangle).
    #[test]
    fn a_sums_are_the_loop_over_all_coefficients() {
        let iso = Material::Isotropic {
            E: 70e9,
            nu: 0.33,
            rho: 2700.0,
        };
        let mut checked = 0;
        for kind in [ElementKind::Quad8, ElementKind::Tri6, ElementKind::Quad16] {
            let mesh = mesh_gen::rectangle(0.1, 0.05, 3, 2, kind, "iso", iso.clone()).unwrap();
            let model = SectionModel::build(&mesh).unwrap();
            for el in &model.elements {
                let mo = EMoments::<MAX_NODES>::new(&el.points, el.nodes.len());
                for d in test_stiffnesses() {
                    let t = d_gamma_eps(&d);
                    let (a, a_ref) = (a_sums(&t, &mo.phi), a_sums_reference(&t, &mo.phi));
                    assert_eq!(all_bits(&[a]), all_bits(&[a_ref]));
                    checked += 1;
                }
            }
        }
        assert!(checked > 0);
    }

    /// Leaving out the couplings that split (isotropic, orthotropic) elements cannot have changes no
    /// value of `E`, `C`, `M`, `R`, `L`: an invariant of the implementation, so bit for bit. Mixed mesh
    /// of an isotropic and an anisotropic (45° ply, so not split) material, Q8, T6 and Q16 elements (arrays of 9 and 16 nodes).
    #[test]
    fn the_split_assembly_leaves_out_only_exact_zeros() {
        let iso = Material::Isotropic {
            E: 70e9,
            nu: 0.33,
            rho: 2700.0,
        };
        for (kind, theta3) in [
            (ElementKind::Quad8, 0.0),
            (ElementKind::Tri6, 45.0),
            (ElementKind::Quad16, 0.0),
            (ElementKind::Quad16, 45.0),
        ] {
            let mut mesh = mesh_gen::rectangle(0.1, 0.05, 6, 3, kind, "iso", iso.clone()).unwrap();
            mesh.materials
                .insert("ply".into(), crate::mesh_gen::test_support::cfrp());
            for el in mesh.elements.iter_mut().step_by(3) {
                el.material = "ply".into();
                el.theta3_deg = theta3;
            }
            let model = SectionModel::build(&mesh).unwrap();
            let sp = SharedPattern::new(&model);
            let (w_split, w_full) = (
                assemble_warping_with(&model, &sp, true),
                assemble_warping_with(&model, &sp, false),
            );
            let (c_split, c_full) = (
                assemble_coupling_with(&model, &sp, true),
                assemble_coupling_with(&model, &sp, false),
            );
            assert_eq!(bits(w_split.e.val()), bits(w_full.e.val()));
            assert_eq!(bits(c_split.c.val()), bits(c_full.c.val()));
            assert_eq!(bits(c_split.m.val()), bits(c_full.m.val()));
            for q in 0..NPSI {
                assert_eq!(
                    bits(w_split.r.col_as_slice(q)),
                    bits(w_full.r.col_as_slice(q))
                );
                assert_eq!(
                    bits(c_split.l.col_as_slice(q)),
                    bits(c_full.l.col_as_slice(q))
                );
            }
            // the 45° ply couples w1 to (w2, w3): that mesh is not split as a whole
            assert_eq!(c_split.split, theta3 == 0.0);
            assert!(!c_full.split);
        }
    }
}
