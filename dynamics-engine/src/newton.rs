//! Newton iteration with the exact (AD) tangent and the reused sparse LU (assembly.rs).
//!
//! Dynamics: the iteration matrix is kept (chord/modified Newton) across iterations and steps while the
//! contraction ratio of the corrections stays below 0.25 and the step size is within 25 % of the one it
//! was built for; otherwise it is rebuilt (schemes §7: the prototype refreshed at ratio 0.1). A stale
//! matrix that fails is rebuilt once before the step is declared failed. Statics: full Newton.
//!
//! Convergence: the estimated error of the iterate, `inc·ρ/(1 − ρ)` with `inc` the largest nodal
//! correction (translations divided by the model length scale, Cayley increments as they are) and ρ
//! the contraction ratio, falls below `tol`. The energy statements of the schemes depend only on the
//! converged residual (schemes §7), so they hold to this tolerance whatever matrix is used.
use crate::assembly::{Ctx, System};
use crate::model::Model;

/// Newton settings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonOpts {
    pub tol: f64,
    pub max_iter: usize,
    pub len_ref: f64,
    /// Keep the iteration matrix while it contracts well (dynamics); false = full Newton (statics, where
    /// load steps change the tangent a lot and quadratic convergence matters more).
    pub chord: bool,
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
    let u0: Vec<f64> = u.to_vec();
    let stale_ok = opts.chord && sys.factored && (ctx.dt / sys.factored_dt - 1.0).abs() <= 0.25;
    match iterate(sys, model, ctx, u, opts, rhs, !stale_ok) {
        Ok(it) => Ok(it),
        Err(_) if stale_ok => {
            u.copy_from_slice(&u0);
            iterate(sys, model, ctx, u, opts, rhs, true)
        }
        Err(e) => Err(e),
    }
}

fn iterate(
    sys: &mut System,
    model: &Model,
    ctx: &Ctx,
    u: &mut [f64],
    opts: &NewtonOpts,
    rhs: &mut Vec<f64>,
    mut refresh: bool,
) -> Result<usize, String> {
    let n_node = sys.n_node;
    let mut prev_inc = f64::INFINITY;
    for it in 1..=opts.max_iter {
        sys.evaluate(model, ctx, u, refresh);
        if refresh {
            sys.factor()?;
            sys.factored_dt = ctx.dt;
        }
        rhs.clear();
        rhs.extend(sys.res.iter().map(|r| -r));
        if rhs.iter().any(|x| !x.is_finite()) {
            return Err("residual is not finite".into());
        }
        sys.solve(rhs);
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
        // Error of the iterate after a linearly converging correction: inc·ρ/(1 − ρ) (ρ = contraction
        // ratio, never less than inc); on the first iteration, without a ratio, a tenth of the tolerance.
        let ratio = inc / prev_inc;
        let err = if it == 1 {
            10.0 * inc
        } else if ratio < 1.0 {
            inc * (ratio / (1.0 - ratio)).max(1.0)
        } else {
            f64::INFINITY
        };
        if err <= opts.tol || inc == 0.0 {
            sys.evaluate(model, ctx, u, false);
            return Ok(it);
        }
        if ratio > 1.0 && !refresh && it > 1 {
            return Err("diverging with a stale iteration matrix".into());
        }
        refresh = !opts.chord || ratio > 0.25;
        prev_inc = inc;
    }
    Err(format!("no convergence in {} iterations", opts.max_iter))
}
