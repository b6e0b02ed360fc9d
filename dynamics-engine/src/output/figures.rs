//! PNG line plots of sensor groups (plotters, bitmap backend). Text is drawn with the DejaVu Sans
//! font vendored in `shared/assets/` (`shared::font`; Bitstream Vera licence, `DejaVuSans.LICENSE`),
//! so figures render on a machine without system fonts.
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

static FONT: &[u8] = shared::font::DEJAVU_SANS;
pub(crate) const FAMILY: &str = "vamflex-dejavu";

pub(crate) fn register_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the vendored DejaVu font could not be loaded".to_string())
    })
    .clone()
}

/// One curve: legend label, times and values (same length).
pub struct Series<'a> {
    pub label: String,
    pub t: &'a [f64],
    pub y: &'a [f64],
}

/// A figure: title, axis labels, curves.
pub struct Figure<'a> {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
}

pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Axis range of finite values, padded by 5 % (a flat curve gets a unit-relative band).
pub(crate) fn range(it: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in it.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1e-12)
    };
    (lo - pad, hi + pad)
}

/// Tick label: plain decimals when the axis span is between 1e-2 and 1e4, else scientific.
pub(crate) fn tick(v: f64, span: f64) -> String {
    // a tick at round-off distance from zero is zero (not "-0.000")
    if v == 0.0 || v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    if (1e-2..1e4).contains(&span.abs()) {
        let digits = (2.0 - span.abs().log10().floor()).clamp(0.0, 6.0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.2e}")
    }
}

/// Prepares drawing the figure at `path`: registers the vendored font, and returns the text of a drawing
/// failure there (`figure PATH: why`), so that every figure reports its failures alike.
pub(crate) fn begin(path: &Path) -> Result<impl Fn(&dyn std::fmt::Display) -> String + '_, String> {
    register_font()?;
    Ok(move |x: &dyn std::fmt::Display| format!("figure {}: {x}", path.display()))
}

/// Draw `fig` into a PNG of `width`x`height` pixels at `path`.
pub fn draw(path: &Path, fig: &Figure, width: u32, height: u32) -> Result<(), String> {
    let e = begin(path)?;
    let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (x0, x1) = range(fig.series.iter().flat_map(|s| s.t.iter().copied()));
    let (y0, y1) = range(fig.series.iter().flat_map(|s| s.y.iter().copied()));
    let mut chart = axes(
        &root,
        &fig.title,
        (&fig.x_label, &fig.y_label),
        (x0, x1),
        (y0, y1),
    )
    .map_err(|x| e(&x))?;
    for (k, s) in fig.series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                s.t.iter()
                    .zip(s.y)
                    .filter(|(_, y)| y.is_finite())
                    .map(|(&t, &y)| (t, y)),
                color.stroke_width(1),
            ))
            .map_err(|x| e(&x))?
            .label(s.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    legend(&mut chart).map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// A line chart's frame: the plot area of `root` over `x` x `y` with its caption, axis labels and ticks
/// (the house style of every line figure and sweep plot).
pub(crate) type LineChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

pub(crate) fn axes<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    caption: &str,
    (x_label, y_label): (&str, &str),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<LineChart<'a, 'b>, DrawingAreaErrorKind<<BitMapBackend<'b> as DrawingBackend>::ErrorType>>
{
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FAMILY, 14))
        .axis_desc_style((FAMILY, 16))
        .y_label_formatter(&|v| tick(*v, y1 - y0))
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .draw()?;
    Ok(chart)
}

/// The legend box of the labelled series of `chart`.
pub(crate) fn legend<'a, 'b: 'a>(chart: &mut LineChart<'a, 'b>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font((FAMILY, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|x| x.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png_with_text() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let a: Vec<f64> = t.iter().map(|x| (5.0 * x).sin()).collect();
        let b: Vec<f64> = t.iter().map(|x| (5.0 * x).cos()).collect();
        let dir = std::env::temp_dir().join(format!("vamflex-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("fig.png");
        draw(
            &p,
            &Figure {
                title: "test".into(),
                x_label: "t [s]".into(),
                y_label: "value".into(),
                series: vec![
                    Series {
                        label: "sin".into(),
                        t: &t,
                        y: &a,
                    },
                    Series {
                        label: "cos".into(),
                        t: &t,
                        y: &b,
                    },
                ],
            },
            640,
            400,
        )
        .unwrap();
        let bytes = std::fs::read(&p).unwrap();
        // PNG signature (ISO/IEC 15948 §5.2)
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        std::fs::remove_dir_all(&dir).ok();
    }
}
