//! Assembly of the six cross-section FE matrices (`section-analysis.md` §2.1–2.2), Giavotto/BECAS names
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
//! The `n×n` matrices share one pattern (node adjacency in 3x3 blocks), built once; element contributions
//! are added in place, so memory is O(nnz) instead of O(triplets). `R`, `L` and the constraint/rigid-mode
//! columns are `n×6` dense column blocks (never an `n×n` dense matrix).
use crate::model::{QuadPoint, SectionModel};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;
use nalgebra::Matrix6;

/// Number of rigid-section strains `ψ`.
pub const NPSI: usize = 6;
/// Indices of the classical strains `[γ11, κ1, κ2, κ3]` inside `ψ`.
pub const CLASSICAL: [usize; 4] = [0, 3, 4, 5];

/// The assembled operators of one section (module doc for the definitions).
#[derive(Debug, Clone)]
pub struct SectionMatrices {
    pub e: SparseColMat<usize, f64>,
    pub c: SparseColMat<usize, f64>,
    pub m: SparseColMat<usize, f64>,
    pub r: Mat<f64>,
    pub l: Mat<f64>,
    pub a: Matrix6<f64>,
    /// Nodal values of the six "rigid" warping modes, columns `[w1 = 1, w2 = 1, w3 = 1,
    /// (w2, w3) = (−x3, x2), w1 = x2, w1 = x3]`. The first four span the null space of `E` (§2.3); the last
    /// two (out-of-plane rotations) are equivalent to the shear strains `2γ12`, `2γ13` of `ψ`.
    pub modes: Mat<f64>,
    /// Area-weighted constraint columns `∫ Nᵀ m_k dA` of the six modes (`H Ψ` of §2.3).
    pub constraints: Mat<f64>,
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

/// Node-adjacency pattern of the `n×n` matrices in 3x3 blocks.
struct Pattern {
    adj: Vec<Vec<usize>>,
    /// start of node column block `b`: entries `9·off[b] ..`
    off: Vec<usize>,
}

impl Pattern {
    fn new(model: &SectionModel) -> Self {
        let nn = model.nodes.len();
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nn];
        for el in &model.elements {
            for &b in &el.nodes {
                adj[b].extend_from_slice(&el.nodes);
            }
        }
        let mut off = Vec::with_capacity(nn + 1);
        let mut acc = 0;
        for l in adj.iter_mut() {
            l.sort_unstable();
            l.dedup();
            off.push(acc);
            acc += l.len();
        }
        off.push(acc);
        Pattern { adj, off }
    }

    fn symbolic(&self) -> SymbolicSparseColMat<usize> {
        let nn = self.adj.len();
        let n = 3 * nn;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(9 * self.off[nn]);
        col_ptr.push(0);
        for b in 0..nn {
            for _c in 0..3 {
                for &a in &self.adj[b] {
                    row_idx.extend_from_slice(&[3 * a, 3 * a + 1, 3 * a + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
    }

    /// Value index of entry (row `3a + r`, column `3b + c`) is `base(a, b) + 3c·len(b) + r`.
    #[inline]
    fn base(&self, a: usize, b: usize) -> usize {
        let pos = self.adj[b]
            .binary_search(&a)
            .expect("pattern contains element pairs");
        9 * self.off[b] + 3 * pos
    }
}

/// Assemble all operators of `model`.
pub fn assemble(model: &SectionModel) -> SectionMatrices {
    let n = model.ndof;
    let pat = Pattern::new(model);
    let nnz = 9 * pat.off[model.nodes.len()];
    let (mut ev, mut cv, mut mv) = (vec![0.0; nnz], vec![0.0; nnz], vec![0.0; nnz]);
    let mut r = Mat::<f64>::zeros(n, NPSI);
    let mut l = Mat::<f64>::zeros(n, NPSI);
    let mut a = Matrix6::<f64>::zeros();
    let mut cons = Mat::<f64>::zeros(n, NPSI);
    const NE: usize = 3 * crate::element::MAX_NODES;
    let mut base = vec![0usize; 81];
    for el in &model.elements {
        let nn = el.nodes.len();
        let ne = 3 * nn;
        for (j, &b) in el.nodes.iter().enumerate() {
            for (i, &ai) in el.nodes.iter().enumerate() {
                base[j * nn + i] = pat.base(ai, b);
            }
        }
        let mut ke = [[0.0; NE]; NE];
        let mut ce = [[0.0; NE]; NE];
        let mut me = [[0.0; NE]; NE];
        let d = &el.d;
        for p in &el.points {
            let w = p.weight;
            // D·Γ_h N, D·Γ_l N and D·Γ_ε, column by column (6 entries each).
            let mut db = [[0.0; 6]; NE];
            let mut dl = [[0.0; 6]; NE];
            for k in 0..nn {
                for c in 0..3 {
                    let col = 3 * k + c;
                    let [(r0, v0), (r1, v1)] = gamma_h_col(p, k, c);
                    let (rl, vl) = gamma_l_col(p, k, c);
                    for s in 0..6 {
                        db[col][s] = d[(s, r0)] * v0 + d[(s, r1)] * v1;
                        dl[col][s] = d[(s, rl)] * vl;
                    }
                }
            }
            let ge = gamma_eps_rows(p.x2, p.x3);
            let mut dg = [[0.0; 6]; 6]; // dg[col][voigt]
            for (col, dgc) in dg.iter_mut().enumerate() {
                for (s, v) in dgc.iter_mut().enumerate() {
                    *v = d[(s, 0)] * ge[0][col] + d[(s, 4)] * ge[1][col] + d[(s, 5)] * ge[2][col];
                }
            }
            for i in 0..6 {
                for (j, dgj) in dg.iter().enumerate() {
                    a[(i, j)] += w * (ge[0][i] * dgj[0] + ge[1][i] * dgj[4] + ge[2][i] * dgj[5]);
                }
            }
            for k in 0..nn {
                let node = el.nodes[k];
                for c in 0..3 {
                    let i = 3 * k + c;
                    let [(r0, v0), (r1, v1)] = gamma_h_col(p, k, c);
                    let (rl, vl) = gamma_l_col(p, k, c);
                    let (wv0, wv1, wvl) = (w * v0, w * v1, w * vl);
                    for j in 0..ne {
                        ke[i][j] += wv0 * db[j][r0] + wv1 * db[j][r1];
                        ce[i][j] += wv0 * dl[j][r0] + wv1 * dl[j][r1];
                        me[i][j] += wvl * dl[j][rl];
                    }
                    let g = 3 * node + c;
                    for (q, dgq) in dg.iter().enumerate() {
                        r[(g, q)] += wv0 * dgq[r0] + wv1 * dgq[r1];
                        l[(g, q)] += wvl * dgq[rl];
                    }
                }
                // Area-weighted constraint columns ∫ N_a m dA of the six modes.
                let wn = w * p.n[k];
                cons[(3 * node, 0)] += wn;
                cons[(3 * node + 1, 1)] += wn;
                cons[(3 * node + 2, 2)] += wn;
                cons[(3 * node + 1, 3)] -= wn * p.x3;
                cons[(3 * node + 2, 3)] += wn * p.x2;
                cons[(3 * node, 4)] += wn * p.x2;
                cons[(3 * node, 5)] += wn * p.x3;
            }
        }
        for jn in 0..nn {
            for in_ in 0..nn {
                let b0 = base[jn * nn + in_];
                for cj in 0..3 {
                    let off = b0 + 3 * cj * pat.adj[el.nodes[jn]].len();
                    for ci in 0..3 {
                        let (i, j) = (3 * in_ + ci, 3 * jn + cj);
                        ev[off + ci] += ke[i][j];
                        cv[off + ci] += ce[i][j];
                        mv[off + ci] += me[i][j];
                    }
                }
            }
        }
    }
    let sym = pat.symbolic();
    let mut modes = Mat::<f64>::zeros(n, NPSI);
    for (i, x) in model.nodes.iter().enumerate() {
        modes[(3 * i, 0)] = 1.0;
        modes[(3 * i + 1, 1)] = 1.0;
        modes[(3 * i + 2, 2)] = 1.0;
        modes[(3 * i + 1, 3)] = -x[1];
        modes[(3 * i + 2, 3)] = x[0];
        modes[(3 * i, 4)] = x[0];
        modes[(3 * i, 5)] = x[1];
    }
    SectionMatrices {
        e: SparseColMat::new(sym.clone(), ev),
        c: SparseColMat::new(sym.clone(), cv),
        m: SparseColMat::new(sym, mv),
        r,
        l,
        a: (a + a.transpose()) * 0.5,
        modes,
        constraints: cons,
    }
}

/// `y += A x` for a CSC matrix and a dense block `x` (n×k).
pub fn spmm_add(a: &SparseColMat<usize, f64>, x: &Mat<f64>, y: &mut Mat<f64>) {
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
pub fn spmm_t_add(a: &SparseColMat<usize, f64>, x: &Mat<f64>, y: &mut Mat<f64>) {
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
