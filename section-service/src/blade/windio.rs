//! The part of a windIO turbine file that describes the blade's structure (`docs/blade.md` §1).
//!
//! Parsed with `serde_norway` (a maintained fork of the archived `serde_yaml`, libyaml underneath, so
//! anchors and aliases work) through `serde_path_to_error`: a key missing or of the wrong type is
//! reported with its YAML path and the line and column where the parser was.
use super::BladeError;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A windIO file, reduced to what the blade mesher reads.
#[derive(Debug, Clone, Deserialize)]
pub struct WindIo {
    pub components: Components,
    pub airfoils: Vec<Airfoil>,
    pub materials: Vec<WMaterial>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Components {
    pub blade: BladeDef,
}

#[derive(Debug, Clone, Deserialize)]
pub struct BladeDef {
    pub outer_shape_bem: OuterShape,
    pub internal_structure_2d_fem: Internal,
}

/// A spanwise distribution: `values` at the non-dimensional span positions `grid`.
#[derive(Debug, Clone, Deserialize)]
pub struct Curve {
    pub grid: Vec<f64>,
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct AirfoilPosition {
    pub grid: Vec<f64>,
    pub labels: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceAxis {
    pub x: Curve,
    pub y: Curve,
    pub z: Curve,
}

#[derive(Debug, Clone, Deserialize)]
pub struct OuterShape {
    pub airfoil_position: AirfoilPosition,
    pub chord: Curve,
    /// rad
    pub twist: Curve,
    pub pitch_axis: Curve,
    pub reference_axis: ReferenceAxis,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Internal {
    #[serde(default)]
    pub webs: Vec<Web>,
    pub layers: Vec<Layer>,
}

/// An arc position: either fixed to a named point (`TE`, `LE`, a layer, a web) or given by
/// `grid`/`values`.
#[derive(Debug, Clone, Deserialize)]
pub struct Placement {
    #[serde(default)]
    pub fixed: Option<String>,
    #[serde(default)]
    pub grid: Option<Vec<f64>>,
    #[serde(default)]
    pub values: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Web {
    pub name: String,
    #[serde(default)]
    pub start_nd_arc: Option<Placement>,
    #[serde(default)]
    pub end_nd_arc: Option<Placement>,
    /// rad; the angle of the web's plane (`fixed: twist`: perpendicular to the chord)
    #[serde(default)]
    pub rotation: Option<Placement>,
    /// m; the distance of the web's plane from the pitch axis (towards the trailing edge)
    #[serde(default)]
    pub offset_y_pa: Option<Curve>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Layer {
    pub name: String,
    pub material: String,
    /// The web this layer belongs to (absent: a skin layer).
    #[serde(default)]
    pub web: Option<String>,
    /// m
    pub thickness: Curve,
    #[serde(default)]
    pub n_plies: Option<Curve>,
    /// rad
    #[serde(default)]
    pub fiber_orientation: Option<Curve>,
    #[serde(default)]
    pub start_nd_arc: Option<Placement>,
    #[serde(default)]
    pub end_nd_arc: Option<Placement>,
    /// m of arc
    #[serde(default)]
    pub width: Option<Curve>,
    #[serde(default)]
    pub midpoint_nd_arc: Option<Placement>,
    /// `suction` or `pressure`: with `rotation` and `offset_y_pa`, the side whose contour the
    /// layer's plane crosses at its midpoint
    #[serde(default)]
    pub side: Option<String>,
    /// rad; the angle of the plane through the layer's midpoint, as a web's (`fixed: twist`)
    #[serde(default)]
    pub rotation: Option<Placement>,
    /// m; the distance of that plane from the pitch axis (towards the trailing edge)
    #[serde(default)]
    pub offset_y_pa: Option<Curve>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Coordinates {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct Airfoil {
    pub name: String,
    pub coordinates: Coordinates,
    #[serde(default)]
    pub relative_thickness: Option<f64>,
}

/// A modulus given as one number (isotropic) or as the three principal values.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Moduli {
    One(f64),
    Three(Vec<f64>),
}

#[derive(Debug, Clone, Deserialize)]
#[allow(non_snake_case)]
pub struct WMaterial {
    pub name: String,
    /// 0 isotropic, 1 orthotropic (windIO writes it as an integer or a float).
    #[serde(default)]
    pub orth: f64,
    pub rho: f64,
    pub E: Moduli,
    #[serde(default)]
    pub G: Option<Moduli>,
    pub nu: Moduli,
}

/// Parse the text of a windIO file. `source` names the file in errors.
pub fn parse(text: &str, source: &str) -> Result<WindIo, BladeError> {
    let de = serde_norway::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = inner
            .location()
            .map(|l| (l.line(), l.column()))
            .unwrap_or((0, 0));
        BladeError::Yaml {
            source_name: source.to_string(),
            path,
            line,
            column,
            source: inner,
        }
    })
}

impl WindIo {
    /// The materials by name, converted to the mesh's material law.
    pub fn materials(&self) -> Result<BTreeMap<String, shared::Material>, BladeError> {
        let mut out = BTreeMap::new();
        for (k, m) in self.materials.iter().enumerate() {
            let path = format!("materials[{k}]");
            let three = |v: &Moduli, key: &str| -> Result<[f64; 3], BladeError> {
                match v {
                    Moduli::One(x) => Ok([*x; 3]),
                    Moduli::Three(x) if x.len() == 3 => Ok([x[0], x[1], x[2]]),
                    Moduli::Three(x) => Err(BladeError::data(
                        format!("{path}.{key}"),
                        format!("expected 1 or 3 values, got {}", x.len()),
                    )),
                }
            };
            let law = if m.orth >= 0.5 {
                let e = three(&m.E, "E")?;
                let g = match &m.G {
                    Some(g) => three(g, "G")?,
                    None => {
                        return Err(BladeError::data(
                            format!("{path}.G"),
                            "an orthotropic material needs G",
                        ))
                    }
                };
                let nu = three(&m.nu, "nu")?;
                shared::Material::Orthotropic {
                    E1: e[0],
                    E2: e[1],
                    E3: e[2],
                    G12: g[0],
                    G13: g[1],
                    G23: g[2],
                    nu12: nu[0],
                    nu13: nu[1],
                    nu23: nu[2],
                    rho: m.rho,
                }
            } else {
                shared::Material::Isotropic {
                    E: three(&m.E, "E")?[0],
                    nu: three(&m.nu, "nu")?[0],
                    rho: m.rho,
                }
            };
            if out.insert(m.name.clone(), law).is_some() {
                return Err(BladeError::data(
                    format!("{path}.name"),
                    format!("material '{}' is defined twice", m.name),
                ));
            }
        }
        Ok(out)
    }
}
