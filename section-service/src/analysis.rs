//! Entry point of the linear cross-section analysis (`docs/theory/section-analysis.md` §2; docs/conventions.md, docs/http-api.md).
//!
//! Pipeline: validate the mesh → integration-point model → six FE matrices → ONE sparse Cholesky of the
//! pinned warping operator (see `giavotto`) → Timoshenko 6x6 (§2.5), classical 4x4 (§2.4), centres (§2.9), mass (§2.10),
//! warping fields (§2.11). All results are about the mesh origin.
use crate::assembly::{
    assemble, assemble_coupling, assemble_warping, w1_decoupled_d, CouplingOperators,
    CouplingProducts, SectionMatrices, SharedPattern, WarpingAssembler, WarpingParts, NPSI,
};
use crate::centres::{principal_bending_angle_deg, shear_center, tension_center};
use crate::classical::{classical_stiffness, classical_stiffness_of, zeroth_order_warping};
use crate::curvature::mass_moments_curved;
use crate::curvature_shear::{expansion, expansion_compliance};
use crate::curved::{curved_classical, CurvedClassical};
use crate::curved_shear::curved_exact;
use crate::error::SectionError;
use crate::giavotto::{giavotto, giavotto_and_czr, giavotto_with_products, warping_derivative};
use crate::inplane_quadratic;
use crate::law::SectionLaws;
use crate::mass::{mass_matrix, mass_moments, mass_sums};
use crate::model::{element_stiffness, model_element, SectionModel};
use crate::on_demand::OnDemand;
use crate::pipeline::{self, Beside};
use crate::saddle::SaddleSystem;
use crate::sparse::{node_amd, node_nested_dissection, FactorPlan};
use crate::validate::validate;
use crate::warping::WarpingFields;
use faer::sparse::linalg::cholesky::SymbolicCholeskyRaw;
use faer::Mat;
use nalgebra::{Matrix4, Matrix6};
use shared::api::{CurvatureSolve, SectionOptions};
use shared::matrix::{mat4_from_na, mat6_from_na};
use shared::InitialCurvature;
use shared::{Mesh, MeshStats, SectionProperties};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::{Arc, OnceLock};

/// The result of a linear section analysis: the wire properties plus everything later steps need.
/// Cheap to clone (the model, matrices, factorization and warping are shared behind `Arc`).
///
/// A straight section of at least [`LEAN_DOFS`] unknowns keeps the properties, the factorization and
/// the warping fields; its model and matrices are rebuilt from the mesh on first read (`OnDemand`,
/// the same code on the same data, so the same values as stored ones), which keeps the analysis's
/// peak memory under that of the factor plus the matrices (docs/notes/section-speed.md).
///
/// Orders: see `SectionProperties` (VABS `[F1, F2, F3, M1, M2, M3]` x `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`),
/// dof layout `3a + c` (see `model`), rigid-section strains ψ in VABS strain order.
#[derive(Debug, Clone)]
pub struct Section {
    pub properties: SectionProperties,
    /// Integration-point data: positions, weights, beam-frame `D`, shape functions per element.
    pub model: OnDemand<SectionModel>,
    /// The six FE matrices `E, R, A, C, L, M` plus rigid modes and constraint columns (`assembly`).
    pub matrices: OnDemand<SectionMatrices>,
    /// The single factorization, reusable for any number of extra right-hand sides.
    pub system: Arc<SaddleSystem>,
    /// Giavotto warping per unit force and the classical zeroth-order warping `V̂0` (`warping`).
    pub warping: Arc<WarpingFields>,
    /// The nonlinear laws built from this analysis on first use, shared by every clone (`law`).
    pub(crate) laws: Arc<SectionLaws>,
    /// For a mesh with an initial twist or curvature: its exact classical problem, solved by the
    /// analysis (option `curvature: exact`) or on first use (recovery); `None` for a straight beam
    /// (`docs/theory/section-analysis.md` §2.13).
    pub(crate) curved: Option<Arc<CurvedState>>,
}

/// The exact classical problem of a curved section, solved once (`Section::curved_classical`).
pub(crate) struct CurvedState {
    k: InitialCurvature,
    pattern: Arc<SharedPattern>,
    solved: OnceLock<Arc<CurvedClassical>>,
}

impl std::fmt::Debug for CurvedState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CurvedState")
            .field("k", &self.k)
            .field("solved", &self.solved)
            .finish_non_exhaustive()
    }
}

impl Section {
    /// The exact classical problem of an initially twisted or curved section (its stiffness and
    /// warping, `docs/theory/section-analysis.md` §2.13), solved on first call unless the analysis
    /// solved it (option `curvature: exact`); `None` for a straight section. The solve is direct
    /// (`curved`); errors only if its bordered system is singular, which admissible input does not
    /// produce.
    pub fn curved_classical(&self) -> Result<Option<Arc<CurvedClassical>>, SectionError> {
        let Some(state) = &self.curved else {
            return Ok(None);
        };
        if let Some(c) = state.solved.get() {
            return Ok(Some(c.clone()));
        }
        let c = Arc::new(curved_classical(
            &self.model,
            &state.pattern,
            &self.matrices,
            &state.k,
        )?);
        // two threads may both solve; the first one's answer is kept (the same numbers)
        Ok(Some(state.solved.get_or_init(|| c).clone()))
    }

    /// The mesh's initial twist and curvature (`docs/theory/section-analysis.md` §2.13); `None` for a
    /// straight beam (absent or all-zero field).
    pub fn initial_curvature(&self) -> Option<InitialCurvature> {
        self.curved.as_ref().map(|c| c.k)
    }

    /// Load vector `b = ∫ (Γ_h N)ᵀ D Γ_g dA` (n×k) of 3-D strain modes `Γ_g(x2, x3)` (Voigt
    /// `[11, 22, 33, 23, 13, 12]`, engineering shear, per unit amplitude), integrated with the model's
    /// Gauss rules. Example: the axial mode `½ r²` is `|x2, x3| [0.5 * (x2*x2 + x3*x3), 0., 0., 0., 0., 0.]`.
    pub fn mode_load(&self, modes: &[&dyn Fn(f64, f64) -> [f64; 6]]) -> Mat<f64> {
        let mut b = Mat::<f64>::zeros(self.model.ndof, modes.len());
        for el in &self.model.elements {
            for p in &el.points {
                for (k, f) in modes.iter().enumerate() {
                    let g = f(p.x2, p.x3);
                    let dg = el.d * nalgebra::Vector6::from_column_slice(&g);
                    for (ln, &node) in el.nodes.iter().enumerate() {
                        for c in 0..3 {
                            let [(r0, v0), (r1, v1)] = crate::assembly::gamma_h_col(p, ln, c);
                            b[(3 * node + c, k)] += p.weight * (v0 * dg[r0] + v1 * dg[r1]);
                        }
                    }
                }
            }
        }
        b
    }

    /// Classical warping responses with the stored factorization: solves `E v + D4 μ = rhs` column by
    /// column under the 4 area-weighted null-mode constraints `∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0`.
    /// The warping minimizing the energy of a strain mode with load `b` (see [`Section::mode_load`]) is
    /// `solve_classical(&(-b))`.
    pub fn solve_classical(&self, rhs: &Mat<f64>) -> Mat<f64> {
        self.system.solve_classical(rhs)
    }
}

/// The factorization plan of `model`'s warping operator (values not needed), nodes in AMD order on the
/// node graph. (Nested dissection on the coordinates, [`ordering_cost`], gave larger factors on every
/// mesh measured: docs/notes/section-speed.md, "Nested dissection".)
fn plan(
    nodes: &[[f64; 2]],
    pattern: &SharedPattern,
    decoupled: bool,
    inplane_quadratic: Option<[f64; 3]>,
) -> Result<FactorPlan, SectionError> {
    FactorPlan::deferring_inplane(
        pattern.symbolic().as_ref().as_ref(),
        pattern.node_graph(),
        nodes,
        node_amd(pattern.node_graph()),
        decoupled,
        inplane_quadratic,
    )
}

/// The node pattern of `mesh` (built on this thread: the assembly needs it too) and the factorization
/// [`plan`] started beside it (on a pool thread where the mesh is worth a second one, `pipeline`).
fn pattern_and_plan(
    mesh: &Mesh,
    decoupled: bool,
    inplane_quadratic: Option<[f64; 3]>,
) -> (Arc<SharedPattern>, Beside<Result<FactorPlan, SectionError>>) {
    let parallel = pipeline::worth_a_second_thread(3 * mesh.nodes.len());
    let pattern = {
        let elements: Vec<&[usize]> = mesh.elements.iter().map(|e| &e.nodes[..]).collect();
        Arc::new(SharedPattern::from_connectivity(
            mesh.nodes.len(),
            &elements,
        ))
    };
    let beside = {
        // the job may outlive this call (`pipeline`): it owns a copy of the coordinates
        let nodes = mesh.nodes.clone();
        let pattern = pattern.clone();
        Beside::start(parallel, move || {
            plan(&nodes, &pattern, decoupled, inplane_quadratic)
        })
    };
    (pattern, beside)
}

/// [`plan`] with the node order `order` (`None`: faer orders the dofs).
fn plan_ordered(
    nodes: &[[f64; 2]],
    pattern: &SharedPattern,
    decoupled: bool,
    order: Option<Vec<usize>>,
) -> Result<FactorPlan, SectionError> {
    FactorPlan::new(
        pattern.symbolic().as_ref().as_ref(),
        pattern.node_graph(),
        nodes,
        order,
        decoupled,
    )
}

/// Size and cost of the factorization of `mesh`'s pinned warping operator under one node order
/// (a measurement aid: `examples/ordering_compare.rs`).
#[derive(Debug, Clone, Copy)]
pub struct OrderingCost {
    /// Stored values of the (supernodal) factor.
    pub factor_values: usize,
    /// Floating-point operations of the numeric factorization, from the supernodal structure
    /// (`Σ` over the columns of the squared column length).
    pub factor_flops: f64,
    /// Workspace of the numeric factorization (faer's requirement), bytes.
    pub factor_scratch_bytes: usize,
    /// CPU seconds (all threads) of the node ordering.
    pub order_cpu_s: f64,
    /// CPU seconds (all threads) of the rest of the plan (pattern of `Ē`, symbolic analysis).
    pub plan_cpu_s: f64,
    /// CPU seconds (all threads) of the numeric factorization and the classical Schur complement.
    pub factor_cpu_s: f64,
}

/// [`OrderingCost`] of `mesh` with nested dissection (`nested`) or AMD on the node graph.
/// Errors: those of [`analyze`].
pub fn ordering_cost(mesh: &Mesh, nested: bool) -> Result<OrderingCost, SectionError> {
    let model = SectionModel::build(mesh)?;
    let pattern = SharedPattern::new(&model);
    let warping = assemble_warping(&model, &pattern);
    let decoupled = w1_decoupled_d(model.elements.iter().map(|e| &e.d));
    let cpu = || pipeline::process_cpu_ns().unwrap_or(0) as f64 * 1e-9;
    let t0 = cpu();
    let order = if nested {
        node_nested_dissection(pattern.node_graph(), &model.nodes)
    } else {
        node_amd(pattern.node_graph())
    };
    let t1 = cpu();
    let plan = plan_ordered(&model.nodes, &pattern, decoupled, order)?;
    let t2 = cpu();
    let symbolics: Vec<_> = plan.symbolics().cloned().collect();
    let sys = SaddleSystem::factor_planned(&warping.view(), plan)?;
    let t3 = cpu();
    drop(sys);
    let factor_flops = symbolics
        .iter()
        .map(|symbolic| match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => (0..s.n_supernodes())
                .map(|k| {
                    let cols = (s.supernode_end()[k] - s.supernode_begin()[k]) as f64;
                    let below =
                        (s.col_ptr_for_row_idx()[k + 1] - s.col_ptr_for_row_idx()[k]) as f64;
                    // column j of the supernode has (cols - j) + below entries
                    (0..cols as usize)
                        .map(|j| (cols - j as f64 + below).powi(2))
                        .sum::<f64>()
                })
                .sum::<f64>(),
            SymbolicCholeskyRaw::Simplicial(s) => {
                let cp = s.col_ptr();
                (0..cp.len() - 1)
                    .map(|j| ((cp[j + 1] - cp[j]) as f64).powi(2))
                    .sum()
            }
        })
        .sum();
    Ok(OrderingCost {
        factor_values: symbolics.iter().map(|s| s.len_val()).sum(),
        // the blocks are factored one after the other: the largest workspace is the requirement
        factor_scratch_bytes: symbolics
            .iter()
            .map(|s| {
                s.factorize_numeric_llt_scratch::<f64>(faer::Par::Seq, Default::default())
                    .unaligned_bytes_required()
            })
            .max()
            .unwrap_or(0),
        factor_flops,
        order_cpu_s: t1 - t0,
        plan_cpu_s: t2 - t1,
        factor_cpu_s: t3 - t2,
    })
}

/// From this many unknowns on (about 11 000 Q8 elements), [`analyze`] of a section it does not take on
/// the lean path (one with an initial curvature, [`LEAN_DOFS`]) assembles `C`, `M` and `L` after
/// the factorization instead of beside the factorization plan: the run loses the overlap of that assembly
/// with the plan on the second thread, but the values of `C` and `M` (two arrays the size of `E`) are no
/// longer alive while the factor, `Ē` and faer's workspace are (measurements: docs/notes/section-speed.md).
/// Same code on the same data either way, so the same bits.
pub const LATE_COUPLING_DOFS: usize = 100_000;

/// The coupling operators of [`analyze`]: being assembled beside the warping operator, or to be
/// assembled on this pattern after the factorization ([`LATE_COUPLING_DOFS`]).
enum Coupling {
    Done(CouplingOperators),
    Beside(Beside<CouplingOperators>),
    Later(Arc<SharedPattern>),
}

/// Analyse a cross-section: validate the mesh, assemble, factor once, solve the Giavotto system.
///
/// Errors: input errors name the mesh field (`validate`, `material`); a numerical failure (singular
/// system) has no field.
///
/// Two threads (`pipeline`), when rayon's pool has a second one free and the mesh has at least
/// `pipeline::PARALLEL_MIN_DOFS` unknowns. The factorization plan (node ordering, symbolic analysis)
/// depends on the connectivity, the node coordinates and on whether the materials decouple `w1`, not on
/// the integration points, so once the mesh is validated and this thread has built the node pattern
/// (which the assembly needs too), a pool thread builds the plan while this thread builds the
/// integration-point model; then `C`, `M`, `L` (needed only after the factorization) are assembled on a
/// pool thread while this one assembles `E`, `R`, `A`; then, for a split section, a pool thread
/// factors the `w1` block of `Ē` while this one factors the `(w2, w3)` block (`saddle`). (With the
/// pattern on the pool thread as well, this thread waited for it and then again for the plan: the plan
/// is the longer branch, and the pattern is cheaper here than a hand-over and a wake-up.) Each result
/// is computed by the same code in the same order on either thread, so the results are bit-identical to
/// the one-thread run (`analysis_is_bit_identical_on_one_and_two_threads`).
///
/// A straight section of at least [`LEAN_DOFS`] unknowns is analysed as [`analyze_properties`] does
/// (elements streamed, `C` and `M` applied element by element), and keeps neither its model nor its
/// matrices: [`Section::model`] and [`Section::matrices`] are rebuilt from a copy of the mesh on first
/// read. Its numbers are those of [`analyze_properties`] (the same bits) and agree with the stored
/// path's to round-off (`rebuilt_parts_give_the_numbers_of_kept_ones`).
pub fn analyze(mesh: &Mesh, options: &SectionOptions) -> Result<Section, SectionError> {
    analyze_with(mesh, options, LATE_COUPLING_DOFS, LEAN_DOFS)
}

/// [`analyze`], assembling `C`, `M`, `L` after the factorization from `late_coupling_dofs` unknowns on
/// and taking the lean path (straight sections) from `lean_dofs` on.
fn analyze_with(
    mesh: &Mesh,
    options: &SectionOptions,
    late_coupling_dofs: usize,
    lean_dofs: usize,
) -> Result<Section, SectionError> {
    if 3 * mesh.nodes.len() >= lean_dofs && mesh.curvature().is_none() {
        let (properties, kept) = lean_analysis(mesh, true)?;
        let (system, warping) = kept.expect("the lean analysis keeps the system when asked to");
        return Ok(rebuilding_section(mesh, properties, system, warping));
    }
    let valid = validate(mesh)?;
    let d = element_stiffness(mesh, &valid);
    let decoupled = w1_decoupled_d(d.iter());
    // a straight split section whose in-plane classical response may be the quadratic field
    // (`inplane_quadratic`: its `(w2, w3)` block is then factored only if a later solve needs it)
    let quadratic = if decoupled && mesh.curvature().is_none() {
        inplane_quadratic::may_hold(mesh, &valid.kinds, &d)
    } else {
        None
    };
    let (pattern, beside) = pattern_and_plan(mesh, decoupled, quadratic);
    let model = Arc::new(SectionModel::from_validated(mesh, valid, d));
    // a large section assembles C, M, L only once the factorization is done (their values would
    // otherwise sit beside the factor, `Ē` and faer's workspace at the peak of the run); a smaller
    // one on a pool thread, beside the assembly of `E` on this one (`pipeline`: run here, after `E`,
    // when no pool thread is free)
    let curvature = mesh.curvature();
    // the curved warping problem is assembled on the same pattern after the factorization
    let curved_pattern = curvature.as_ref().map(|_| pattern.clone());
    let parallel = pipeline::worth_a_second_thread(3 * mesh.nodes.len());
    let coupling = if 3 * mesh.nodes.len() >= late_coupling_dofs {
        Some(Coupling::Later(pattern.clone()))
    } else if parallel {
        let (model, pattern) = (model.clone(), pattern.clone());
        Some(Coupling::Beside(Beside::start(true, move || {
            assemble_coupling(&model, &pattern)
        })))
    } else {
        None
    };
    let warping = assemble_warping(&model, &pattern);
    // without a pool thread, `C`, `M`, `L` right after `E`, before the factorization: assembled after
    // it instead, their large arrays land where the factorization's freed ones were, and the C
    // library's heap returns that top to the system and faults it in again at every analysis
    let coupling = coupling.unwrap_or_else(|| Coupling::Done(assemble_coupling(&model, &pattern)));
    // the node pattern's per-element positions and node graph are no longer needed here (the
    // matrices share its CSC pattern through their own `Arc`)
    drop(pattern);
    // mass, area and the mesh statistics need no operator: computed here, where a two-thread run may
    // otherwise wait for the factorization plan
    let mm = match &curvature {
        None => mass_moments(&model),
        Some(k) => mass_moments_curved(&model, k),
    };
    let area = model.area();
    let mass_center = if mm[0] > 0.0 {
        [mm[1] / mm[0], mm[2] / mm[0]]
    } else {
        // massless section: report the area centroid
        let (s2, s3) = model
            .elements
            .iter()
            .flat_map(|e| e.points.iter())
            .fold((0.0, 0.0), |acc, p| {
                (acc.0 + p.weight * p.x2, acc.1 + p.weight * p.x3)
            });
        [s2 / area, s3 / area]
    };
    let mut element_types = BTreeMap::new();
    for el in &model.elements {
        *element_types.entry(el.kind.name().to_string()).or_insert(0) += 1;
    }
    let factor_plan = beside.result()?;
    // the plan's decoupling comes from the materials, which guarantees the exact zeros it leaves out
    let sys = SaddleSystem::factor_planned_unchecked(&warping.view(), factor_plan)?;
    let coupling = match coupling {
        Coupling::Done(c) => c,
        Coupling::Beside(c) => c.result(),
        Coupling::Later(pattern) => assemble_coupling(&model, &pattern),
    };
    let mats = SectionMatrices::from_parts(warping, coupling);
    let v0 = zeroth_order_warping(&mats, &sys);
    let mut a4 = classical_stiffness(&mats, &v0);
    let (sol, curved) = match (&curvature, curved_pattern) {
        (Some(k), Some(sp)) => {
            // a mesh without curvature never comes here
            let (mut sol, czr) = giavotto_and_czr(&mats, &sys);
            let solved = OnceLock::new();
            let compliance;
            let stiffness = match options.curvature {
                CurvatureSolve::Exact => {
                    // the classical problem and the whole 6x6 (the curved central solution,
                    // `curved_shear`) on one factorization of the curved operator; the stored
                    // warping fields stay the straight beam's (curved recovery solves its own)
                    let (cc, shear) = curved_exact(&model, &mats, &sp, k)?;
                    let a = cc.stiffness;
                    let _ = solved.set(Arc::new(cc));
                    // (where the shear rows' solution leaves its reactions the analysis says so,
                    // `curved_warping_not_converged`, rather than serve straight shear rows under
                    // the name `exact`: docs §2.13)
                    compliance = Some(shear.compliance);
                    a
                }
                CurvatureSolve::Expansion => {
                    // the classical stiffness to second order in k (`curvature`), the whole 6x6 to
                    // first order with its classical block to second (`curvature_shear`), one pass
                    // over the Gauss points for both. (Run
                    // beside the Giavotto solves with `rayon::join` it was slower on a busy machine.)
                    let e = expansion(&model, &mats, &sys, &sol, &czr, &v0, k)?;
                    let f1 = e.first.compliance;
                    compliance = expansion_compliance(&sol.compliance, &f1, &a4, &e.a1, &e.a2);
                    a4 + e.a1 + e.a2
                }
            };
            sol.compliance = compliance.ok_or_else(|| {
                SectionError::numerical(
                    "singular_stiffness",
                    "the classical stiffness of the curved beam is singular",
                )
            })?;
            a4 = stiffness;
            let state = CurvedState {
                k: *k,
                pattern: sp,
                solved,
            };
            (sol, Some(Arc::new(state)))
        }
        _ => (giavotto(&mats, &sys), None),
    };
    let properties = properties_from(
        &sol.compliance,
        &a4,
        &mm,
        area,
        mass_center,
        MeshStats {
            nodes: model.nodes.len(),
            elements: model.elements.len(),
            dofs: model.ndof,
            element_types,
        },
    )?;
    debug_assert_eq!(sol.y.ncols(), NPSI);
    Ok(Section {
        properties,
        model: OnDemand::kept(model),
        matrices: OnDemand::kept(Arc::new(mats)),
        system: Arc::new(sys),
        warping: Arc::new(WarpingFields {
            x: sol.x,
            dx: sol.dx,
            y: sol.y,
            v0,
        }),
        laws: Arc::default(),
        curved,
    })
}

/// From this many unknowns on (the size of [`LATE_COUPLING_DOFS`]), [`analyze_properties`] and, for a
/// straight section, [`analyze`] take the lean path: the mesh's elements are streamed instead of
/// stored, `E` is freed before the numeric factorization and `C`, `M` are never assembled; a
/// [`Section`] from it rebuilds its model and matrices on first read (peak memory:
/// docs/notes/section-speed.md). Below it the properties are those of the stored path (same bits), so
/// small analyses keep the two-thread pipeline.
pub const LEAN_DOFS: usize = 100_000;

/// The wire properties of [`analyze`], without what later steps (recovery, the nonlinear laws, curved
/// problems) need: for an analysis that asks for nothing else (the CLI's `analyze` and `bench`).
///
/// A straight section of at least [`LEAN_DOFS`] unknowns takes the lean path: each element's
/// integration points are built, added to `E`, `R`, `A`, the constraints and the mass sums, and dropped
/// (the model is never stored); `Ē` is gathered and `E` freed before the numeric factorization; the
/// products of `C`, `M` with the four columns of `Ē⁻¹R_cl` are formed element by element in a second
/// stream (`assembly::CouplingProducts`). Everything but those products is the same code on the same
/// data as [`analyze`]; the products sum the element contributions in another order, so the properties
/// agree with [`analyze`]'s to round-off (`lean_properties_agree_with_the_full_analysis`). Meshes with an
/// initial curvature, and smaller ones, return [`analyze`]'s properties. Errors: those of [`analyze`].
pub fn analyze_properties(
    mesh: &Mesh,
    options: &SectionOptions,
) -> Result<SectionProperties, SectionError> {
    analyze_properties_with(mesh, options, LEAN_DOFS)
}

/// [`analyze_properties`], taking the lean path from `lean_dofs` unknowns on.
fn analyze_properties_with(
    mesh: &Mesh,
    options: &SectionOptions,
    lean_dofs: usize,
) -> Result<SectionProperties, SectionError> {
    if 3 * mesh.nodes.len() < lean_dofs || mesh.curvature().is_some() {
        return analyze_with(mesh, options, LATE_COUPLING_DOFS, usize::MAX).map(|s| s.properties);
    }
    lean_analysis(mesh, false).map(|(p, _)| p)
}

/// A section of `mesh` around the lean path's `system` and `warping`, its model and matrices built
/// from a copy of `mesh` on first read by the code the stored path uses ([`SectionModel::build`],
/// [`assemble`]).
fn rebuilding_section(
    mesh: &Mesh,
    properties: SectionProperties,
    system: SaddleSystem,
    warping: WarpingFields,
) -> Section {
    let mesh = Arc::new(mesh.clone());
    let model = OnDemand::later(move || {
        SectionModel::build(&mesh).expect("the analysis validated this mesh")
    });
    let matrices = {
        let model = model.clone();
        OnDemand::later(move || assemble(&model))
    };
    Section {
        properties,
        model,
        matrices,
        system: Arc::new(system),
        warping: Arc::new(warping),
        laws: Arc::default(),
        curved: None,
    }
}

/// The lean path of [`analyze_properties`] on a straight mesh; with `whole`, also the saddle system
/// and the warping fields of a [`Section`] (the same properties either way, bit for bit: the extra
/// fields are formed after the Giavotto solve from what it leaves).
#[allow(clippy::type_complexity)]
fn lean_analysis(
    mesh: &Mesh,
    whole: bool,
) -> Result<(SectionProperties, Option<(SaddleSystem, WarpingFields)>), SectionError> {
    let valid = validate(mesh)?;
    let d = element_stiffness(mesh, &valid);
    let decoupled = w1_decoupled_d(d.iter());
    let ndof = 3 * mesh.nodes.len();
    let max_nodes = valid.kinds.iter().map(|k| k.nodes()).max().unwrap_or(0);
    let quadratic = if decoupled {
        inplane_quadratic::may_hold(mesh, &valid.kinds, &d)
    } else {
        None
    };
    let (pattern, beside) = pattern_and_plan(mesh, decoupled, quadratic);
    // one pass over the elements: `E`, `A` and every sum of `analyze` that needs the integration
    // points alone (mass moments, area, weighted centroid), in the model's order
    let mut assembler = WarpingAssembler::new(Some(&pattern), ndof, max_nodes, WarpingParts::EAndA);
    let mut mm = [0.0; 6];
    let mut area = 0.0;
    let (mut s2, mut s3) = (0.0, 0.0);
    let mut element_types = BTreeMap::new();
    for (e, de) in d.iter().enumerate() {
        let el = model_element(mesh, &valid, e, *de);
        assembler.add(e, &el);
        mass_sums(&el, &mut mm);
        for p in &el.points {
            area += p.weight;
            s2 += p.weight * p.x2;
            s3 += p.weight * p.x3;
        }
        *element_types.entry(el.kind.name().to_string()).or_insert(0) += 1;
    }
    let (e_op, _, a, _) = assembler.finish_parts();
    let e_op = e_op.expect("E was assembled");
    // the pattern is freed once the plan is built (the plan's task holds the other reference) and
    // `E` lets go of it in the factorization
    drop(pattern);
    let mass_center = if mm[0] > 0.0 {
        [mm[1] / mm[0], mm[2] / mm[0]]
    } else {
        [s2 / area, s3 / area]
    };
    // the element stiffnesses are computed again after the factorization (the same function of the
    // same data) rather than kept beside it
    drop(d);
    let factor_plan = beside.result()?;
    let factor = SaddleSystem::factor_alone(e_op, factor_plan)?;
    // a second pass for `R` and the constraint columns (the same sums in the same order as in
    // `analyze`), which were not kept beside the factor and its workspace either
    let d = element_stiffness(mesh, &valid);
    let mut assembler = WarpingAssembler::new(None, ndof, max_nodes, WarpingParts::RAndConstraints);
    for (e, de) in d.iter().enumerate() {
        assembler.add(e, &model_element(mesh, &valid, e, *de));
    }
    let (_, r, _, constraints) = assembler.finish_parts();
    let modes = rigid_modes4(&mesh.nodes);
    let sys = SaddleSystem::around_factor(factor, &r, &a, &modes, &constraints)?;
    drop((modes, constraints));
    let mut sys = sys;
    // a properties-only analysis needs `V̂0` for `a4` alone; a whole section forms it after the
    // Giavotto solve (off the peak of the run). Either way the gauge columns are freed until then.
    let a4_now = if whole {
        None
    } else {
        let v0 = sys.zeroth_order_warping();
        let a4 = classical_stiffness_of(&a, &r, &v0);
        drop(v0);
        Some(a4)
    };
    sys.release_classical_gauge();
    let mut products = CouplingProducts::new(&sys.zr, max_nodes);
    for (e, de) in d.into_iter().enumerate() {
        products.add(&model_element(mesh, &valid, e, de));
    }
    let (products, zmz, l) = products.finish();
    // `L` is given up to the solve, which frees it before the triangular solves
    let (sol, _) = giavotto_with_products(&sys, &r, Cow::Owned(l), &a, products, &zmz, false);
    let (a4, kept) = match a4_now {
        Some(a4) => (a4, None),
        None => {
            // the constraint columns again, from a pass over the elements (the same sums in the same
            // order as before the solve, so the same bits), the null modes from the coordinates
            drop(r);
            let d = element_stiffness(mesh, &valid);
            let mut assembler =
                WarpingAssembler::new(None, ndof, max_nodes, WarpingParts::RAndConstraints);
            for (e, de) in d.into_iter().enumerate() {
                assembler.add(e, &model_element(mesh, &valid, e, de));
            }
            let (_, r, _, constraints) = assembler.finish_parts();
            sys.restore_classical_gauge(&rigid_modes4(&mesh.nodes), &constraints);
            drop(constraints);
            let v0 = sys.zeroth_order_warping();
            let a4 = classical_stiffness_of(&a, &r, &v0);
            drop(r);
            let dx = warping_derivative(&sys);
            let warping = WarpingFields {
                x: sol.x,
                dx,
                y: sol.y,
                v0,
            };
            (a4, Some((sys, warping)))
        }
    };
    let properties = properties_from(
        &sol.compliance,
        &a4,
        &mm,
        area,
        mass_center,
        MeshStats {
            nodes: mesh.nodes.len(),
            elements: mesh.elements.len(),
            dofs: ndof,
            element_types,
        },
    )?;
    Ok((properties, kept))
}

/// The four null modes of `E` at the node coordinates `nodes`: the first four columns of
/// `SectionMatrices::modes` (the same values).
fn rigid_modes4(nodes: &[[f64; 2]]) -> Mat<f64> {
    let mut modes = Mat::<f64>::zeros(3 * nodes.len(), 4);
    for (i, x) in nodes.iter().enumerate() {
        modes[(3 * i, 0)] = 1.0;
        modes[(3 * i + 1, 1)] = 1.0;
        modes[(3 * i + 2, 2)] = 1.0;
        modes[(3 * i + 1, 3)] = -x[1];
        modes[(3 * i + 2, 3)] = x[0];
    }
    modes
}

/// The wire properties from the 6x6 compliance, the classical stiffness `a4`, the mass moments `mm`, the
/// area and mass centre. Errors: a singular or non-finite stiffness.
fn properties_from(
    compliance: &Matrix6<f64>,
    a4: &Matrix4<f64>,
    mm: &[f64; 6],
    area: f64,
    mass_center: [f64; 2],
    mesh_stats: MeshStats,
) -> Result<SectionProperties, SectionError> {
    let k6 = compliance.try_inverse().ok_or_else(|| {
        SectionError::numerical("singular_compliance", "the 6x6 compliance is singular")
    })?;
    let k6 = (k6 + k6.transpose()) * 0.5;
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if !finite(k6.as_slice()) || !finite(a4.as_slice()) {
        return Err(SectionError::numerical(
            "non_finite_result",
            "the analysis produced non-finite stiffness values",
        ));
    }
    let tc = tension_center(a4).ok_or_else(|| {
        SectionError::numerical("singular_stiffness", "the classical stiffness is singular")
    })?;
    let sc = shear_center(compliance);
    let angle = principal_bending_angle_deg(a4).ok_or_else(|| {
        SectionError::numerical("singular_stiffness", "the classical stiffness is singular")
    })?;
    let properties = SectionProperties {
        timoshenko_stiffness: mat6_from_na(&k6),
        classical_stiffness: mat4_from_na(a4),
        mass_matrix: mat6_from_na(&mass_matrix(mm)),
        mass_per_length: mm[0],
        area,
        mass_center,
        tension_center: tc,
        shear_center: sc,
        principal_bending_angle_deg: angle,
        mesh_stats,
    };
    Ok(properties)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two-thread pipeline computes every operator with the same code in the same order as one thread:
    /// the properties must agree to the last bit (an invariant of the implementation, no tolerance).
    /// Anisotropic material so that the coupled (not split) factorization is exercised too.
    #[test]
    fn analysis_is_bit_identical_on_one_and_two_threads() {
        let meshes = crate::mesh_gen::test_support::split_and_coupled_rectangles(12, 8);
        for (i, mesh) in meshes.into_iter().enumerate() {
            assert!(3 * mesh.nodes.len() >= pipeline::PARALLEL_MIN_DOFS);
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| analyze(&mesh, &SectionOptions::default()).unwrap())
            };
            let (one, two) = (on(1), on(2));
            let bits = |s: &Section| serde_json::to_string(&s.properties).unwrap();
            assert_eq!(bits(&one), bits(&two), "material {i}");
        }
    }
}

#[cfg(test)]
mod late_coupling_tests {
    use super::*;

    /// Assembling `C`, `M`, `L` after the factorization (what large sections do) runs the same code on the
    /// same data as assembling them before it: properties and warping fields agree to the last bit (an
    /// invariant of the implementation, no tolerance), on a split (isotropic) and a coupled (30° ply)
    /// section.
    #[test]
    fn late_coupling_assembly_gives_the_same_bits() {
        let meshes = crate::mesh_gen::test_support::split_and_coupled_rectangles(8, 5);
        for (i, mesh) in meshes.into_iter().enumerate() {
            let opts = SectionOptions::default();
            let early = analyze_with(&mesh, &opts, usize::MAX, usize::MAX).unwrap();
            let late = analyze_with(&mesh, &opts, 0, usize::MAX).unwrap();
            let json = |s: &Section| serde_json::to_string(&s.properties).unwrap();
            assert_eq!(json(&early), json(&late), "material {i}");
            let bits = |m: &Mat<f64>| -> Vec<u64> {
                (0..m.ncols())
                    .flat_map(|j| m.col_as_slice(j).iter().map(|v| v.to_bits()))
                    .collect()
            };
            assert_eq!(bits(&early.warping.x), bits(&late.warping.x));
            assert_eq!(bits(&early.warping.v0), bits(&late.warping.v0));
            assert_eq!(early.matrices.c.val(), late.matrices.c.val());
            assert_eq!(early.matrices.m.val(), late.matrices.m.val());
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use crate::assembly::{assemble, w1_decoupled};
    use crate::mesh_gen::{self, ElementKind};
    use crate::model::SectionModel;

    /// The factorization plan leaves the `w1`–`(w2, w3)` blocks out when the materials say they vanish
    /// (`w1_decoupled`): check against the assembled `E` itself that they are then exact zeros, and that a
    /// ply angle (which couples them) is detected. Reference: the structure of `E` (module doc of
    /// `assembly`), no tolerance.
    #[test]
    fn materials_decide_the_w1_coupling_exactly_as_the_assembled_operator_does() {
        let ortho = crate::mesh_gen::test_support::cfrp();
        for (kind, ply_deg, expect) in [
            (ElementKind::Quad8, 0.0, true),
            (ElementKind::Tri6, 0.0, true),
            (ElementKind::Quad8, 30.0, false),
        ] {
            let mut mesh = mesh_gen::rectangle(0.1, 0.05, 6, 4, kind, "m", ortho.clone()).unwrap();
            for el in &mut mesh.elements {
                el.theta3_deg = ply_deg;
            }
            let model = SectionModel::build(&mesh).unwrap();
            let e = assemble(&model).e;
            let (cp, ri, v) = (e.symbolic().col_ptr(), e.symbolic().row_idx(), e.val());
            let coupled = (0..e.ncols()).any(|j| {
                (cp[j]..cp[j + 1]).any(|p| (ri[p] % 3 == 0) != (j % 3 == 0) && v[p] != 0.0)
            });
            assert_eq!(w1_decoupled(&model), expect, "{kind:?} ply {ply_deg}");
            assert_eq!(!coupled, expect, "{kind:?} ply {ply_deg}");
        }
    }
}

#[cfg(test)]
mod lean_tests {
    use super::*;
    use crate::mesh_gen::{self, ElementKind};
    use shared::Material;

    /// The lean path (elements streamed, `E` freed before the factorization, `C` and `M` applied
    /// element by element) against the full analysis, forced on small meshes: the same code but for
    /// the order in which the products with `C` and `M` are summed, so round-off apart the same numbers.
    /// Reference: `analyze` (its own tests check it against closed forms and VABS/BECAS); tolerance 1e-12
    /// of each matrix's largest entry. A split (isotropic) and a coupled (30° ply) section, Q8 and a mixed
    /// mesh with Q16 elements (the 16-node sums), and a massless material (area centroid).
    #[test]
    fn lean_properties_agree_with_the_full_analysis() {
        let iso = Material::Isotropic {
            E: 70e9,
            nu: 0.3,
            rho: 2700.0,
        };
        let massless = Material::Isotropic {
            E: 70e9,
            nu: 0.3,
            rho: 0.0,
        };
        let cases = [
            (ElementKind::Quad8, iso.clone(), 0.0),
            (
                ElementKind::Quad8,
                crate::mesh_gen::test_support::cfrp(),
                30.0,
            ),
            (
                ElementKind::Quad16,
                crate::mesh_gen::test_support::cfrp(),
                0.0,
            ),
            (ElementKind::Tri6, massless, 0.0),
        ];
        for (i, (kind, material, ply)) in cases.into_iter().enumerate() {
            let mut mesh = mesh_gen::rectangle(0.1, 0.05, 7, 4, kind, "m", material).unwrap();
            for el in &mut mesh.elements {
                el.theta3_deg = ply;
            }
            let opts = SectionOptions::default();
            let full = analyze(&mesh, &opts).unwrap().properties;
            let lean = analyze_properties_with(&mesh, &opts, 0).unwrap();
            let close = |a: &[f64], b: &[f64], what: &str| {
                let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(b) {
                    assert!(
                        (x - y).abs() <= 1e-12 * scale,
                        "case {i} {what}: {x} vs {y}"
                    );
                }
            };
            let flat6 = |m: &[[f64; 6]; 6]| m.iter().flatten().copied().collect::<Vec<_>>();
            close(
                &flat6(&full.timoshenko_stiffness),
                &flat6(&lean.timoshenko_stiffness),
                "K6",
            );
            // the classical stiffness, mass and centres do not use C or M: the same bits
            assert_eq!(
                full.classical_stiffness, lean.classical_stiffness,
                "case {i}"
            );
            assert_eq!(full.mass_matrix, lean.mass_matrix, "case {i}");
            assert_eq!(full.area, lean.area, "case {i}");
            assert_eq!(full.mass_center, lean.mass_center, "case {i}");
            assert_eq!(full.tension_center, lean.tension_center, "case {i}");
            // the shear centre against the section's size (it is near zero on these meshes)
            for (x, y) in full.shear_center.iter().zip(&lean.shear_center) {
                assert!(
                    (x - y).abs() <= 1e-12 * 0.1,
                    "case {i} shear centre: {x} vs {y}"
                );
            }
            assert_eq!(full.mesh_stats, lean.mesh_stats, "case {i}");
        }
    }

    /// The bits of a dense block, column by column.
    fn bits(m: &Mat<f64>) -> Vec<u64> {
        (0..m.ncols())
            .flat_map(|j| m.col_as_slice(j).iter().map(|v| v.to_bits()))
            .collect()
    }

    /// `a` and `b` within `tol` of `a`'s largest entry.
    fn close_mat(a: &Mat<f64>, b: &Mat<f64>, tol: f64, what: &str) {
        assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()), "{what}");
        let scale = (0..a.ncols())
            .flat_map(|j| a.col_as_slice(j).iter())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..a.ncols() {
            for (x, y) in a.col_as_slice(j).iter().zip(b.col_as_slice(j)) {
                assert!((x - y).abs() <= tol * scale, "{what}: {x} vs {y}");
            }
        }
    }

    /// Every number of two JSON answers of the same shape, each array of numbers within `tol` of its
    /// largest entry plus `floor` (for quantities that vanish in exact arithmetic).
    fn close_json(a: &serde_json::Value, b: &serde_json::Value, tol: f64, floor: f64, path: &str) {
        use serde_json::Value;
        match (a, b) {
            (Value::Array(x), Value::Array(y)) if x.iter().all(Value::is_number) => {
                assert_eq!(x.len(), y.len(), "{path}");
                let v = |v: &Value| v.as_f64().unwrap();
                let scale = x.iter().fold(0.0f64, |m, e| m.max(v(e).abs()));
                for (p, q) in x.iter().zip(y) {
                    assert!(
                        (v(p) - v(q)).abs() <= tol * scale + floor,
                        "{path}: {p} vs {q}"
                    );
                }
            }
            (Value::Array(x), Value::Array(y)) => {
                assert_eq!(x.len(), y.len(), "{path}");
                for (k, (p, q)) in x.iter().zip(y).enumerate() {
                    close_json(p, q, tol, floor, &format!("{path}[{k}]"));
                }
            }
            (Value::Object(x), Value::Object(y)) => {
                assert_eq!(x.len(), y.len(), "{path}");
                for (k, p) in x {
                    close_json(p, &y[k], tol, floor, &format!("{path}.{k}"));
                }
            }
            (Value::Number(p), Value::Number(q)) => {
                let (p, q) = (p.as_f64().unwrap(), q.as_f64().unwrap());
                assert!(
                    (p - q).abs() <= tol * p.abs().max(q.abs()) + floor,
                    "{path}: {p} vs {q}"
                );
            }
            _ => assert_eq!(a, b, "{path}"),
        }
    }

    /// A section analysed by the lean path (forced on small meshes), whose model and matrices are
    /// rebuilt from the mesh on first read, against one that stored them. Reference: the stored path
    /// (`analyze` below [`LEAN_DOFS`], checked by its own tests against closed forms and VABS/BECAS).
    /// What is the same code on the same data must be the same bits (the rebuilt model and matrices,
    /// the classical stiffness, `V̂0`, `dx`, a classical solve); what sums `C` and `M` element by
    /// element (the Giavotto `x`, `y`, the 6x6 and what recovery derives from them) within 1e-12 of each
    /// block's largest entry. The properties are those of
    /// `analyze_properties`, bit for bit.
    #[test]
    fn rebuilt_parts_give_the_numbers_of_kept_ones() {
        use shared::recovery::{RecoverInput, RecoveryModel};
        let cases = [
            (
                ElementKind::Quad8,
                crate::mesh_gen::test_support::cfrp(),
                0.0,
            ),
            (
                ElementKind::Quad8,
                crate::mesh_gen::test_support::cfrp(),
                30.0,
            ),
            (
                ElementKind::Quad16,
                crate::mesh_gen::test_support::cfrp(),
                0.0,
            ),
        ];
        for (i, (kind, material, ply)) in cases.into_iter().enumerate() {
            let mut mesh = mesh_gen::rectangle(0.1, 0.05, 6, 4, kind, "m", material).unwrap();
            for el in &mut mesh.elements {
                el.theta3_deg = ply;
            }
            let opts = SectionOptions::default();
            let kept = analyze_with(&mesh, &opts, LATE_COUPLING_DOFS, usize::MAX).unwrap();
            let lean = analyze_with(&mesh, &opts, LATE_COUPLING_DOFS, 0).unwrap();
            assert!(kept.model.is_built() && kept.matrices.is_built());
            assert!(
                !lean.model.is_built() && !lean.matrices.is_built(),
                "case {i}"
            );
            let json = |p: &SectionProperties| serde_json::to_string(p).unwrap();
            assert_eq!(
                json(&lean.properties),
                json(&analyze_properties_with(&mesh, &opts, 0).unwrap()),
                "case {i}"
            );
            close_json(
                &serde_json::to_value(&kept.properties).unwrap(),
                &serde_json::to_value(&lean.properties).unwrap(),
                1e-12,
                // the shear centre, zero in exact arithmetic on these meshes: 1e-12 of the 0.1 m side
                1e-13,
                "properties",
            );
            // recovery, which reads the model and (with strain derivatives) `C` and `L`: a section
            // that rebuilds its matrices forms those products element by element, never building them
            let derivatives = Some([1e-3, 0.0, 0.0, 0.0, 2e-2, -1e-2]);
            for (model, strain_derivatives) in [
                (RecoveryModel::Linear, derivatives),
                (RecoveryModel::Linear, None),
                (RecoveryModel::Trapeze, None),
                (RecoveryModel::Exact, None),
            ] {
                let input = RecoverInput {
                    model,
                    strains: Some([1e-4, 2e-5, -1e-5, 3e-3, -2e-3, 1e-3]),
                    strain_derivatives,
                    ..Default::default()
                };
                let out = |s: &Section| {
                    serde_json::to_value(crate::recovery::recover(s, &input).unwrap()).unwrap()
                };
                close_json(
                    &out(&kept),
                    &out(&lean),
                    1e-10,
                    0.0,
                    &format!("case {i} {model:?}"),
                );
            }
            assert!(
                lean.model.is_built() && !lean.matrices.is_built(),
                "case {i}"
            );
            // the rebuilt parts
            assert_eq!(
                format!("{:?}", *kept.model),
                format!("{:?}", *lean.model),
                "case {i}"
            );
            let (a, b) = (&*kept.matrices, &*lean.matrices);
            assert!(lean.model.is_built() && lean.matrices.is_built());
            assert_eq!(a.e.val(), b.e.val());
            assert_eq!(a.c.val(), b.c.val());
            assert_eq!(a.m.val(), b.m.val());
            assert_eq!(a.e.symbolic().row_idx(), b.e.symbolic().row_idx());
            for (p, q) in [(&a.r, &b.r), (&a.l, &b.l), (&a.modes, &b.modes)] {
                assert_eq!(bits(p), bits(q), "case {i}");
            }
            assert_eq!(bits(&a.constraints), bits(&b.constraints), "case {i}");
            assert_eq!(a.a, b.a);
            assert_eq!(a.split, b.split);
            // the kept system and warping fields
            assert_eq!(kept.system.a_cl, lean.system.a_cl, "case {i}");
            assert_eq!(bits(&kept.warping.v0), bits(&lean.warping.v0), "case {i}");
            assert_eq!(bits(&kept.warping.dx), bits(&lean.warping.dx), "case {i}");
            close_mat(&kept.warping.x, &lean.warping.x, 1e-12, "x");
            let y = |s: &Section| Mat::<f64>::from_fn(6, 6, |r, c| s.warping.y[(r, c)]);
            close_mat(&y(&kept), &y(&lean), 1e-12, "y");
            let axial = |x2: f64, x3: f64| [0.5 * (x2 * x2 + x3 * x3), 0., 0., 0., 0., 0.];
            let load = |s: &Section| s.solve_classical(&s.mode_load(&[&axial]));
            assert_eq!(bits(&load(&kept)), bits(&load(&lean)), "case {i}");
        }
    }

    /// Below [`LEAN_DOFS`] `analyze_properties` is `analyze`'s properties, bit for bit.
    #[test]
    fn small_sections_get_the_full_analysis_properties() {
        let mesh = mesh_gen::rectangle(
            0.1,
            0.05,
            6,
            3,
            ElementKind::Quad8,
            "m",
            crate::mesh_gen::test_support::cfrp(),
        )
        .unwrap();
        let opts = SectionOptions::default();
        let json = |p: &SectionProperties| serde_json::to_string(p).unwrap();
        assert_eq!(
            json(&analyze(&mesh, &opts).unwrap().properties),
            json(&analyze_properties(&mesh, &opts).unwrap())
        );
    }
}
