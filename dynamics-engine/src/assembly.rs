//! Assembly of the global residual and its exact Jacobian (sparse, faer) for one configuration
//! increment, shared by the statics, the EPS and the EDS.
//!
//! Unknown vector: per node `mode.node_dofs()` entries (Static/EPS `[Δx, r]`; EDS
//! `[Δx^ij, r^ij, Δx^jf, r^jf]`, r spatial Cayley increments), then per joint `levels × rows` scaled
//! multipliers (EDS: μ of level j, then λ of level f). Residual rows in the same order.
//!
//! Elements and joints produce spatial generalized forces `G` (pairing with the increments); the node
//! routine (inertia.rs) turns the nodal sum into the node rows, `R_k = Inertia_k(u_k) + A_k(u_k) G_k`.
//! The Jacobian is therefore `∂R_k/∂u_k` (node block, includes ∂A_k/∂u_k·G_k) plus `A_k · ∂G/∂u` for
//! every element/joint block. Local derivatives come from forward-mode AD (autodiff.rs). The sparsity
//! pattern is fixed per model and mode: the triplet → CSC position map and the symbolic LU are
//! computed once and reused for every Newton iteration and step.
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::sparse::linalg::lu::{
    factorize_symbolic_lu, LuRef, LuSymbolicParams, NumericLu, SymbolicLu,
};
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::Spec;
use faer::{Conj, MatMut, Par};

use crate::autodiff::{DualN, Real, LANES};

/// The dual type of the Jacobian passes.
type DN = DualN<LANES>;
use crate::inertia::{node_residual, NodeLoad};
use crate::model::{DynError, Model, V3};

/// Which problem the increment belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    Static,
    Eps,
    Eds,
}

impl Mode {
    pub(crate) fn node_dofs(self) -> usize {
        match self {
            Mode::Eds => 12,
            _ => 6,
        }
    }
    pub(crate) fn levels(self) -> usize {
        match self {
            Mode::Eds => 2,
            _ => 1,
        }
    }
}

/// Data of one increment.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ctx {
    pub mode: Mode,
    pub t_i: f64,
    pub t_f: f64,
    /// Time step (1 in statics, where it only scales nothing).
    pub dt: f64,
    /// Multiplier/constraint-row scale σ.
    pub sigma: f64,
    /// Physical multiplier per scaled unknown: σ/Δt (dynamics) or σ (statics).
    pub lam_scale: f64,
    /// Load factor (statics); loads use their time scale in dynamics.
    pub load_factor: f64,
}

/// Reusable sparse system for one model and mode.
pub(crate) struct System {
    pub mode: Mode,
    pub n: usize,
    pub n_node: usize,
    joint_off: Vec<usize>,
    /// Offset of each joint's E_t rows in `et`.
    et_off: Vec<usize>,
    symbolic: SymbolicSparseColMat<usize>,
    lu_sym: SymbolicLu<usize>,
    lu_num: NumericLu<usize, f64>,
    mem: MemBuffer,
    vals: Vec<f64>,
    pos_elem: Vec<Vec<usize>>,
    pos_node: Vec<Vec<usize>>,
    pos_joint: Vec<Vec<usize>>,
    /// Local dof lists.
    dofs_elem: Vec<Vec<usize>>,
    dofs_joint: Vec<Vec<usize>>,
    jac_elem: Vec<Vec<f64>>,
    jac_joint: Vec<Vec<f64>>,
    pub res: Vec<f64>,
    gtot: Vec<f64>,
    /// Node transfer matrices A_k (nd x nd, row-major).
    a_node: Vec<Vec<f64>>,
    pub et: Vec<f64>,
    /// A factorization is available, computed at step size `factored_dt`.
    pub factored: bool,
    pub factored_dt: f64,
    /// Multiplier scale σ of the factored matrix (reused with it, see `Ctx::with_sigma`).
    pub factored_sigma: f64,
    /// Counters for the run statistics: Jacobian evaluations and numeric factorizations.
    pub n_jacobians: usize,
    pub n_factorizations: usize,
}

/// Columns of the local Jacobian `∂out/∂u` (row-major `m × m` into `jac`) of a residual routine
/// `f(u, out)` written over [`Real`], LANES columns per evaluation.
fn local_jacobian<F>(ul: &[f64], ud: &mut Vec<DN>, od: &mut Vec<DN>, jac: &mut [f64], mut f: F)
where
    F: FnMut(&[DN], &mut [DN]),
{
    let m = ul.len();
    for c0 in (0..m).step_by(LANES) {
        let lanes = LANES.min(m - c0);
        ud.clear();
        ud.extend(ul.iter().map(|&v| DN::c(v)));
        for l in 0..lanes {
            ud[c0 + l].d[l] = 1.0;
        }
        od.clear();
        od.resize(m, DN::default());
        f(ud, od);
        for r in 0..m {
            for l in 0..lanes {
                jac[r * m + c0 + l] = od[r].d[l];
            }
        }
    }
}

/// One joint's residual from its local unknowns `[u_a (if any), u_b, multipliers]` into the local
/// rows `[G_a, G_b, constraint rows]` (same ordering as `System::dofs_joint`).
#[allow(clippy::too_many_arguments)]
fn joint_residual<T: Real>(
    j: &crate::joint::Joint,
    na: Option<&crate::model::Node>,
    nb: &crate::model::Node,
    nd: usize,
    ctx: &Ctx,
    ul: &[T],
    ol: &mut [T],
    et: &mut [f64],
) {
    let na_dofs = if na.is_some() { nd } else { 0 };
    let (ga, rest) = ol.split_at_mut(na_dofs);
    let (gb, c) = rest.split_at_mut(nd);
    let (ua, rest_u) = ul.split_at(na_dofs);
    let (ub, lam) = rest_u.split_at(nd);
    j.residual(
        na,
        nb,
        ua,
        ub,
        lam,
        ctx.mode,
        ctx.lam_scale,
        ctx.sigma,
        ctx.t_i,
        ctx.t_f,
        ga,
        gb,
        c,
        et,
    );
}

fn node_dof_list(node: usize, nd: usize) -> impl Iterator<Item = usize> {
    (0..nd).map(move |i| node * nd + i)
}

impl System {
    pub(crate) fn new(model: &Model, mode: Mode) -> Result<Self, DynError> {
        let nd = mode.node_dofs();
        let lv = mode.levels();
        let n_node = model.nodes.len() * nd;
        let mut joint_off = Vec::with_capacity(model.joints.len());
        let mut off = n_node;
        for j in &model.joints {
            joint_off.push(off);
            off += lv * j.n_rows();
        }
        let n = off;
        let mut pairs: Vec<Pair<usize, usize>> = Vec::new();
        let mut blocks_elem = Vec::new();
        let mut dofs_elem = Vec::new();
        for e in &model.elements {
            let dofs: Vec<usize> = e.nodes.iter().flat_map(|&k| node_dof_list(k, nd)).collect();
            let start = pairs.len();
            for &r in &dofs {
                for &c in &dofs {
                    pairs.push(Pair { row: r, col: c });
                }
            }
            blocks_elem.push(start..pairs.len());
            dofs_elem.push(dofs);
        }
        let mut blocks_node = Vec::new();
        for k in 0..model.nodes.len() {
            let start = pairs.len();
            for r in node_dof_list(k, nd) {
                for c in node_dof_list(k, nd) {
                    pairs.push(Pair { row: r, col: c });
                }
            }
            blocks_node.push(start..pairs.len());
        }
        let mut blocks_joint = Vec::new();
        let mut dofs_joint = Vec::new();
        for (ji, j) in model.joints.iter().enumerate() {
            let mut dofs: Vec<usize> = Vec::new();
            if let Some(a) = j.a {
                dofs.extend(node_dof_list(a, nd));
            }
            dofs.extend(node_dof_list(j.b, nd));
            dofs.extend(joint_off[ji]..joint_off[ji] + lv * j.n_rows());
            let start = pairs.len();
            for &r in &dofs {
                for &c in &dofs {
                    pairs.push(Pair { row: r, col: c });
                }
            }
            blocks_joint.push(start..pairs.len());
            dofs_joint.push(dofs);
        }
        let (symbolic, _) = SymbolicSparseColMat::<usize>::try_new_from_indices(n, n, &pairs)
            .map_err(|e| DynError::input("model", format!("sparsity pattern: {e:?}")))?;
        let col_ptr = symbolic.col_ptr().to_vec();
        let row_idx = symbolic.row_idx().to_vec();
        let find = |p: &Pair<usize, usize>| -> usize {
            let s = &row_idx[col_ptr[p.col]..col_ptr[p.col + 1]];
            col_ptr[p.col] + s.binary_search(&p.row).expect("pattern entry")
        };
        let pos_of = |r: &std::ops::Range<usize>| -> Vec<usize> {
            pairs[r.clone()].iter().map(find).collect()
        };
        let pos_elem: Vec<Vec<usize>> = blocks_elem.iter().map(pos_of).collect();
        let pos_node: Vec<Vec<usize>> = blocks_node.iter().map(pos_of).collect();
        let pos_joint: Vec<Vec<usize>> = blocks_joint.iter().map(pos_of).collect();
        // COLAMD's default treats rows/columns with more than 0.5·sqrt(n) entries as dense and orders
        // them last; every row of a beam model has 36–72 entries, so that default destroys the banded
        // structure (measured: triangular solves dominated the run). Never classify as dense.
        let params = LuSymbolicParams {
            colamd_params: faer::sparse::linalg::colamd::Control {
                dense_row: 1e6,
                dense_col: 1e6,
                aggressive: true,
            },
            // faer's flop heuristic picks the simplicial LU here; the supernodal one (dense blocks
            // for the 12-dof node columns) measured 2x faster in the factorization and the
            // triangular solves on the four-bar (366 unknowns, 20k entries).
            supernodal_flop_ratio_threshold:
                faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let lu_sym = factorize_symbolic_lu(symbolic.as_ref(), params)
            .map_err(|e| DynError::input("model", format!("symbolic LU: {e:?}")))?;
        let req = lu_sym
            .factorize_numeric_lu_scratch::<f64>(
                Par::Seq,
                Spec::<PartialPivLuParams, f64>::default(),
            )
            .or(lu_sym.solve_in_place_scratch::<f64>(1, Par::Seq));
        let nnz = row_idx.len();
        let jac_elem = dofs_elem
            .iter()
            .map(|d| vec![0.0; d.len() * d.len()])
            .collect();
        let jac_joint = dofs_joint
            .iter()
            .map(|d| vec![0.0; d.len() * d.len()])
            .collect();
        let mut et_off = Vec::with_capacity(model.joints.len());
        let mut n_et = 0;
        for j in &model.joints {
            et_off.push(n_et);
            n_et += lv * j.n_rows();
        }
        Ok(System {
            mode,
            n,
            n_node,
            joint_off,
            et_off,
            symbolic,
            lu_sym,
            lu_num: NumericLu::new(),
            mem: MemBuffer::new(req),
            vals: vec![0.0; nnz],
            pos_elem,
            pos_node,
            pos_joint,
            dofs_elem,
            dofs_joint,
            jac_elem,
            jac_joint,
            res: vec![0.0; n],
            gtot: vec![0.0; n_node],
            a_node: vec![vec![0.0; nd * nd]; model.nodes.len()],
            et: vec![0.0; n_et],
            factored: false,
            factored_dt: 0.0,
            factored_sigma: 0.0,
            n_jacobians: 0,
            n_factorizations: 0,
        })
    }

    pub(crate) fn joint_offset(&self, j: usize) -> usize {
        self.joint_off[j]
    }

    /// Loads per node at time t (dynamics) or load factor (statics).
    fn node_loads(model: &Model, t: f64, factor: Option<f64>) -> Vec<NodeLoad> {
        let mut out = vec![NodeLoad::default(); model.nodes.len()];
        for l in &model.loads {
            let s = match factor {
                Some(f) => f,
                None => l.scale.as_ref().map(|f| f(t)).unwrap_or(1.0),
            };
            let nl = &mut out[l.node.0];
            nl.force += l.force * s;
            nl.moment += l.moment * s;
            nl.follower += l.follower_moment * s;
        }
        out
    }

    /// Evaluates the residual (into `self.res`) and, if `jac`, the Jacobian values; E_t per joint row
    /// goes to `self.et`.
    pub(crate) fn evaluate(&mut self, model: &Model, ctx: &Ctx, u: &[f64], jac: bool) {
        let nd = self.mode.node_dofs();
        let lv = self.mode.levels();
        if jac {
            self.n_jacobians += 1;
        }
        self.res.iter_mut().for_each(|x| *x = 0.0);
        self.gtot.iter_mut().for_each(|x| *x = 0.0);
        let grav = model.gravity;
        let (loads_ij, loads_jf) = match ctx.mode {
            Mode::Static => {
                let l = Self::node_loads(model, ctx.t_f, Some(ctx.load_factor));
                (l.clone(), l)
            }
            Mode::Eps => {
                let l = Self::node_loads(model, 0.5 * (ctx.t_i + ctx.t_f), None);
                (l.clone(), l)
            }
            Mode::Eds => (
                Self::node_loads(model, ctx.t_i, None),
                Self::node_loads(model, 0.5 * (ctx.t_i + ctx.t_f), None),
            ),
        };
        let grav = if ctx.mode == Mode::Static {
            grav * ctx.load_factor
        } else {
            grav
        };

        // Elements. The Jacobian columns come LANES at a time from one multi-direction dual pass.
        let mut x0: Vec<V3> = Vec::with_capacity(4);
        let mut ul: Vec<f64> = Vec::with_capacity(48);
        let mut ol: Vec<f64> = Vec::with_capacity(48);
        let mut ud: Vec<DN> = Vec::with_capacity(48);
        let mut od: Vec<DN> = Vec::with_capacity(48);
        if let Some(c) = &model.law_clock {
            if ctx.mode == Mode::Static {
                c.set(ctx.t_f);
            } else {
                c.set_step(ctx.t_i, 0.5 * (ctx.t_i + ctx.t_f));
            }
        }
        for (ei, el) in model.elements.iter().enumerate() {
            let law = model.beams[el.beam].law.as_ref();
            let dofs = &self.dofs_elem[ei];
            let m = dofs.len();
            x0.clear();
            x0.extend(el.nodes.iter().map(|&k| model.nodes[k].x));
            ul.clear();
            ul.extend(dofs.iter().map(|&d| u[d]));
            ol.clear();
            ol.resize(m, 0.0);
            el.forces(law, &x0, &ul, ctx.mode, &mut ol);
            for (i, &d) in dofs.iter().enumerate() {
                self.gtot[d] += ol[i];
            }
            if jac {
                local_jacobian(&ul, &mut ud, &mut od, &mut self.jac_elem[ei], |ui, oi| {
                    el.forces(law, &x0, ui, ctx.mode, oi)
                });
            }
        }

        // Joints.
        let mut et_scratch = if jac {
            vec![0.0; self.et.len()]
        } else {
            Vec::new()
        };
        for (ji, j) in model.joints.iter().enumerate() {
            let dofs = &self.dofs_joint[ji];
            let m = dofs.len();
            let na = j.a.map(|a| &model.nodes[a]);
            let nb = &model.nodes[j.b];
            let nrow = lv * j.n_rows();
            let eto = self.et_off[ji];
            ul.clear();
            ul.extend(dofs.iter().map(|&d| u[d]));
            ol.clear();
            ol.resize(m, 0.0);
            joint_residual(
                j,
                na,
                nb,
                nd,
                ctx,
                &ul,
                &mut ol,
                &mut self.et[eto..eto + nrow],
            );
            for (i, &d) in dofs.iter().enumerate() {
                if d < self.n_node {
                    self.gtot[d] += ol[i];
                } else {
                    self.res[d] += ol[i];
                }
            }
            if jac {
                // E_t of the dual passes equals the f64 one; it goes to a scratch buffer.
                let etd = &mut et_scratch[eto..eto + nrow];
                local_jacobian(&ul, &mut ud, &mut od, &mut self.jac_joint[ji], |ui, oi| {
                    joint_residual(j, na, nb, nd, ctx, ui, oi, etd)
                });
            }
        }

        // Nodes: residual rows, node block, transfer matrices. The node routine is differentiated
        // along its 2·nd inputs (u_k, then G_k), LANES directions per pass.
        if jac {
            self.vals.iter_mut().for_each(|x| *x = 0.0);
        }
        let mut nu_d = vec![DN::default(); nd];
        let mut g_d = vec![DN::default(); nd];
        let mut o_d = vec![DN::default(); nd];
        for (k, node) in model.nodes.iter().enumerate() {
            let b = k * nd;
            let uk = &u[b..b + nd];
            let gk = &self.gtot[b..b + nd];
            let mut out = [0.0f64; 12];
            node_residual(
                node,
                uk,
                gk,
                ctx.mode,
                ctx.dt,
                &grav,
                &loads_ij[k],
                &loads_jf[k],
                &mut out[..nd],
            );
            self.res[b..b + nd].copy_from_slice(&out[..nd]);
            if jac {
                let pos = &self.pos_node[k];
                let ak = &mut self.a_node[k];
                for c0 in (0..2 * nd).step_by(LANES) {
                    for i in 0..nd {
                        nu_d[i] = DN::c(uk[i]);
                        g_d[i] = DN::c(gk[i]);
                    }
                    let lanes = LANES.min(2 * nd - c0);
                    for l in 0..lanes {
                        let dir = c0 + l;
                        if dir < nd {
                            nu_d[dir].d[l] = 1.0;
                        } else {
                            g_d[dir - nd].d[l] = 1.0;
                        }
                    }
                    node_residual(
                        node,
                        &nu_d,
                        &g_d,
                        ctx.mode,
                        ctx.dt,
                        &grav,
                        &loads_ij[k],
                        &loads_jf[k],
                        &mut o_d,
                    );
                    for l in 0..lanes {
                        let dir = c0 + l;
                        for r in 0..nd {
                            if dir < nd {
                                self.vals[pos[r * nd + dir]] += o_d[r].d[l];
                            } else {
                                ak[r * nd + dir - nd] = o_d[r].d[l];
                            }
                        }
                    }
                }
            }
        }
        if !jac {
            return;
        }
        // Element and joint blocks premultiplied by A_k on their node rows.
        for (ei, dofs) in self.dofs_elem.iter().enumerate() {
            let m = dofs.len();
            let je = &self.jac_elem[ei];
            let pos = &self.pos_elem[ei];
            for (blk, chunk) in dofs.chunks(nd).enumerate() {
                let ak = &self.a_node[chunk[0] / nd];
                for r in 0..nd {
                    for c in 0..m {
                        let mut s = 0.0;
                        for q in 0..nd {
                            s += ak[r * nd + q] * je[(blk * nd + q) * m + c];
                        }
                        self.vals[pos[(blk * nd + r) * m + c]] += s;
                    }
                }
            }
        }
        for (ji, dofs) in self.dofs_joint.iter().enumerate() {
            let m = dofs.len();
            let jj = &self.jac_joint[ji];
            let pos = &self.pos_joint[ji];
            let n_node_rows = dofs.iter().filter(|&&d| d < self.n_node).count();
            for blk in 0..n_node_rows / nd {
                let ak = &self.a_node[dofs[blk * nd] / nd];
                for r in 0..nd {
                    for c in 0..m {
                        let mut s = 0.0;
                        for q in 0..nd {
                            s += ak[r * nd + q] * jj[(blk * nd + q) * m + c];
                        }
                        self.vals[pos[(blk * nd + r) * m + c]] += s;
                    }
                }
            }
            for r in n_node_rows..m {
                for c in 0..m {
                    self.vals[pos[r * m + c]] += jj[r * m + c];
                }
            }
        }
    }

    /// Numeric LU of the current Jacobian values (symbolic analysis reused).
    pub(crate) fn factor(&mut self) -> Result<(), String> {
        let a = SparseColMatRef::new(self.symbolic.as_ref(), &self.vals);
        let stack = MemStack::new(&mut self.mem);
        self.lu_sym
            .factorize_numeric_lu(
                &mut self.lu_num,
                a,
                Par::Seq,
                stack,
                Spec::<PartialPivLuParams, f64>::default(),
            )
            .map_err(|e| format!("singular iteration matrix ({e:?})"))?;
        self.factored = true;
        self.n_factorizations += 1;
        Ok(())
    }

    /// Solves `J x = rhs` in place with the last factorization.
    pub(crate) fn solve(&mut self, rhs: &mut [f64]) {
        let lu = LuRef::new_unchecked(&self.lu_sym, &self.lu_num);
        let stack = MemStack::new(&mut self.mem);
        let n = rhs.len();
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        lu.solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack);
    }

    /// Dense copy of the Jacobian (tests only).
    #[cfg(test)]
    pub(crate) fn dense_jacobian(&self) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; self.n]; self.n];
        let cp = self.symbolic.col_ptr();
        let ri = self.symbolic.row_idx();
        for c in 0..self.n {
            for p in cp[c]..cp[c + 1] {
                d[ri[p]][c] += self.vals[p];
            }
        }
        d
    }
}

/// Model length scale (for the Newton and step-error norms): largest node distance from the
/// centroid, at least 1e-3 m.
pub(crate) fn length_scale(model: &Model) -> f64 {
    let n = model.nodes.len().max(1) as f64;
    let c: V3 = model.nodes.iter().map(|n| n.x).sum::<V3>() / n;
    model
        .nodes
        .iter()
        .map(|nd| (nd.x - c).norm())
        .fold(1e-3, f64::max)
}

/// Multiplier scale σ (schemes §7): `2 m_ref/Δt + Δt k_ref` in dynamics, `k_ref` in statics, with
/// m_ref the largest nodal mass and k_ref the largest axial stiffness per element length.
pub(crate) fn multiplier_scale(model: &Model, mode: Mode, dt: f64) -> f64 {
    let m_ref = model
        .nodes
        .iter()
        .map(|n| n.mass[(0, 0)])
        .fold(0.0f64, f64::max);
    let mut k_ref = 0.0f64;
    for e in &model.elements {
        let k = model.beams[e.beam].law.tangent(&crate::model::V6::zeros());
        let le: f64 = e.gauss.iter().map(|g| g.w).sum();
        k_ref = k_ref.max(k[(0, 0)] / le.max(1e-12));
    }
    if k_ref == 0.0 {
        k_ref = 1.0;
    }
    match mode {
        Mode::Static => k_ref,
        _ => (2.0 * m_ref / dt + dt * k_ref).max(1e-12),
    }
}

/// Builds the increment context.
pub(crate) fn make_ctx(model: &Model, mode: Mode, t_i: f64, dt: f64, load_factor: f64) -> Ctx {
    let sigma = multiplier_scale(model, mode, dt);
    let (t_f, dtt, lam_scale) = match mode {
        Mode::Static => (t_i, 1.0, sigma),
        _ => (t_i + dt, dt, sigma / dt),
    };
    Ctx {
        mode,
        t_i,
        t_f,
        dt: dtt,
        sigma,
        lam_scale,
        load_factor,
    }
}

impl Ctx {
    /// The same increment with another multiplier scale σ. Any σ > 0 gives the same solution (it
    /// scales the constraint rows and the multiplier unknowns); keeping the σ of a reused
    /// factorization makes the multiplier columns and constraint rows of that matrix exact for the
    /// new Δt, so a chord iteration with it only sees the Δt change of the mass/stiffness blocks.
    pub(crate) fn with_sigma(mut self, sigma: f64) -> Self {
        if self.mode != Mode::Static && sigma > 0.0 {
            self.sigma = sigma;
            self.lam_scale = sigma / self.dt;
        }
        self
    }
}

/// Initial guess of the unknowns: predictor for nodes, previous multipliers.
pub(crate) fn initial_guess(model: &Model, sys: &System, ctx: &Ctx, u: &mut Vec<f64>) {
    u.clear();
    u.resize(sys.n, 0.0);
    let nd = ctx.mode.node_dofs();
    for (k, node) in model.nodes.iter().enumerate() {
        let s = &mut u[k * nd..(k + 1) * nd];
        match ctx.mode {
            Mode::Static => {}
            Mode::Eps => crate::eps::predict(node, ctx.dt, s),
            Mode::Eds => crate::eds::predict(node, ctx.dt, s),
        }
    }
    for (ji, j) in model.joints.iter().enumerate() {
        let off = sys.joint_offset(ji);
        for lv in 0..ctx.mode.levels() {
            for (r, l) in j.lambda.iter().enumerate() {
                u[off + lv * j.n_rows() + r] = l / ctx.lam_scale;
            }
        }
    }
}

/// End states of all nodes for a converged increment (without changing the model).
pub(crate) fn end_states(
    model: &Model,
    ctx: &Ctx,
    u: &[f64],
) -> Vec<(V3, crate::model::M3, crate::model::V6)> {
    let nd = ctx.mode.node_dofs();
    model
        .nodes
        .iter()
        .enumerate()
        .map(|(k, node)| {
            let s = &u[k * nd..(k + 1) * nd];
            match ctx.mode {
                Mode::Static => {
                    let dx = V3::new(s[0], s[1], s[2]);
                    let r = V3::new(s[3], s[4], s[5]);
                    (node.x + dx, crate::rotation::cay(&r) * node.q, node.nu)
                }
                Mode::Eps => crate::eps::end_state(node, s, ctx.dt),
                Mode::Eds => crate::eds::end_state(node, s, ctx.dt),
            }
        })
        .collect()
}

/// Moves the model to the end of the converged increment: Gauss points, nodes, multipliers, joint
/// angles, driver work, time.
pub(crate) fn commit(model: &mut Model, sys: &System, ctx: &Ctx, u: &[f64]) {
    let nd = ctx.mode.node_dofs();
    let lv = ctx.mode.levels();
    let ends = end_states(model, ctx, u);
    let mut x0: Vec<V3> = Vec::with_capacity(4);
    let mut ul: Vec<f64> = Vec::with_capacity(48);
    if let Some(c) = &model.law_clock {
        c.set(ctx.t_f);
    }
    for ei in 0..model.elements.len() {
        let law = model.beams[model.elements[ei].beam].law.clone();
        x0.clear();
        ul.clear();
        for &k in &model.elements[ei].nodes {
            x0.push(model.nodes[k].x);
            ul.extend_from_slice(&u[k * nd..(k + 1) * nd]);
        }
        model.elements[ei].commit(law.as_ref(), &x0, &ul, ctx.mode);
    }
    // External work of the dead loads, midpoint rule.
    if ctx.mode != Mode::Static {
        let tm = 0.5 * (ctx.t_i + ctx.t_f);
        let mut w = 0.0;
        for l in &model.loads {
            let s = l.scale.as_ref().map(|f| f(tm)).unwrap_or(1.0);
            let k = l.node.0;
            let (xf, _, _) = ends[k];
            w += s * l.force.dot(&(xf - model.nodes[k].x));
        }
        model.external_work += w;
    }
    for (k, (x, q, nu)) in ends.into_iter().enumerate() {
        let n = &mut model.nodes[k];
        if ctx.mode != Mode::Static {
            let v0 = n.q * n.nu.fixed_rows::<3>(0);
            let w0 = n.q * n.nu.fixed_rows::<3>(3);
            let v1 = q * nu.fixed_rows::<3>(0);
            let w1 = q * nu.fixed_rows::<3>(3);
            let a = (v1 - v0) / ctx.dt;
            let al = (w1 - w0) / ctx.dt;
            n.acc = crate::model::V6::new(a.x, a.y, a.z, al.x, al.y, al.z);
        }
        n.x = x;
        n.q = crate::rotation::orthonormalize(&q);
        n.nu = nu;
    }
    let mut eto = 0;
    let mut work = 0.0;
    for ji in 0..model.joints.len() {
        let off = sys.joint_offset(ji);
        let nr = model.joints[ji].n_rows();
        let last = off + (lv - 1) * nr;
        for r in 0..nr {
            let lam = u[last + r] * ctx.lam_scale;
            model.joints[ji].lambda[r] = lam;
            if ctx.mode != Mode::Static {
                work += lam * sys.et[eto + (lv - 1) * nr + r];
            }
        }
        eto += lv * nr;
        if let Some(prev) = model.joints[ji].phi {
            let j = &model.joints[ji];
            let (g11, g12) = j.g11_g12(j.a.map(|a| &model.nodes[a]), &model.nodes[j.b]);
            let raw = (-g12).atan2(g11);
            let mut d = raw - prev.rem_euclid(2.0 * std::f64::consts::PI);
            d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            model.joints[ji].phi = Some(prev + d);
        }
    }
    model.driver_work += work;
    model.t = ctx.t_f;
}

#[cfg(test)]
mod tests {
    //! The AD Jacobian against central finite differences of the residual (schemes §7 requires the
    //! consistent tangent; FD with h = 1e-6 is accurate to ~1e-8 relative here).
    use super::*;
    use crate::model::*;
    use nalgebra::{Matrix6, Vector6};
    use std::sync::Arc;

    fn test_model() -> Model {
        let mut m = Model::new();
        let k6 = {
            let mut k = Matrix6::from_diagonal(&Vector6::new(60.0, 40.0, 35.0, 1.0, 1.5, 1.2));
            k[(0, 4)] = 0.3;
            k[(4, 0)] = 0.3;
            k
        };
        let mut mass = Matrix6::from_diagonal(&Vector6::new(1.0, 1.0, 1.0, 0.08, 0.05, 0.05));
        // mass-centre offset η = (0, 0.02, −0.01): M_vw = −m η~
        let eta = V3::new(0.0, 0.02, -0.01);
        let s = crate::rotation::skew(&eta);
        for r in 0..3 {
            for c in 0..3 {
                mass[(r, 3 + c)] = -s[(r, c)];
                mass[(3 + c, r)] = -s[(r, c)];
            }
        }
        let b1 = m
            .add_beam(BeamSpec {
                name: "b1".into(),
                geometry: BeamGeometry::Straight {
                    start: V3::zeros(),
                    end: V3::new(1.0, 0.2, 0.1),
                    e2: V3::y(),
                },
                n_elements: 2,
                order: ElementOrder::Quadratic,
                law: Arc::new(vamflex_law::LinearLaw { k6 }),
                mass,
            })
            .unwrap();
        let b2 = m
            .add_beam(BeamSpec {
                name: "b2".into(),
                geometry: BeamGeometry::Straight {
                    start: V3::new(1.0, 0.2, 0.1),
                    end: V3::new(1.3, 1.0, 0.0),
                    e2: V3::z(),
                },
                n_elements: 1,
                order: ElementOrder::Cubic,
                law: Arc::new(vamflex_law::LinearLaw { k6 }),
                mass: Matrix6::identity(),
            })
            .unwrap();
        m.add_joint(JointSpec {
            name: "A".into(),
            kind: JointKind::DrivenRevolute {
                axis: V3::new(0.1, 0.2, 1.0),
                phi: Arc::new(|t| 3.0 * t),
            },
            a: None,
            b: b1.start,
        })
        .unwrap();
        m.add_joint(JointSpec {
            name: "B".into(),
            kind: JointKind::Revolute {
                axis: V3::new(0.3, 0.0, 1.0),
            },
            a: Some(b1.end),
            b: b2.start,
        })
        .unwrap();
        m.add_joint(JointSpec {
            name: "C".into(),
            kind: JointKind::Clamp,
            a: None,
            b: b2.end,
        })
        .unwrap();
        m.set_gravity(V3::new(0.0, -9.81, 0.0)).unwrap();
        m.add_load(LoadSpec {
            node: b2.nodes[1],
            force: V3::new(0.1, 0.2, 0.3),
            moment: V3::new(0.0, 0.1, 0.0),
            follower_moment: V3::new(0.05, 0.0, 0.02),
            scale: None,
        })
        .unwrap();
        m.set_rigid_velocity(
            &[],
            V3::zeros(),
            V3::new(0.1, 0.2, 0.0),
            V3::new(0.5, -1.0, 2.0),
        )
        .unwrap();
        m
    }

    fn check(mode: Mode) {
        let m = test_model();
        let mut sys = System::new(&m, mode).unwrap();
        let ctx = make_ctx(&m, mode, 0.1, 0.01, 0.7);
        let mut u = Vec::new();
        initial_guess(&m, &sys, &ctx, &mut u);
        // perturb away from the predictor so that every term is active
        for (i, x) in u.iter_mut().enumerate() {
            *x += 1e-2 * ((i as f64 * 0.7).sin());
        }
        sys.evaluate(&m, &ctx, &u, true);
        let jac = sys.dense_jacobian();
        let n = sys.n;
        let h = 1e-6;
        let mut maxerr = 0.0f64;
        let mut maxval = 0.0f64;
        for c in 0..n {
            let mut up = u.clone();
            up[c] += h;
            sys.evaluate(&m, &ctx, &up, false);
            let rp = sys.res.clone();
            let mut um = u.clone();
            um[c] -= h;
            sys.evaluate(&m, &ctx, &um, false);
            for r in 0..n {
                let fd = (rp[r] - sys.res[r]) / (2.0 * h);
                maxerr = maxerr.max((fd - jac[r][c]).abs());
                maxval = maxval.max(fd.abs());
            }
        }
        println!("{mode:?}: max |J_AD - J_FD| = {maxerr:e}, max |J| = {maxval:e}");
        assert!(maxerr < 1e-6 * maxval, "{mode:?}: {maxerr:e} vs {maxval:e}");
    }

    #[test]
    fn tangent_matches_finite_differences_static() {
        check(Mode::Static);
    }
    #[test]
    fn tangent_matches_finite_differences_eps() {
        check(Mode::Eps);
    }
    #[test]
    fn tangent_matches_finite_differences_eds() {
        check(Mode::Eds);
    }

    /// Factorization cost on the four-bar's EDS iteration matrix for several symbolic settings
    /// (diagnostic, prints timings; run with `--ignored --nocapture`). With `VF_JAC_ONLY=1` it only
    /// evaluates 51 Jacobians, for instruction counts under `valgrind --tool=callgrind` (the numbers
    /// quoted at `autodiff::LANES`).
    #[test]
    #[ignore]
    fn four_bar_factorization_timing() {
        use faer::sparse::linalg::SupernodalThreshold;
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/four-bar.json");
        let scene = crate::scene::Scene::from_file(std::path::Path::new(path)).unwrap();
        let b = crate::build::build(&scene).unwrap();
        let m = b.model;
        let mut sys = System::new(&m, Mode::Eds).unwrap();
        let ctx = make_ctx(&m, Mode::Eds, 0.0, 2e-4, 1.0);
        let mut u = Vec::new();
        initial_guess(&m, &sys, &ctx, &mut u);
        sys.evaluate(&m, &ctx, &u, true);
        println!("n = {}, nnz = {}", sys.n, sys.vals.len());
        if std::env::var_os("VF_JAC_ONLY").is_some() {
            for _ in 0..50 {
                sys.evaluate(&m, &ctx, &u, true);
            }
            return;
        }
        let t = std::time::Instant::now();
        for _ in 0..20 {
            sys.evaluate(&m, &ctx, &u, true);
        }
        println!("evaluate+jac: {:?}", t.elapsed() / 20);
        let t = std::time::Instant::now();
        for _ in 0..20 {
            sys.evaluate(&m, &ctx, &u, false);
        }
        println!("evaluate res: {:?}", t.elapsed() / 20);
        for (name, thr, colamd) in [
            ("auto colamd(no dense)", SupernodalThreshold::AUTO, true),
            ("simplicial", SupernodalThreshold::FORCE_SIMPLICIAL, true),
            ("supernodal", SupernodalThreshold::FORCE_SUPERNODAL, true),
            ("auto default colamd", SupernodalThreshold::AUTO, false),
        ] {
            let mut params = LuSymbolicParams {
                supernodal_flop_ratio_threshold: thr,
                ..Default::default()
            };
            if colamd {
                params.colamd_params = faer::sparse::linalg::colamd::Control {
                    dense_row: 1e6,
                    dense_col: 1e6,
                    aggressive: true,
                };
            }
            sys.lu_sym = factorize_symbolic_lu(sys.symbolic.as_ref(), params).unwrap();
            let req = sys
                .lu_sym
                .factorize_numeric_lu_scratch::<f64>(
                    Par::Seq,
                    Spec::<PartialPivLuParams, f64>::default(),
                )
                .or(sys.lu_sym.solve_in_place_scratch::<f64>(1, Par::Seq));
            sys.mem = MemBuffer::new(req);
            sys.lu_num = NumericLu::new();
            sys.factor().unwrap();
            let t = std::time::Instant::now();
            for _ in 0..20 {
                sys.factor().unwrap();
            }
            let tf = t.elapsed() / 20;
            let mut rhs = sys.res.clone();
            let t = std::time::Instant::now();
            for _ in 0..20 {
                rhs.copy_from_slice(&sys.res);
                sys.solve(&mut rhs);
            }
            println!("{name}: factor {tf:?}, solve {:?}", t.elapsed() / 20);
        }
    }
}
