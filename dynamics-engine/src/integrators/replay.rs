//! Replaying a run: Newton starts and factorizations recorded on an earlier run over the same grid
//! (coupling passes 2, 3, … replay pass 1's grid, `crate::coupling`; the grid and the choice of what to
//! replay are `step_control::Replay`).

use crate::state::Ctx;
use crate::system::dt_distance;

/// Converged Newton unknowns of the accepted steps of one run, to start Newton from on a later run over
/// the same time grid: coupling passes 2, 3, … (`crate::coupling`) differ from the previous pass only by
/// their frozen laws (the per-pass strain change, 1e-1 … 1e-5), so the previous pass's solution of a step
/// is much closer to this pass's than the predictor, and the chord iteration needs fewer iterations and
/// fewer matrix refreshes. The converged step is the same to the Newton tolerance whatever the start.
/// Layout of each `u`: the solver's unknowns (`system::pattern`, node blocks then joint multipliers)
/// with the multipliers stored physical (λ, not λ/lam_scale), because the scale depends on which
/// iteration matrix a run happened to reuse.
#[derive(Debug, Clone, Default)]
pub struct NewtonStarts {
    steps: Vec<StartStep>,
    /// The factorizations the run iterated on, in time order: a replay of the same grid carries them
    /// ([`Self::carried_factor`]).
    factors: Vec<CarriedFactor>,
    /// Set once [`CARRIED_BYTES`] stopped the recording of factorizations: past the last one kept, a
    /// replay carries none (the last ones kept are from an earlier time, stale in the configuration).
    factors_cut: bool,
    /// `factors[..released]` were freed by [`Self::release_passed`].
    released: usize,
}

/// A numeric LU of a recorded run's iteration matrix, with the start time of the first step that used it,
/// the Δt and the multiplier scale σ it was built for.
#[derive(Debug, Clone)]
pub(super) struct CarriedFactor {
    pub t_i: f64,
    pub dt: f64,
    pub sigma: f64,
    /// Unknowns of the system it factors (a guard: only a system of the same size installs it).
    pub n: usize,
    /// None once released (`NewtonStarts::release_passed`).
    pub lu: Option<crate::system::Lu>,
}

/// How many of the recorded run's latest factorizations before a step are looked at for it: the
/// matrix is stale in the configuration too, so only ones from the last few Δt levels are close.
const CARRIED_LOOKBACK: usize = 3;

/// Bound on the memory of one recorded pass's carried factorizations (bytes). The supernodal LU's
/// size is not exposed by faer, so it is estimated as [`LU_BYTES_PER_UNKNOWN`] per unknown: the
/// four-bar's 366-unknown EDS factor takes about 0.4 MB (1.1 kB per unknown), and the chain-like
/// patterns of beam models fill in proportion to their unknowns. The headline job keeps all of its
/// ~190 per pass under the bound; a model of 10^4 unknowns keeps about a dozen, and its later replayed
/// steps refresh as they would without carrying.
const CARRIED_BYTES: usize = 128 << 20;
const LU_BYTES_PER_UNKNOWN: usize = 1_100;

#[derive(Debug, Clone)]
pub(super) struct StartStep {
    t_i: f64,
    dt: f64,
    u: Vec<f64>,
}

impl NewtonStarts {
    /// Recorded steps.
    pub fn len(&self) -> usize {
        self.steps.len()
    }
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }
    /// Whether the record stopped keeping factorizations at its memory bound ([`CARRIED_BYTES`]): a
    /// run that follows it step by step could not tell where it stops (`Replay::follow`).
    pub fn is_cut(&self) -> bool {
        self.factors_cut
    }
    /// Records `f` unless the recorded factorizations would pass [`CARRIED_BYTES`]; once one is
    /// refused, no later one is recorded.
    pub(super) fn push_factor(&mut self, f: CarriedFactor) {
        let bytes = (self.factors.len() + 1) * f.n * LU_BYTES_PER_UNKNOWN;
        if self.factors_cut || bytes > CARRIED_BYTES {
            self.factors_cut = true;
            return;
        }
        self.factors.push(f);
    }

    /// The latest of the recorded run's factorizations used before time `t` (the last
    /// [`CARRIED_LOOKBACK`] of them) whose Δt is within `band` of `h`, searching forward from `cursor`.
    /// The next coupling pass differs from the recorded one by its laws only, so the recorded matrix of
    /// the same time and Δt is nearer to this pass's than one of this pass from longer ago.
    pub(super) fn carried_factor(
        &self,
        cursor: &mut usize,
        t: f64,
        h: f64,
        band: f64,
    ) -> Option<&CarriedFactor> {
        let f = &self.factors;
        while *cursor < f.len() && f[*cursor].t_i <= t {
            *cursor += 1;
        }
        if self.factors_cut && *cursor == f.len() {
            return None;
        }
        f[cursor.saturating_sub(CARRIED_LOOKBACK)..*cursor]
            .iter()
            .rev()
            .find(|e| e.lu.is_some() && dt_distance(h, e.dt) <= band)
    }

    /// Frees the recorded factorizations that [`Self::carried_factor`] can no longer choose for a
    /// step at time `t` or later: those with at least [`CARRIED_LOOKBACK`] later ones used at or before
    /// `t`. A replay calls it with its (nondecreasing) step start times, so the record it replays
    /// shrinks as it advances instead of living until its end (a factorization another holder still
    /// shares, a system or this run's own recording, stays alive through that holder).
    pub(super) fn release_passed(&mut self, t: f64) {
        while self
            .factors
            .get(self.released + CARRIED_LOOKBACK)
            .is_some_and(|f| f.t_i <= t)
        {
            self.factors[self.released].lu = None;
            self.released += 1;
        }
    }

    /// Moves the steps and factorizations of `src` not yet taken (`taken`: steps, factorizations taken
    /// before) to the end of this record, leaving empty ones in their place (so that `src` keeps its
    /// length and its memory bound's count); returns whether `src` has stopped recording
    /// factorizations.
    pub(super) fn take_from(&mut self, src: &mut NewtonStarts, taken: &mut (usize, usize)) -> bool {
        self.steps
            .extend(src.steps[taken.0..].iter_mut().map(|s| StartStep {
                u: std::mem::take(&mut s.u),
                ..*s
            }));
        self.factors
            .extend(src.factors[taken.1..].iter_mut().map(|f| CarriedFactor {
                lu: f.lu.take(),
                ..*f
            }));
        *taken = (src.steps.len(), src.factors.len());
        src.factors_cut
    }

    /// The last step recorded.
    pub(super) fn last_step(&self) -> Option<&StartStep> {
        self.steps.last()
    }

    /// Records a step as recorded elsewhere.
    pub(super) fn push_step(&mut self, s: StartStep) {
        self.steps.push(s);
    }

    pub(super) fn push(&mut self, ctx: &Ctx, n_node: usize, u: &[f64]) {
        let mut v = u.to_vec();
        v[n_node..].iter_mut().for_each(|x| *x *= ctx.lam_scale);
        self.steps.push(StartStep {
            t_i: ctx.t_i,
            dt: ctx.dt,
            u: v,
        });
    }
    /// Overwrites `u` with the recorded start of the step (t_i, dt) if there is one, searching forward
    /// from `cursor` (steps are visited in time order); otherwise leaves `u` as it is.
    /// Returns whether a recorded start was applied.
    pub(super) fn apply(
        &self,
        cursor: &mut usize,
        ctx: &Ctx,
        n_node: usize,
        u: &mut [f64],
    ) -> bool {
        let tol = 1e-9 * ctx.dt.abs();
        while *cursor < self.steps.len() && self.steps[*cursor].t_i < ctx.t_i - tol {
            *cursor += 1;
        }
        let Some(s) = self.steps.get(*cursor) else {
            return false;
        };
        if (s.t_i - ctx.t_i).abs() > tol || (s.dt - ctx.dt).abs() > tol || s.u.len() != u.len() {
            return false;
        }
        u[..n_node].copy_from_slice(&s.u[..n_node]);
        for (ui, si) in u[n_node..].iter_mut().zip(&s.u[n_node..]) {
            *ui = si / ctx.lam_scale;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::{CarriedFactor, NewtonStarts, CARRIED_BYTES, LU_BYTES_PER_UNKNOWN};

    fn factor(t_i: f64, n: usize) -> CarriedFactor {
        CarriedFactor {
            t_i,
            dt: 1e-3,
            sigma: 1.0,
            n,
            lu: Some(crate::system::Lu::default()),
        }
    }

    /// The memory bound: a recording stops at the last factorization that fits, and a replay past it
    /// carries none rather than one from an earlier time.
    #[test]
    fn carried_factorizations_stop_at_the_memory_bound() {
        let n = 10_000;
        let fit = CARRIED_BYTES / (n * LU_BYTES_PER_UNKNOWN);
        assert!(
            fit >= 2,
            "the bound keeps a few factorizations of a 10^4-unknown model"
        );
        let mut starts = NewtonStarts::default();
        for k in 0..fit + 5 {
            starts.push_factor(factor(k as f64, n));
        }
        assert_eq!(starts.factors.len(), fit);
        let mut cursor = 0;
        let last_kept = (fit - 1) as f64;
        // inside the recorded range: the latest factorization before t
        let f = starts.carried_factor(&mut cursor, last_kept - 0.5, 1e-3, 0.25);
        assert_eq!(f.map(|f| f.t_i), Some(last_kept - 1.0));
        // past the last kept one: none
        assert!(starts
            .carried_factor(&mut cursor, last_kept + 3.5, 1e-3, 0.25)
            .is_none());
        // an uncut recording still carries its last one past its end
        let mut whole = NewtonStarts::default();
        whole.push_factor(factor(0.0, 366));
        let mut c = 0;
        assert!(whole.carried_factor(&mut c, 7.0, 1e-3, 0.25).is_some());
    }

    /// A replay that releases what it has passed chooses, at every step, the same recorded
    /// factorization (the same storage) as one that keeps the whole record, and the released ones are
    /// freed (no holder left but the caller's). The oracle is the unreleased record.
    #[test]
    fn released_factorizations_are_never_the_ones_chosen() {
        // two Δt levels alternating in runs, so the lookback window often skips its latest entries
        let dts = [1e-3, 1e-3, 2e-3, 1e-3, 2e-3, 2e-3, 2e-3, 1e-3, 4e-3, 1e-3];
        let mut kept = NewtonStarts::default();
        let mut owners = Vec::new();
        for (k, &dt) in dts.iter().enumerate() {
            let lu = crate::system::Lu::default();
            owners.push(lu.clone());
            kept.push_factor(CarriedFactor {
                t_i: k as f64,
                dt,
                sigma: 1.0,
                n: 366,
                lu: Some(lu),
            });
        }
        let mut released = kept.clone();
        let (mut c_kept, mut c_rel) = (0, 0);
        // step start times with repeats (a rejected attempt retries at the same time)
        let times = [
            0.0, 0.5, 0.5, 1.0, 2.5, 3.0, 3.0, 4.2, 6.0, 7.5, 8.0, 9.0, 11.0,
        ];
        for &t in &times {
            released.release_passed(t);
            for &h in &[1e-3, 2e-3, 4e-3] {
                let (mut a, mut b) = (c_kept, c_rel);
                let want = kept.carried_factor(&mut a, t, h, 0.25);
                let got = released.carried_factor(&mut b, t, h, 0.25);
                assert_eq!(want.map(|f| f.t_i), got.map(|f| f.t_i), "t = {t}, h = {h}");
                if let (Some(w), Some(g)) = (want, got) {
                    let (w, g) = (w.lu.as_ref().unwrap(), g.lu.as_ref().unwrap());
                    assert!(std::sync::Arc::ptr_eq(w, g));
                }
            }
            let mut a = c_kept;
            kept.carried_factor(&mut a, t, 1e-3, 0.25);
            c_kept = a;
            c_rel = a;
        }
        // at t = 11 every step is past: all but the last `CARRIED_LOOKBACK` are freed
        assert_eq!(released.released, dts.len() - super::CARRIED_LOOKBACK);
        for (k, o) in owners.iter().enumerate() {
            let holders = std::sync::Arc::strong_count(o);
            let expect = if k < released.released { 2 } else { 3 };
            assert_eq!(holders, expect, "factorization {k}");
        }
    }
}
