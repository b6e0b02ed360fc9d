//! Scalar functions of time: the prescribed angle `phi(t)` of a driven joint and the factor multiplying a
//! nodal load (docs/scene-format.md, "Time functions"). One enum for both uses; each kind gives its value and
//! its first and second time derivatives in closed form ([`TimeFunction::eval`]).
//!
//! Conventions shared by every kind:
//! - `t` is the scene's time in s; values are in the unit of the field that holds the function (rad for a
//!   drive, a dimensionless factor for a load);
//! - at a kink (the end of a ramp, a table's knot of a linear table, a segment boundary) the derivatives are
//!   those of the piece that starts there (right-continuous);
//! - a kind that ends (ramps, tables, pulses) holds its last value afterwards, with zero derivatives.
use serde::Serialize;
use std::f64::consts::PI;

/// How a [`TimeFunction::Table`] interpolates between its knots.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Piecewise cubic Hermite: the value and the slope match at every knot (slopes given, or the
    /// three-point estimate of [`TimeFunction::Table`]); value and rate are continuous.
    #[default]
    CubicHermite,
    /// Straight lines between knots; the rate jumps at the knots and the second derivative is 0.
    Linear,
}

/// One piece of a [`TimeFunction::Piecewise`]: `function` runs on its own clock `t − start` from `start` on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    /// Time at which this segment takes over (s).
    pub start: f64,
    pub function: TimeFunction,
}

/// A scalar function of time with analytic first and second derivatives.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TimeFunction {
    /// `value` for all t (default 1: an unscaled load).
    Constant {
        #[serde(skip_serializing_if = "is_one")]
        value: f64,
    },
    /// Linear rise from 0 at t = 0 to 1 at `t_rise`, then 1.
    Ramp { t_rise: f64 },
    /// Triangle pulse: 0 → 1 at `t_peak` → 0 at `t_end`, then 0.
    Triangle { t_peak: f64, t_end: f64 },
    /// `phi0 + rate·t`.
    ConstantRate { rate: f64, phi0: f64 },
    /// Smooth spin-up to `rate` over `ramp_time` (docs/benchmark-problems.md §2.4):
    /// `(rate/T)[t²/2 + (T/2π)²(cos(2πt/T) − 1)]` for `t < T`, `rate·(t − T/2)` after.
    SmoothRamp { rate: f64, ramp_time: f64 },
    /// Values at knots `times` (strictly increasing), interpolated; before the first knot the first value,
    /// after the last the last value (zero derivatives outside). With `cubic_hermite` the slopes are
    /// `derivatives` when given, else the three-point estimate
    /// `m_i = (h_i δ_{i−1} + h_{i−1} δ_i)/(h_{i−1} + h_i)` inside (exact for quadratics) and the end
    /// secants `δ_0`, `δ_{n−2}` at the ends (`h_i = t_{i+1} − t_i`, `δ_i` the secant of interval i).
    Table {
        times: Vec<f64>,
        values: Vec<f64>,
        #[serde(skip_serializing_if = "Option::is_none")]
        derivatives: Option<Vec<f64>>,
        interpolation: Interpolation,
    },
    /// `offset + amplitude·sin(2π·frequency·t + phase)`; frequency in Hz, phase in rad.
    Harmonic {
        amplitude: f64,
        frequency: f64,
        phase: f64,
        offset: f64,
    },
    /// From `initial` at t ≤ 0 to `target` at `duration` along half a cosine,
    /// `initial + (target − initial)(1 − cos(πt/duration))/2`, then held at `target`. Rate zero at both ends.
    CosineRamp {
        target: f64,
        duration: f64,
        initial: f64,
    },
    /// Segment k rules from its `start` to the next segment's start, evaluated at `t − start`; before the
    /// first start the first segment rules. Nothing is added to make the pieces meet.
    Piecewise { segments: Vec<Segment> },
    /// `function(t − delay)` from `delay` on; before it, `function(0)` with zero derivatives.
    Delay {
        delay: f64,
        function: Box<TimeFunction>,
    },
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

impl Default for TimeFunction {
    /// The unscaled load: `constant` 1.
    fn default() -> Self {
        TimeFunction::Constant { value: 1.0 }
    }
}

impl TimeFunction {
    /// The value at `t`.
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            // these kinds keep the exact expressions their scenes have always been run with (outputs stay the same bit
            // for bit); `eval` agrees with them to rounding
            TimeFunction::Ramp { t_rise } => (t / t_rise).clamp(0.0, 1.0),
            TimeFunction::Triangle { t_peak, t_end } => {
                if t <= 0.0 || t >= t_end {
                    0.0
                } else if t <= t_peak {
                    t / t_peak
                } else {
                    (t_end - t) / (t_end - t_peak)
                }
            }
            TimeFunction::ConstantRate { rate, phi0 } => phi0 + rate * t,
            TimeFunction::SmoothRamp { rate, ramp_time } => {
                let tt = ramp_time;
                if t < tt {
                    let c = tt / (2.0 * PI);
                    rate / tt * (0.5 * t * t + c * c * ((2.0 * PI * t / tt).cos() - 1.0))
                } else {
                    rate * (t - 0.5 * tt)
                }
            }
            _ => self.eval(t)[0],
        }
    }

    /// The first derivative at `t` (unit of the value per s).
    pub fn rate(&self, t: f64) -> f64 {
        self.eval(t)[1]
    }

    /// The second derivative at `t` (unit of the value per s²).
    pub fn acceleration(&self, t: f64) -> f64 {
        self.eval(t)[2]
    }

    /// `[f(t), f'(t), f''(t)]`.
    pub fn eval(&self, t: f64) -> [f64; 3] {
        match self {
            TimeFunction::Constant { value } => [*value, 0.0, 0.0],
            &TimeFunction::Ramp { t_rise } => {
                if t < 0.0 {
                    [0.0, 0.0, 0.0]
                } else if t < t_rise {
                    [t / t_rise, 1.0 / t_rise, 0.0]
                } else {
                    [1.0, 0.0, 0.0]
                }
            }
            &TimeFunction::Triangle { t_peak, t_end } => {
                if t < 0.0 || t >= t_end {
                    [0.0, 0.0, 0.0]
                } else if t < t_peak {
                    [t / t_peak, 1.0 / t_peak, 0.0]
                } else {
                    let s = t_end - t_peak;
                    [(t_end - t) / s, -1.0 / s, 0.0]
                }
            }
            &TimeFunction::ConstantRate { rate, phi0 } => [phi0 + rate * t, rate, 0.0],
            &TimeFunction::SmoothRamp { rate, ramp_time } => {
                let tt = ramp_time;
                if t < tt {
                    let w = 2.0 * PI / tt;
                    let c = 1.0 / w;
                    [
                        rate / tt * (0.5 * t * t + c * c * ((w * t).cos() - 1.0)),
                        rate / tt * (t - c * (w * t).sin()),
                        rate / tt * (1.0 - (w * t).cos()),
                    ]
                } else {
                    [rate * (t - 0.5 * tt), rate, 0.0]
                }
            }
            TimeFunction::Table {
                times,
                values,
                derivatives,
                interpolation,
            } => table(times, values, derivatives.as_deref(), *interpolation, t),
            &TimeFunction::Harmonic {
                amplitude,
                frequency,
                phase,
                offset,
            } => {
                let w = 2.0 * PI * frequency;
                let (s, c) = (w * t + phase).sin_cos();
                [
                    offset + amplitude * s,
                    amplitude * w * c,
                    -amplitude * w * w * s,
                ]
            }
            &TimeFunction::CosineRamp {
                target,
                duration,
                initial,
            } => {
                if t < 0.0 {
                    [initial, 0.0, 0.0]
                } else if t < duration {
                    let a = target - initial;
                    let k = PI / duration;
                    let (s, c) = (k * t).sin_cos();
                    [
                        initial + 0.5 * a * (1.0 - c),
                        0.5 * a * k * s,
                        0.5 * a * k * k * c,
                    ]
                } else {
                    [target, 0.0, 0.0]
                }
            }
            TimeFunction::Piecewise { segments } => {
                let k = segments
                    .iter()
                    .rposition(|s| s.start <= t)
                    .unwrap_or_default();
                match segments.get(k) {
                    Some(s) => s.function.eval(t - s.start),
                    None => [0.0, 0.0, 0.0],
                }
            }
            TimeFunction::Delay { delay, function } => {
                if t < *delay {
                    [function.eval(0.0)[0], 0.0, 0.0]
                } else {
                    function.eval(t - delay)
                }
            }
        }
    }
}

/// Value and derivatives of a table at `t` (knots strictly increasing, at least two).
fn table(
    times: &[f64],
    values: &[f64],
    slopes: Option<&[f64]>,
    how: Interpolation,
    t: f64,
) -> [f64; 3] {
    let n = times.len().min(values.len());
    if n == 0 {
        return [0.0, 0.0, 0.0];
    }
    if n == 1 || t < times[0] {
        return [values[0], 0.0, 0.0];
    }
    if t >= times[n - 1] {
        return [values[n - 1], 0.0, 0.0];
    }
    // the interval [t_i, t_{i+1}) holding t
    let i = times[..n].partition_point(|&x| x <= t) - 1;
    let h = times[i + 1] - times[i];
    let secant = |k: usize| (values[k + 1] - values[k]) / (times[k + 1] - times[k]);
    if how == Interpolation::Linear {
        let d = secant(i);
        return [values[i] + d * (t - times[i]), d, 0.0];
    }
    let slope = |k: usize| -> f64 {
        if let Some(m) = slopes {
            return m[k];
        }
        if k == 0 {
            secant(0)
        } else if k == n - 1 {
            secant(n - 2)
        } else {
            let (h0, h1) = (times[k] - times[k - 1], times[k + 1] - times[k]);
            (h1 * secant(k - 1) + h0 * secant(k)) / (h0 + h1)
        }
    };
    let (m0, m1) = (slope(i) * h, slope(i + 1) * h);
    let (y0, y1) = (values[i], values[i + 1]);
    let s = (t - times[i]) / h;
    let (s2, s3) = (s * s, s * s * s);
    // Hermite basis on s ∈ [0, 1] and its s-derivatives
    let f = (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (s3 - 2.0 * s2 + s) * m0
        + (-2.0 * s3 + 3.0 * s2) * y1
        + (s3 - s2) * m1;
    let df = (6.0 * s2 - 6.0 * s) * y0
        + (3.0 * s2 - 4.0 * s + 1.0) * m0
        + (-6.0 * s2 + 6.0 * s) * y1
        + (3.0 * s2 - 2.0 * s) * m1;
    let ddf = (12.0 * s - 6.0) * y0
        + (6.0 * s - 4.0) * m0
        + (-12.0 * s + 6.0) * y1
        + (6.0 * s - 2.0) * m1;
    [f, df / h, ddf / (h * h)]
}
