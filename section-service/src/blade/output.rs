//! What `section-service blade` writes (`docs/blade.md` §5): per-station JSON, `blade.csv`, the BeamDyn
//! blade file and key points, and PNG figures.
use super::{BladeError, StationResult};
use crate::centres::classical_at;
use nalgebra::{Matrix4, Matrix6};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::OnceLock;

/// The DejaVu Sans font of both programs' figures (`shared::font`, Bitstream Vera licence), so that
/// figures render without system fonts.
static FONT: &[u8] = shared::font::DEJAVU_SANS;
const FAMILY: &str = "vamflex-blade-dejavu";

fn register_font() -> Result<(), BladeError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(BladeError::Output(
            "the vendored font could not be loaded".into(),
        ))
    }
}

/// The spanwise quantities of one station in `blade.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub eta: f64,
    pub span: f64,
    pub chord: f64,
    pub twist_deg: f64,
    pub mass_per_length: f64,
    pub ea: f64,
    /// Bending stiffness about the chord axis x2 through the tension centre (flapwise bending).
    pub ei_flap: f64,
    /// Bending stiffness about x3 through the tension centre (edgewise bending).
    pub ei_edge: f64,
    pub gj: f64,
    /// Transverse shear stiffness for shear along x3 (flapwise) and along x2 (edgewise).
    pub ga_flap: f64,
    pub ga_edge: f64,
    pub tension_center: [f64; 2],
    pub shear_center: [f64; 2],
    pub mass_center: [f64; 2],
    pub principal_angle_deg: f64,
}

pub const CSV_HEADER: &str = "eta,span_m,chord_m,twist_deg,mass_per_length_kg_m,EA_N,EI_flap_Nm2,EI_edge_Nm2,GJ_Nm2,GA_flap_N,GA_edge_N,tension_x2_m,tension_x3_m,shear_x2_m,shear_x3_m,mass_x2_m,mass_x3_m,principal_angle_deg";

pub fn row(s: &StationResult) -> Row {
    let p = &s.properties;
    let a4 = Matrix4::from_fn(|i, j| p.classical_stiffness[i][j]);
    let at_tc = classical_at(&a4, p.tension_center);
    let k = &p.timoshenko_stiffness;
    Row {
        eta: s.eta,
        span: s.ref_axis[2],
        chord: s.chord,
        twist_deg: s.twist_rad.to_degrees(),
        mass_per_length: p.mass_per_length,
        ea: a4[(0, 0)],
        ei_flap: at_tc[(2, 2)],
        ei_edge: at_tc[(3, 3)],
        gj: a4[(1, 1)],
        ga_flap: k[2][2],
        ga_edge: k[1][1],
        tension_center: p.tension_center,
        shear_center: p.shear_center,
        mass_center: p.mass_center,
        principal_angle_deg: p.principal_bending_angle_deg,
    }
}

pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let v = [
            r.eta,
            r.span,
            r.chord,
            r.twist_deg,
            r.mass_per_length,
            r.ea,
            r.ei_flap,
            r.ei_edge,
            r.gj,
            r.ga_flap,
            r.ga_edge,
            r.tension_center[0],
            r.tension_center[1],
            r.shear_center[0],
            r.shear_center[1],
            r.mass_center[0],
            r.mass_center[1],
            r.principal_angle_deg,
        ];
        let line: Vec<String> = v.iter().map(|x| format!("{x:.10e}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Our 6x6 (order `[F1, F2, F3, M1, M2, M3]`, x1 along the span, x2 towards the leading edge, x3
/// towards the suction side) in BeamDyn's order and frame (z along the span, x towards the suction
/// side, y towards the trailing edge): `(x, y, z) = (x3, −x2, x1)`, so
/// `K_BD[i][j] = s_i s_j K[p_i][p_j]`, `p = (2, 1, 0, 5, 4, 3)`, `s = (+, −, +, +, −, +)`
/// (`section_service::files::to_beamdyn`; the reader applies the inverse).
pub fn to_beamdyn(k: &[[f64; 6]; 6]) -> Matrix6<f64> {
    crate::formats::beamdyn::to_beamdyn(k)
}

/// The BeamDyn blade input file: stations at `eta` of the blade's length along the reference axis
/// (BeamDyn's `eta` is the fraction of the arc length of the reference line; the stations' span
/// fractions are used as given), no damping. The matrix entries are written in the shortest form that
/// reads back as the same number, so `files::parse_beamdyn_blade` gives the matrices back exactly. The
/// modal-damping block of OpenFAST 4 (`n_modes`, `zeta`) is written too (unused with `damp_type` 0), so
/// that current and older BeamDyn versions read the file.
pub fn beamdyn_blade(stations: &[StationResult], title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "------- BEAMDYN V1.00.* INDIVIDUAL BLADE INPUT FILE --------------------------"
    );
    let _ = writeln!(s, "{title}");
    let _ = writeln!(
        s,
        "---------------------- BLADE PARAMETERS --------------------------------------"
    );
    let _ = writeln!(
        s,
        "{:>8}   station_total    - Number of blade input stations (-)",
        stations.len()
    );
    let _ = writeln!(
        s,
        "{:>8}   damp_type        - Damping type (switch) {{0: none, 1: stiffness-proportional, 2: modal}}",
        0
    );
    let _ = writeln!(
        s,
        "---------------------- DAMPING COEFFICIENT------------------------------------"
    );
    let _ = writeln!(
        s,
        "   mu1        mu2        mu3        mu4        mu5        mu6"
    );
    let _ = writeln!(
        s,
        "   (-)        (-)        (-)        (-)        (-)        (-)"
    );
    let _ = writeln!(
        s,
        " 0.0E+00    0.0E+00    0.0E+00    0.0E+00    0.0E+00    0.0E+00"
    );
    let _ = writeln!(
        s,
        "---------------------- MODAL DAMPING [used only if damp_type=2] -------------"
    );
    let _ = writeln!(
        s,
        "{:>8}   n_modes          - Number of modal damping coefficients (-)",
        1
    );
    let _ = writeln!(
        s,
        "     0.0   zeta             - Damping coefficients for mode 1 through n_modes"
    );
    let _ = writeln!(
        s,
        "---------------------- DISTRIBUTED PROPERTIES---------------------------------"
    );
    let (eta0, eta1) = (stations[0].eta, stations[stations.len() - 1].eta);
    for st in stations {
        let eta = if eta1 > eta0 {
            (st.eta - eta0) / (eta1 - eta0)
        } else {
            0.0
        };
        let _ = writeln!(s, "{eta:.10e}");
        for m in [
            to_beamdyn(&st.properties.timoshenko_stiffness),
            to_beamdyn(&st.properties.mass_matrix),
        ] {
            for i in 0..6 {
                let line: Vec<String> = (0..6).map(|j| format!("{:>24e}", m[(i, j)])).collect();
                let _ = writeln!(s, "{}", line.join(" "));
            }
            let _ = writeln!(s);
        }
    }
    s
}

/// The key-point block of the BeamDyn primary file: one member through the stations' reference-axis
/// points, with the initial twist in degrees (the windIO twist, same sign).
pub fn beamdyn_keypoints(stations: &[StationResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "---------------------- MEMBER GEOMETRY ---------------------------------------"
    );
    let _ = writeln!(
        s,
        "{:>8}   member_total    - Total number of members (-)",
        1
    );
    let _ = writeln!(
        s,
        "{:>8}   kp_total        - Total number of key points (-) [must be at least 3]",
        stations.len()
    );
    let _ = writeln!(
        s,
        "{:>8} {:>8}                  - Member number; Number of key points in this member",
        1,
        stations.len()
    );
    let _ = writeln!(
        s,
        "{:>18} {:>18} {:>18} {:>18}",
        "kp_xr", "kp_yr", "kp_zr", "initial_twist"
    );
    let _ = writeln!(
        s,
        "{:>18} {:>18} {:>18} {:>18}",
        "(m)", "(m)", "(m)", "(deg)"
    );
    for st in stations {
        let _ = writeln!(
            s,
            "{:>18.10e} {:>18.10e} {:>18.10e} {:>18.10e}",
            st.ref_axis[0],
            st.ref_axis[1],
            st.ref_axis[2],
            st.twist_rad.to_degrees()
        );
    }
    s
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> BladeError {
    BladeError::Output(format!("figure {}: {e}", path.display()))
}

/// Spanwise figures: one PNG per quantity group against the span.
pub fn spanwise_plots(dir: &Path, rows: &[Row]) -> Result<(), BladeError> {
    register_font()?;
    type Pick = fn(&Row) -> f64;
    type Group<'a> = (&'a str, &'a str, Vec<(&'a str, Pick)>, bool);
    let groups: [Group; 4] = [
        (
            "mass",
            "mass per length (kg/m)",
            vec![("m", |r| r.mass_per_length)],
            false,
        ),
        (
            "stiffness",
            "stiffness (N, N m²), log scale",
            vec![
                ("EA", |r| r.ea),
                ("EI_flap", |r| r.ei_flap),
                ("EI_edge", |r| r.ei_edge),
                ("GJ", |r| r.gj),
                ("GA_flap", |r| r.ga_flap),
                ("GA_edge", |r| r.ga_edge),
            ],
            true,
        ),
        (
            "centres",
            "chordwise position x2 (m, + towards the LE)",
            vec![
                ("tension", |r| r.tension_center[0]),
                ("shear", |r| r.shear_center[0]),
                ("mass", |r| r.mass_center[0]),
            ],
            false,
        ),
        (
            "principal_angle",
            "principal bending angle (deg)",
            vec![("angle", |r| r.principal_angle_deg)],
            false,
        ),
    ];
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(23, 190, 207),
    ];
    for (name, ylabel, series, log) in groups {
        let path = dir.join(format!("blade_{name}.png"));
        let root = BitMapBackend::new(&path, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&path, e))?;
        let xs: Vec<f64> = rows.iter().map(|r| r.span).collect();
        let (x0, x1) = bounds(xs.iter().copied());
        let vals = rows
            .iter()
            .flat_map(|r| series.iter().map(move |(_, f)| f(r)));
        let tr = |v: f64| if log { v.abs().max(1e-300).log10() } else { v };
        let (y0, y1) = bounds(vals.map(tr));
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{ylabel} along the span"), (FAMILY, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| draw_err(&path, e))?;
        chart
            .configure_mesh()
            .x_desc("span (m)")
            .y_desc(if log { "log10" } else { "" })
            .label_style((FAMILY, 13))
            .draw()
            .map_err(|e| draw_err(&path, e))?;
        for (k, (label, f)) in series.iter().enumerate() {
            let c = palette[k % palette.len()];
            chart
                .draw_series(LineSeries::new(
                    rows.iter().map(|r| (r.span, tr(f(r)))),
                    c.stroke_width(2),
                ))
                .map_err(|e| draw_err(&path, e))?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 13))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| draw_err(&path, e))?;
        root.present().map_err(|e| draw_err(&path, e))?;
    }
    Ok(())
}

/// One station's layup: elements filled by material, the centres marked.
pub fn station_plot(path: &Path, st: &StationResult) -> Result<(), BladeError> {
    let p = &st.properties;
    let marks = [
        ("tension centre", p.tension_center, RGBColor(0, 0, 0)),
        ("shear centre", p.shear_center, RGBColor(200, 0, 0)),
        ("mass centre", p.mass_center, RGBColor(0, 0, 200)),
    ];
    let title = format!("station eta = {:.4} (chord {:.2} m)", st.eta, st.chord);
    layup_plot(path, &st.mesh, &title, &marks, None)
}

/// A mesh's elements filled by material (outlined when `outline`), with labelled marks; `window`
/// zooms to `[x0, x1, y0, y1]`.
pub fn layup_plot(
    path: &Path,
    mesh: &shared::Mesh,
    title: &str,
    marks: &[(&str, [f64; 2], RGBColor)],
    window: Option<[f64; 4]>,
) -> Result<(), BladeError> {
    register_font()?;
    let (x0, x1, y0, y1) = match window {
        Some(w) => (w[0], w[1], w[2], w[3]),
        None => {
            let (x0, x1) = bounds(mesh.nodes.iter().map(|p| p[0]));
            let (y0, y1) = bounds(mesh.nodes.iter().map(|p| p[1]));
            (x0, x1, y0, y1)
        }
    };
    let w = 1200u32;
    let aspect = ((y1 - y0) / (x1 - x0)).clamp(0.1, 1.5);
    let hgt = ((w as f64 - 100.0) * aspect + 120.0) as u32;
    let root = BitMapBackend::new(path, (w, hgt)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FAMILY, 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x2 (m, towards the LE)")
        .y_desc("x3 (m)")
        .label_style((FAMILY, 12))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let names: Vec<&String> = mesh.materials.keys().collect();
    let colours = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
    ];
    for (k, name) in names.iter().enumerate() {
        let c = colours[k % colours.len()];
        let polys = mesh
            .elements
            .iter()
            .filter(|e| &&e.material == name)
            .map(|e| {
                let corners = if e.nodes.len() == 6 { 3 } else { 4 };
                let pts: Vec<(f64, f64)> = e.nodes[..corners]
                    .iter()
                    .map(|&n| (mesh.nodes[n][0], mesh.nodes[n][1]))
                    .collect();
                Polygon::new(pts, c.filled())
            });
        chart
            .draw_series(polys)
            .map_err(|e| draw_err(path, e))?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], c.filled()));
    }
    if window.is_some() {
        let outlines = mesh.elements.iter().map(|e| {
            let corners = if e.nodes.len() == 6 { 3 } else { 4 };
            let mut pts: Vec<(f64, f64)> = e.nodes[..corners]
                .iter()
                .map(|&n| (mesh.nodes[n][0], mesh.nodes[n][1]))
                .collect();
            pts.push(pts[0]);
            PathElement::new(pts, BLACK.stroke_width(1))
        });
        chart.draw_series(outlines).map_err(|e| draw_err(path, e))?;
    }
    for &(label, c, col) in marks {
        chart
            .draw_series(std::iter::once(Cross::new(
                (c[0], c[1]),
                8,
                col.stroke_width(2),
            )))
            .map_err(|e| draw_err(path, e))?
            .label(label)
            .legend(move |(x, y)| Cross::new((x + 7, y), 5, col.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(())
}

fn bounds(it: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in it.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-9)
    };
    (lo - pad, hi + pad)
}

/// Write everything for the analysed `stations` into `dir` (created if needed).
pub fn write_all(
    dir: &Path,
    stations: &[StationResult],
    title: &str,
) -> Result<Vec<Row>, BladeError> {
    let io = |p: &Path, e: std::io::Error| BladeError::Io {
        path: p.display().to_string(),
        source: e,
    };
    let sdir = dir.join("stations");
    std::fs::create_dir_all(&sdir).map_err(|e| io(&sdir, e))?;
    let write = |p: &Path, text: &str| std::fs::write(p, text).map_err(|e| io(p, e));
    for st in stations {
        let name = format!("{:.5}", st.eta);
        let mesh_json =
            serde_json::to_string(&st.mesh).map_err(|e| BladeError::Output(e.to_string()))?;
        write(&sdir.join(format!("{name}.json")), &mesh_json)?;
        let props =
            serde_json::to_string_pretty(st).map_err(|e| BladeError::Output(e.to_string()))?;
        write(&sdir.join(format!("{name}.props.json")), &props)?;
        station_plot(&sdir.join(format!("{name}.png")), st)?;
    }
    let rows: Vec<Row> = stations.iter().map(row).collect();
    write(&dir.join("blade.csv"), &csv(&rows))?;
    write(
        &dir.join("blade_BeamDyn_blade.dat"),
        &beamdyn_blade(stations, title),
    )?;
    write(
        &dir.join("blade_BeamDyn_keypoints.txt"),
        &beamdyn_keypoints(stations),
    )?;
    spanwise_plots(dir, &rows)?;
    Ok(rows)
}

/// The blade's mass from the mass per length of the rows, trapezoidal rule over the span (m).
pub fn blade_mass(rows: &[Row]) -> f64 {
    rows.windows(2)
        .map(|w| 0.5 * (w[0].mass_per_length + w[1].mass_per_length) * (w[1].span - w[0].span))
        .sum()
}
