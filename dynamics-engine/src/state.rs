//! The state the element kernels read and the data of one configuration increment: a node's state
//! ([`Node`]), the problem kind ([`Scheme`], which fixes the layout of the unknowns), the increment
//! ([`Ctx`]) and the times at which the sectional laws are read over it ([`LawTimes`]).
//!
//! Everything above this module (elements, model, system, integrators) shares these types; nothing here
//! depends on them.
use serde::{Deserialize, Serialize};

use crate::math::{M3, M6, V3, V6};

/// The problem kind: a time scheme, or the static equilibrium. It fixes the unknowns per node and the
/// multiplier levels per joint row (`node_dofs`, `levels`). Spelled in scene files as `"eds"`, `"eps"`,
/// `"static"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Energy-decaying scheme (docs/theory/time-integration.md §6).
    Eds,
    /// Energy-preserving scheme (docs/theory/time-integration.md §5).
    Eps,
    /// Static equilibrium by load stepping.
    Static,
}

impl Scheme {
    /// Unknowns per node: `[Δx, r]` (static, EPS) or `[Δx^ij, r^ij, Δx^jf, r^jf]` (EDS).
    pub fn node_dofs(self) -> usize {
        match self {
            Scheme::Eds => 12,
            _ => 6,
        }
    }
    /// Multiplier levels per joint row: one, or μ (level j) and λ (level f) for the EDS.
    pub fn levels(self) -> usize {
        match self {
            Scheme::Eds => 2,
            _ => 1,
        }
    }
    /// The scene-file spelling: `"eds"`, `"eps"`, `"static"`.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Eds => "eds",
            Scheme::Eps => "eps",
            Scheme::Static => "static",
        }
    }
    /// The label for tables: `"EDS"`, `"EPS"`, `"static"`.
    pub fn label(self) -> &'static str {
        match self {
            Scheme::Eds => "EDS",
            Scheme::Eps => "EPS",
            Scheme::Static => "static",
        }
    }
}

/// One node's state.
#[derive(Debug, Clone)]
pub(crate) struct Node {
    pub name: String,
    pub x: V3,
    pub q: M3,
    /// Material velocities `[v*; w*]`.
    pub nu: V6,
    /// Mean spatial acceleration `[a; α]` of the last step (predictor only).
    pub acc: V6,
    pub mass: M6,
}

/// Data of one increment `t_i → t_f`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ctx {
    pub scheme: Scheme,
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

impl Ctx {
    /// The same increment with another multiplier scale σ. Any σ > 0 gives the same solution (it
    /// scales the constraint rows and the multiplier unknowns); keeping the σ of a reused
    /// factorization makes the multiplier columns and constraint rows of that matrix exact for the
    /// new Δt, so a chord iteration with it only sees the Δt change of the mass/stiffness blocks.
    pub(crate) fn with_sigma(mut self, sigma: f64) -> Self {
        if self.scheme != Scheme::Static && sigma > 0.0 {
            self.sigma = sigma;
            self.lam_scale = sigma / self.dt;
        }
        self
    }

    /// The times at which the sectional laws are read while the residual of this increment is
    /// evaluated (see [`LawTimes`]).
    pub(crate) fn law_times(&self) -> LawTimes {
        if self.scheme == Scheme::Static {
            LawTimes::at(self.t_f)
        } else {
            LawTimes {
                jump: self.t_i,
                main: 0.5 * (self.t_i + self.t_f),
            }
        }
    }
}

/// The evaluation times of time-dependent sectional laws over one increment (coupling mode `outer`: a
/// law frozen per point and time). In dynamics every stress of a step `t_i → t_f` reads the mid-step
/// time `main = (t_i + t_f)/2` (the EPS stress and the EDS j→f stress are AVF averages over the step: a
/// law interpolated linearly in time pairs with them to second order), except the EDS i→j "end" stress,
/// whose state j lies at `t_i` (docs/theory/time-integration.md §6.2): it reads `jump = t_i`. In statics, and when
/// the converged state is recorded, both are `t_f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LawTimes {
    /// The time of the EDS i→j "end" stress.
    pub jump: f64,
    /// The time of every other stress.
    pub main: f64,
}

impl LawTimes {
    /// One time for every stress.
    pub(crate) fn at(t: f64) -> Self {
        LawTimes { jump: t, main: t }
    }
}
