//! Newton iteration with the exact (AD) tangent and the reused sparse LU (assembly.rs).
//!
//! Convergence: the largest nodal correction (translations divided by the model length scale,
//! Cayley increments as they are) falls below `tol`. Because the tangent is exact the iteration is
//! quadratic, so the energy statements of the schemes hold to round-off once this test passes with a
//! small `tol` (schemes §7: the energy identities depend only on the converged residual).
use crate::assembly::{Ctx, System};
use crate::model::Model;

/// Newton settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonOpts {
    pub tol: f64,
    pub max_iter: usize,
    pub len_ref: f64,
}

/// Solves `R(u) = 0` starting from `u`. Returns the number of iterations, or a reason on failure.
/// On success `sys.res` and `sys.et` hold the values at the converged `u`.
pub(crate) fn solve(
    sys: &mut System,
    model: &Model,
    ctx: &Ctx,
    u: &mut [f64],
    opts: &NewtonOpts,
    rhs: &mut Vec<f64>,
) -> Result<usize, String> {
    let n_node = sys.n_node;
    for it in 1..=opts.max_iter {
        sys.evaluate(model, ctx, u, true);
        rhs.clear();
        rhs.extend(sys.res.iter().map(|r| -r));
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err("residual is not finite".into());
        }
        sys.factor_solve(rhs)?;
        let mut inc = 0.0f64;
        for (i, (ui, di)) in u.iter_mut().zip(rhs.iter()).enumerate() {
            if !di.is_finite() {
                return Err("Newton correction is not finite".into());
            }
            *ui += di;
            if i < n_node {
                let is_trans = (i % 6) < 3;
                let m = if is_trans {
                    di.abs() / opts.len_ref
                } else {
                    di.abs()
                };
                inc = inc.max(m);
            }
        }
        if inc <= opts.tol {
            sys.evaluate(model, ctx, u, false);
            return Ok(it);
        }
    }
    Err(format!("no convergence in {} iterations", opts.max_iter))
}
