//! The colour bar beside a map figure (the recovery contours and the surfaces' heat maps): the value axis
//! `lo..hi` in bins, each filled with the map's colour, so both figures read their colours the same way.
use super::figures::{tick, FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Number of bins of a colour bar.
pub(crate) const BINS: usize = 100;

/// Draws the colour bar of the value range `lo..hi` into `bar` (value labels in a right-hand area of
/// `label_area` pixels): bin `i` spans `a..b` and is filled with `colour_of(i, a, b)`. Drawing failures
/// are reported through `e`.
pub(crate) fn draw(
    bar: &DrawingArea<BitMapBackend<'_>, Shift>,
    (lo, hi): (f64, f64),
    label_area: u32,
    colour_of: impl Fn(usize, f64, f64) -> RGBColor,
    e: &dyn Fn(&dyn std::fmt::Display) -> String,
) -> Result<(), String> {
    let mut cb = ChartBuilder::on(bar)
        .margin_top(50)
        .margin_bottom(57)
        .margin_left(15)
        .margin_right(15)
        .y_label_area_size(0)
        .right_y_label_area_size(label_area)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(|x| e(&x))?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .label_style((FAMILY, 12))
        .y_label_formatter(&|v| tick(*v, hi - lo))
        .draw()
        .map_err(|x| e(&x))?;
    cb.draw_series((0..BINS).map(|i| {
        let a = lo + (hi - lo) * i as f64 / BINS as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / BINS as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour_of(i, a, b).filled())
    }))
    .map_err(|x| e(&x))?;
    Ok(())
}

/// One 8-bit colour channel a fraction `w` of the way from `a` to `b` (the maps interpolate their anchors).
pub(crate) fn channel(a: f64, b: f64, w: f64) -> u8 {
    (a + (b - a) * w).round() as u8
}
