//! The outer shape of a blade station: airfoil blending, scaling to the chord and the closed contour
//! parametrised by arc length (`docs/blade.md` §2).
use super::windio::{Airfoil, Curve};
use super::BladeError;

/// Points per airfoil surface after resampling (cosine spacing in x, dense at both ends).
const SURFACE_POINTS: usize = 121;

/// Linear interpolation of a windIO distribution at `eta`, constant beyond its ends. `path` names it in
/// errors (grid and values of different lengths, empty, or a grid that does not increase).
pub fn interp(curve: &Curve, eta: f64, path: &str) -> Result<f64, BladeError> {
    interp_xy(&curve.grid, &curve.values, eta, path)
}

pub fn interp_xy(grid: &[f64], values: &[f64], eta: f64, path: &str) -> Result<f64, BladeError> {
    if grid.is_empty() || grid.len() != values.len() {
        return Err(BladeError::data(
            path,
            format!(
                "grid and values need the same non-zero length, got {} and {}",
                grid.len(),
                values.len()
            ),
        ));
    }
    if let Some(k) = grid
        .windows(2)
        .position(|w| w[1] < w[0] || !w[0].is_finite())
    {
        return Err(BladeError::data(
            format!("{path}.grid[{}]", k + 1),
            "the grid must not decrease",
        ));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(BladeError::data(
            format!("{path}.values[{k}]"),
            "must be a finite number",
        ));
    }
    if eta <= grid[0] {
        return Ok(values[0]);
    }
    let n = grid.len();
    if eta >= grid[n - 1] {
        return Ok(values[n - 1]);
    }
    let k = grid.partition_point(|&g| g <= eta) - 1;
    let (g0, g1) = (grid[k], grid[k + 1]);
    if g1 == g0 {
        return Ok(values[k + 1]);
    }
    let w = (eta - g0) / (g1 - g0);
    Ok((1.0 - w) * values[k] + w * values[k + 1])
}

/// An airfoil resampled on fixed chordwise stations: `upper[i]`, `lower[i]` are y/c at `x[i]`.
#[derive(Debug, Clone)]
pub struct Resampled {
    pub upper: Vec<f64>,
    pub lower: Vec<f64>,
}

/// The fixed chordwise stations (x/c from the trailing edge 1 to the leading edge 0).
fn stations() -> Vec<f64> {
    (0..SURFACE_POINTS)
        .map(|i| {
            let t = i as f64 / (SURFACE_POINTS - 1) as f64;
            0.5 * (1.0 + (std::f64::consts::PI * t).cos())
        })
        .collect()
}

/// Resample an airfoil given from the trailing edge over the suction (upper) side to the leading edge
/// (smallest x) and back over the pressure side.
pub fn resample(af: &Airfoil, path: &str) -> Result<Resampled, BladeError> {
    let (x, y) = (&af.coordinates.x, &af.coordinates.y);
    if x.len() != y.len() || x.len() < 5 {
        return Err(BladeError::data(
            format!("{path}.coordinates"),
            format!(
                "x and y need the same length, at least 5 points, got {} and {}",
                x.len(),
                y.len()
            ),
        ));
    }
    if let Some(k) = x.iter().chain(y).position(|v| !v.is_finite()) {
        return Err(BladeError::data(
            format!("{path}.coordinates"),
            format!("value {k} is not a finite number"),
        ));
    }
    let le = (0..x.len())
        .min_by(|&a, &b| x[a].total_cmp(&x[b]))
        .unwrap_or(0);
    if le == 0 || le == x.len() - 1 {
        return Err(BladeError::data(
            format!("{path}.coordinates.x"),
            "the leading edge (smallest x) must lie between the two trailing-edge points",
        ));
    }
    // Upper side as x increasing from the LE; lower side likewise.
    let mut up: Vec<(f64, f64)> = (0..=le).rev().map(|i| (x[i], y[i])).collect();
    let mut lo: Vec<(f64, f64)> = (le..x.len()).map(|i| (x[i], y[i])).collect();
    let (x_le, x_te) = (x[le], x[0].max(x[x.len() - 1]));
    if x_te - x_le <= 0.0 {
        return Err(BladeError::data(
            format!("{path}.coordinates.x"),
            "the airfoil has no chord",
        ));
    }
    // Normalise to the unit chord from the LE point (the files are normalised already; this removes
    // round-off and makes the blending independent of small offsets).
    for p in up.iter_mut().chain(lo.iter_mut()) {
        p.0 = (p.0 - x_le) / (x_te - x_le);
        p.1 /= x_te - x_le;
    }
    let sample = |side: &[(f64, f64)], xs: f64| -> f64 {
        // piecewise linear in x along the side; a side that is not monotonic in x is read by its
        // first crossing, which is what a resampling at fixed x can do
        for w in side.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (lo_x, hi_x) = (a.0.min(b.0), a.0.max(b.0));
            if xs >= lo_x && xs <= hi_x {
                if hi_x == lo_x {
                    return 0.5 * (a.1 + b.1);
                }
                let t = (xs - a.0) / (b.0 - a.0);
                return a.1 + t * (b.1 - a.1);
            }
        }
        side.last().map(|p| p.1).unwrap_or(0.0)
    };
    let xs = stations();
    Ok(Resampled {
        upper: xs.iter().map(|&s| sample(&up, s)).collect(),
        lower: xs.iter().map(|&s| sample(&lo, s)).collect(),
    })
}

/// The closed outer contour of one station in the section frame (m): x2 along the chord towards the
/// leading edge from the pitch axis, x3 towards the suction side. Points run from the suction-side
/// trailing edge over the leading edge to the pressure-side trailing edge; a blunt trailing edge is
/// closed by a straight segment from the last point back to the first.
#[derive(Debug, Clone)]
pub struct Contour {
    pub pts: Vec<[f64; 2]>,
    /// Arc length at each point (m).
    pub cum: Vec<f64>,
    /// Arc length of the airfoil part (nd_arc 0 → 1).
    pub l_af: f64,
    /// Length of the closing trailing-edge segment (0 for a sharp trailing edge).
    pub l_gap: f64,
    /// Arc length of the leading edge (smallest x/c).
    pub c_le: f64,
    /// Depth direction at each point: the inward bisector of the two adjacent segments, lengthened
    /// by 1/cos of the half turning angle (a mitre, so a laminate of depth d stays d thick at a
    /// corner), the lengthening capped at 1/0.3.
    vn: Vec<[f64; 2]>,
}

impl Contour {
    /// Blend two resampled airfoils (`w` of the second), scale by `chord`, place the pitch axis
    /// (`pitch_axis` chord fraction from the LE) at the origin.
    pub fn new(a: &Resampled, b: &Resampled, w: f64, chord: f64, pitch_axis: f64) -> Self {
        let xs = stations();
        let n = xs.len();
        let mut pts = Vec::with_capacity(2 * n - 1);
        let map = |x: f64, y: f64| [(pitch_axis - x) * chord, y * chord];
        for (i, &x) in xs.iter().enumerate() {
            let y = (1.0 - w) * a.upper[i] + w * b.upper[i];
            pts.push(map(x, y));
        }
        for i in (0..n - 1).rev() {
            let y = (1.0 - w) * a.lower[i] + w * b.lower[i];
            pts.push(map(xs[i], y));
        }
        // the leading edge is sampled by both sides at x = 0: keep one point
        let c_le_index = n - 1;
        let mut cum = vec![0.0];
        for k in 1..pts.len() {
            cum.push(cum[k - 1] + dist(pts[k - 1], pts[k]));
        }
        let l_af = cum[cum.len() - 1];
        let l_gap = dist(pts[0], pts[pts.len() - 1]);
        let l_gap = if l_gap <= 1e-9 * l_af { 0.0 } else { l_gap };
        let m = pts.len();
        let inward = |a: [f64; 2], b: [f64; 2]| {
            let t = [b[0] - a[0], b[1] - a[1]];
            let n = (t[0] * t[0] + t[1] * t[1]).sqrt();
            [t[1] / n, -t[0] / n]
        };
        // neighbours along the closed polygon, skipping a zero-length closing segment
        let prev = |k: usize| {
            if k == 0 {
                if l_gap == 0.0 {
                    m - 2
                } else {
                    m - 1
                }
            } else {
                k - 1
            }
        };
        let next = |k: usize| {
            if k == m - 1 {
                if l_gap == 0.0 {
                    1
                } else {
                    0
                }
            } else {
                k + 1
            }
        };
        let vn = (0..m)
            .map(|k| {
                let na = inward(pts[prev(k)], pts[k]);
                let nb = inward(pts[k], pts[next(k)]);
                let s = [na[0] + nb[0], na[1] + nb[1]];
                let sn = (s[0] * s[0] + s[1] * s[1]).sqrt();
                let bis = if sn > 1e-12 {
                    [s[0] / sn, s[1] / sn]
                } else {
                    [-na[1], na[0]]
                };
                let cos_half = (bis[0] * na[0] + bis[1] * na[1]).max(0.3);
                [bis[0] / cos_half, bis[1] / cos_half]
            })
            .collect();
        Contour {
            c_le: cum[c_le_index],
            pts,
            cum,
            l_af,
            l_gap,
            vn,
        }
    }

    /// The depth direction at arc length `c`: the points' mitred bisectors interpolated linearly
    /// along each segment, so it varies continuously along the contour.
    pub fn depth_dir(&self, c: f64) -> [f64; 2] {
        let l = self.length();
        let c = c.rem_euclid(l);
        let m = self.pts.len();
        if c >= self.l_af {
            if self.l_gap == 0.0 {
                return self.vn[0];
            }
            let t = (c - self.l_af) / self.l_gap;
            return lerp(self.vn[m - 1], self.vn[0], t);
        }
        let k = self.cum.partition_point(|&s| s <= c).clamp(1, m - 1);
        let (s0, s1) = (self.cum[k - 1], self.cum[k]);
        let t = if s1 > s0 { (c - s0) / (s1 - s0) } else { 0.0 };
        lerp(self.vn[k - 1], self.vn[k], t)
    }

    /// Spread the turn of the depth directions where a tight turn of the outer surface (a radius
    /// smaller than the laminate's depth, as at a rounded trailing edge) would make the depth lines
    /// of one polygon segment's two ends cross inside the laminate.
    ///
    /// `depth(c)` is the deepest the laminate can reach at arc length `c`. A segment is sound when the
    /// map from (position along it, depth) to the plane keeps at depth `depth` at least a quarter of
    /// its Jacobian at the surface, at both ends; this depends on the polygon only, not on where the
    /// columns fall, so every column spacing sees the same directions. Where a segment is not sound
    /// its end directions are averaged with their neighbours (each keeping its component along its
    /// own bisector, so the laminate keeps its thickness normal to the surface) until all are; the
    /// two trailing-edge points and the vertices outside `zone(c)` keep their mitres (an interval
    /// stops widening there).
    pub fn relax_depth_dirs(&mut self, depth: &dyn Fn(f64) -> f64, zone: &dyn Fn(f64) -> bool) {
        let m = self.pts.len();
        let stop: Vec<bool> = (0..m)
            .map(|k| k == 0 || k == m - 1 || !zone(self.cum[k]))
            .collect();
        let seg_depth: Vec<f64> = (0..m - 1)
            .map(|k| depth(self.cum[k]).max(depth(self.cum[k + 1])))
            .collect();
        let orig = self.vn.clone();
        // the Jacobian of p + d v along the segment, up to the segment's length, at direction v
        let jac = |dp: [f64; 2], dv: [f64; 2], d: f64, v: [f64; 2]| {
            let a = [dp[0] + d * dv[0], dp[1] + d * dv[1]];
            -(a[0] * v[1] - a[1] * v[0])
        };
        let angle = |v: [f64; 2]| v[1].atan2(v[0]);
        // Intervals of vertices [a, b] whose interior takes directions turning at a constant rate in
        // arc length from a's to b's; an interval with an unsound segment widens by one vertex each
        // side (not past a vertex that keeps its mitre) until it is sound.
        let mut spans: Vec<(usize, usize)> = Vec::new();
        for _ in 0..m {
            let mut grew = false;
            let mut new_spans: Vec<(usize, usize)> = Vec::new();
            for (k, &d) in seg_depth.iter().enumerate() {
                let (a, b) = (self.vn[k], self.vn[k + 1]);
                let dp = [
                    self.pts[k + 1][0] - self.pts[k][0],
                    self.pts[k + 1][1] - self.pts[k][1],
                ];
                let dv = [b[0] - a[0], b[1] - a[1]];
                let sound = |v: [f64; 2]| jac(dp, dv, d, v) >= 0.25 * jac(dp, dv, 0.0, v);
                if !(sound(a) && sound(b)) {
                    let inside = spans.iter().find(|s| s.0 <= k && k < s.1).copied();
                    let (lo, hi) = inside.unwrap_or((k, k + 1));
                    let lo = if stop[lo] { lo } else { lo - 1 };
                    let hi = if stop[hi] { hi } else { hi + 1 };
                    if inside != Some((lo, hi)) {
                        grew = true;
                    }
                    new_spans.push((lo, hi));
                }
            }
            if !grew {
                break;
            }
            spans.extend(new_spans);
            // merge overlapping intervals
            spans.sort();
            let mut merged: Vec<(usize, usize)> = Vec::new();
            for s in spans {
                match merged.last_mut() {
                    Some(last) if s.0 <= last.1 => last.1 = last.1.max(s.1),
                    _ => merged.push(s),
                }
            }
            spans = merged;
            self.vn.clone_from(&orig);
            for &(a, b) in &spans {
                // the turn summed over the interval's segments (it may pass half a turn round a
                // leading edge)
                let wrap = |x: f64| {
                    let tau = 2.0 * std::f64::consts::PI;
                    x - tau * (x / tau).round()
                };
                let ta = angle(orig[a]);
                let turn: f64 = (a..b)
                    .map(|k| wrap(angle(orig[k + 1]) - angle(orig[k])))
                    .sum();
                let (ca, cb) = (self.cum[a], self.cum[b]);
                for (k, &o) in orig.iter().enumerate().take(b).skip(a + 1) {
                    let th = ta + turn * (self.cum[k] - ca) / (cb - ca);
                    let u = [th.cos(), th.sin()];
                    let on = (o[0] * o[0] + o[1] * o[1]).sqrt();
                    let along = (u[0] * o[0] + u[1] * o[1]) / on;
                    let scale = on / along.max(0.3);
                    self.vn[k] = [u[0] * scale, u[1] * scale];
                }
            }
        }
    }

    /// Whole length of the closed contour.
    pub fn length(&self) -> f64 {
        self.l_af + self.l_gap
    }

    /// The point at arc length `c` (taken modulo the length).
    pub fn point(&self, c: f64) -> [f64; 2] {
        let l = self.length();
        let c = c.rem_euclid(l);
        if c >= self.l_af {
            let first = self.pts[0];
            let last = self.pts[self.pts.len() - 1];
            if self.l_gap == 0.0 {
                return first;
            }
            let t = (c - self.l_af) / self.l_gap;
            return lerp(last, first, t);
        }
        let k = self
            .cum
            .partition_point(|&s| s <= c)
            .clamp(1, self.cum.len() - 1);
        let (s0, s1) = (self.cum[k - 1], self.cum[k]);
        let t = if s1 > s0 { (c - s0) / (s1 - s0) } else { 0.0 };
        lerp(self.pts[k - 1], self.pts[k], t)
    }

    /// The segments of the closed polygon.
    pub fn segments(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2], f64)> + '_ {
        let n = self.pts.len();
        (0..n).map(move |k| {
            let a = self.pts[k];
            let b = self.pts[(k + 1) % n];
            (a, b, self.cum.get(k).copied().unwrap_or(self.l_af))
        })
    }

    /// Distance from `p` to the polygon.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.segments()
            .map(|(a, b, _)| point_segment_distance(p, a, b))
            .fold(f64::INFINITY, f64::min)
    }

    /// Distance along the ray `p + λ d` (|d| = 1, λ > `skip`) to the polygon, infinity if none.
    pub fn ray(&self, p: [f64; 2], d: [f64; 2], skip: f64) -> f64 {
        let mut best = f64::INFINITY;
        for (a, b, _) in self.segments() {
            if let Some((lam, _)) = line_segment(p, d, a, b) {
                if lam > skip && lam < best {
                    best = lam;
                }
            }
        }
        best
    }

    /// Arc length of the intersection of the line `p + λ d` with the airfoil part of the contour
    /// that lies nearest (in arc length) to `near`.
    pub fn intersect_near(&self, p: [f64; 2], d: [f64; 2], near: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        for k in 0..self.pts.len() - 1 {
            let (a, b) = (self.pts[k], self.pts[k + 1]);
            if let Some((_, t)) = line_segment(p, d, a, b) {
                let c = self.cum[k] + t * (self.cum[k + 1] - self.cum[k]);
                if best.is_none_or(|bc| (c - near).abs() < (bc - near).abs()) {
                    best = Some(c);
                }
            }
        }
        best
    }
}

pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

pub fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, lerp(a, b, t))
}

/// Intersection of the line `p + λ d` with the segment `a + t (b − a)`, `t ∈ [0, 1]`: `(λ, t)`.
fn line_segment(p: [f64; 2], d: [f64; 2], a: [f64; 2], b: [f64; 2]) -> Option<(f64, f64)> {
    let e = [b[0] - a[0], b[1] - a[1]];
    let den = d[0] * (-e[1]) - d[1] * (-e[0]);
    if den.abs() < 1e-300 {
        return None;
    }
    let r = [a[0] - p[0], a[1] - p[1]];
    let lam = (r[0] * (-e[1]) - r[1] * (-e[0])) / den;
    let t = (d[0] * r[1] - d[1] * r[0]) / den;
    (0.0..=1.0).contains(&t).then_some((lam, t))
}
