//! The strain history of a coupling pass ([`History`]: Gauss-point strains at every accepted time) and the
//! pass-to-pass change that decides convergence ([`relative_change`]).
use crate::model::{M6, V6};
use crate::output::surfaces::StrainHistory;
use serde::Serialize;
use vamflex_law::TrapezeLaw;

/// Largest number of time samples per Gauss point whose secant is queried per pass; the frozen law
/// interpolates between them. The strain histories of the seed's four-bar are smooth on this scale.
pub const MAX_TIME_SAMPLES: usize = 2000;
/// Strain history of one coupling pass, at every accepted time (and the start), as the coupling reads it.
///
/// Orderings: `t[k]` ascending (s); `s[body][point]` the reference arclength (m) of each Gauss point, in the
/// order of `Model::beam_sections` (element by element, Gauss points along each element);
/// `e[body][k][point]` the strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` in section axes at `t[k]`. Bodies are the
/// scene's, in order.
#[derive(Debug, Clone, Default)]
pub struct History {
    pub t: Vec<f64>,
    pub s: Vec<Vec<f64>>,
    pub e: Vec<Vec<Vec<V6>>>,
}

impl History {
    /// The history of a pass from the Gauss-point strains it recorded (empty when it recorded no time:
    /// a static pass).
    pub fn of(strains: &StrainHistory) -> History {
        if strains.t.is_empty() {
            return History::default();
        }
        History {
            t: strains.t.clone(),
            s: strains.bodies.iter().map(|b| b.stations.clone()).collect(),
            e: strains
                .bodies
                .iter()
                .map(|b| {
                    b.e.iter()
                        .map(|row| row.iter().map(|e| V6::from_column_slice(e)).collect())
                        .collect()
                })
                .collect(),
        }
    }

    /// Strains of body `b` at time `t` (linear interpolation, clamped to the recorded interval).
    pub fn at(&self, b: usize, t: f64) -> Vec<V6> {
        let ts = &self.t;
        let k = ts.partition_point(|&x| x < t);
        if k == 0 {
            return self.e[b][0].clone();
        }
        if k >= ts.len() {
            return self.e[b][ts.len() - 1].clone();
        }
        Self::blend(&self.e[b][k - 1], &self.e[b][k], ts[k - 1], ts[k], t)
    }

    /// The strains at time `t` between the rows `a` at `t0` and `c` at `t1 ≥ t0` (the linear
    /// interpolation of [`Self::at`]; `c` itself, bit for bit as `a · 0 + c · 1`, at `t = t1`).
    pub fn blend(a: &[V6], c: &[V6], t0: f64, t1: f64, t: f64) -> Vec<V6> {
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        a.iter()
            .zip(c)
            .map(|(a, c)| a * (1.0 - w) + c * w)
            .collect()
    }

    /// The secant `S_NL(e)` of body `b` at every recorded time and Gauss point (`[time][point]`), from the
    /// closed-form law (the seed's Figs. 9–12 plot its (1,4), (1,5), (1,6) entries over time and span).
    pub fn secants(&self, b: usize, law: &TrapezeLaw) -> Vec<Vec<M6>> {
        self.e[b]
            .iter()
            .map(|row| row.iter().map(|e| law.secant(e)).collect())
            .collect()
    }

    /// Sample times for the secant queries: the recorded times, thinned to at most `MAX_TIME_SAMPLES`.
    pub(super) fn sample_times(&self) -> Vec<f64> {
        let n = self.t.len();
        if n <= MAX_TIME_SAMPLES {
            return self.t.clone();
        }
        (0..MAX_TIME_SAMPLES)
            .map(|i| self.t[i * (n - 1) / (MAX_TIME_SAMPLES - 1)])
            .collect()
    }
}

/// Relative change of the 1-D strains between two passes (`super`, convergence measure): per body and group `G` (force
/// strains `(γ11, 2γ12, 2γ13)`, curvatures `(κ1, κ2, κ3)`),
/// `max_{c∈G, g, t} |e_new − e_old|_c / max_{c∈G, g, t} |e_old|_c`, the old pass interpolated to the new
/// pass's times (on a replayed grid the times coincide and nothing is interpolated).
#[derive(Debug, Clone, Serialize)]
pub struct StrainChange {
    /// The largest entry of `per_body`.
    pub worst: f64,
    /// Per body: `[force strains, curvatures]`.
    pub per_body: Vec<[f64; 2]>,
}

/// The [`StrainChange`] from `old` to `new`.
pub fn relative_change(old: &History, new: &History) -> StrainChange {
    let same_grid = old.t == new.t;
    let mut per_body = Vec::with_capacity(new.e.len());
    for b in 0..new.e.len() {
        let mut diff = [0.0f64; 2];
        let mut scale = [0.0f64; 2];
        for (j, &t) in new.t.iter().enumerate() {
            let interpolated;
            let prev = if same_grid {
                &old.e[b][j]
            } else {
                interpolated = old.at(b, t);
                &interpolated
            };
            for (p, e) in prev.iter().zip(&new.e[b][j]) {
                for c in 0..6 {
                    diff[c / 3] = diff[c / 3].max((e[c] - p[c]).abs());
                    scale[c / 3] = scale[c / 3].max(p[c].abs());
                }
            }
        }
        per_body.push(std::array::from_fn(|g| {
            if scale[g] > 0.0 {
                diff[g] / scale[g]
            } else {
                0.0
            }
        }));
    }
    let worst = per_body.iter().flatten().copied().fold(0.0, f64::max);
    StrainChange { worst, per_body }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(scale: &[f64], factor: f64) -> History {
        // body b: e_c(t) = scale[b]·(c + 1)·sin(t)·factor at 3 points; 50 times on [0, 1]
        let t: Vec<f64> = (0..50).map(|k| k as f64 / 49.0).collect();
        History {
            s: scale.iter().map(|_| vec![0.0, 0.5, 1.0]).collect(),
            e: scale
                .iter()
                .map(|&a| {
                    t.iter()
                        .map(|&x| {
                            vec![V6::from_fn(|c, _| a * (c as f64 + 1.0) * x.sin() * factor); 3]
                        })
                        .collect()
                })
                .collect(),
            t,
        }
    }

    #[test]
    fn strain_change_is_relative_per_body_and_group() {
        // a uniform scaling by (1 + δ) changes every body and group by exactly δ relative to its own peak,
        // whatever the bodies' magnitudes (closed form: |(1+δ)e − e| / |e| = δ)
        let old = history(&[1.0, 10.0], 1.0);
        let new = history(&[1.0, 10.0], 1.0 + 1e-3);
        let c = relative_change(&old, &new);
        for b in &c.per_body {
            for g in b {
                assert!((g - 1e-3).abs() < 1e-12, "{c:?}");
            }
        }
        // a change confined to the small body is measured against that body's scale, not the large one's
        let mut new = history(&[1.0, 10.0], 1.0);
        for row in &mut new.e[0] {
            for e in row {
                e[3] += 1e-3;
            }
        }
        let c = relative_change(&old, &new);
        // curvature group of body 0: peak |κ3| = 6·sin(1); change 1e-3
        let want = 1e-3 / (6.0 * 1f64.sin());
        assert!((c.per_body[0][1] - want).abs() < 1e-12 * want, "{c:?}");
        assert_eq!(c.per_body[1], [0.0, 0.0]);
        assert_eq!(c.worst, c.per_body[0][1]);
    }

    #[test]
    fn strain_change_interpolates_a_different_grid() {
        // the old pass on a coarser grid of the same linear-in-time field: linear interpolation is exact
        let mk = |n: usize| History {
            t: (0..n).map(|k| k as f64 / (n - 1) as f64).collect(),
            s: vec![vec![0.0]],
            e: vec![(0..n)
                .map(|k| vec![V6::repeat(1.0 + k as f64 / (n - 1) as f64)])
                .collect()],
        };
        let c = relative_change(&mk(5), &mk(17));
        assert!(c.worst < 1e-15, "{c:?}");
    }
}
