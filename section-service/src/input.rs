//! The JSON input files of the command line: a mesh (Mesh JSON, docs/http-api.md) and a batch of strain
//! states. Every error is an input [`SectionError`] whose field names where it is: the document itself
//! (`mesh`, `strains`) for text that is not JSON (the message then gives the line and column), else the
//! path inside it (`nodes[3]`, `elements[2].nodes`, `materials.steel.E`, `strains[4]`). What the values mean
//! (finite coordinates, valid elements, strain limits) is checked afterwards by
//! [`crate::mesh::validate`] and [`crate::nonlinear::check_strains`], which name fields the same way.
use crate::error::SectionError;
use crate::law::strain_error;
use serde::de::DeserializeOwned;
use serde_json::Value;
use shared::{Element, Material, Mesh, Vec6};
use std::collections::BTreeMap;
use vamflex_law::check_strain_length;

/// `serde_json`'s message for a missing or unknown field names it only in the text: the field itself
/// is the path to report, one level below the object that lacks or carries it.
fn with_named_field(path: &str, message: &str) -> String {
    for marker in ["missing field `", "unknown field `"] {
        if let Some(name) = message
            .strip_prefix(marker)
            .and_then(|r| r.split('`').next())
        {
            return format!("{path}.{name}");
        }
    }
    path.to_string()
}

/// Deserialize `v` as `T`; an error names `path` (or the missing/unknown field below it).
fn at<T: DeserializeOwned>(v: Value, path: &str) -> Result<T, SectionError> {
    serde_json::from_value(v).map_err(|e| {
        let message = e.to_string();
        SectionError::input("invalid_request", with_named_field(path, &message), message)
    })
}

/// The JSON value of `text`, or an error naming the document `what` with serde's line and column.
fn parse_value(text: &str, what: &str) -> Result<Value, SectionError> {
    serde_json::from_str(text)
        .map_err(|e| SectionError::input("malformed_json", what, format!("not valid JSON: {e}")))
}

/// One element of `elements`: on an error, the first of its fields that does not parse on its own is
/// named (`elements[2].nodes`).
fn element_at(v: Value, path: &str) -> Result<Element, SectionError> {
    let whole = at::<Element>(v.clone(), path);
    if whole.is_err() {
        if let Value::Object(m) = &v {
            for (key, sub) in m {
                let sub = sub.clone();
                let p = format!("{path}.{key}");
                let r = match key.as_str() {
                    "nodes" => at::<Vec<usize>>(sub, &p).map(|_| ()),
                    "material" => at::<String>(sub, &p).map(|_| ()),
                    "theta1_deg" | "theta3_deg" => at::<f64>(sub, &p).map(|_| ()),
                    _ => Ok(()),
                };
                r?;
            }
        }
    }
    whole
}

/// The items of the array `v`, each parsed by `item` with its path `name[i]`; a `v` that is not an array is
/// an error naming `name`.
fn items_at<T: DeserializeOwned>(
    v: Value,
    name: &str,
    item: impl Fn(Value, &str) -> Result<T, SectionError>,
) -> Result<Vec<T>, SectionError> {
    match v {
        Value::Array(items) => items
            .into_iter()
            .enumerate()
            .map(|(i, v)| item(v, &format!("{name}[{i}]")))
            .collect(),
        other => at(other, name),
    }
}

/// Parse Mesh JSON `{ "nodes", "elements", "materials" }` and the optional `initial_curvature`
/// `{ "k1", "k2", "k3" }` (module doc for the error fields).
pub fn mesh_from_json(text: &str) -> Result<Mesh, SectionError> {
    let Value::Object(mut m) = parse_value(text, "mesh")? else {
        return Err(SectionError::input(
            "invalid_request",
            "mesh",
            "expected a JSON object with 'nodes', 'elements' and 'materials'",
        ));
    };
    if let Some(extra) = m
        .keys()
        .find(|k| !["nodes", "elements", "materials", "initial_curvature"].contains(&k.as_str()))
    {
        return Err(SectionError::input(
            "invalid_request",
            extra.clone(),
            format!(
                "unknown field `{extra}`, expected one of `nodes`, `elements`, `materials`, \
                 `initial_curvature`"
            ),
        ));
    }
    let initial_curvature = match m.remove("initial_curvature") {
        None | Some(Value::Null) => None,
        Some(v) => Some(at::<shared::InitialCurvature>(v, "initial_curvature")?),
    };
    let mut take = |key: &str| {
        m.remove(key).ok_or_else(|| {
            SectionError::input("invalid_request", key, format!("missing field `{key}`"))
        })
    };
    let (nodes, elements, materials) = (take("nodes")?, take("elements")?, take("materials")?);
    let nodes: Vec<[f64; 2]> = items_at(nodes, "nodes", at)?;
    let elements: Vec<Element> = items_at(elements, "elements", element_at)?;
    let materials: BTreeMap<String, Material> = match materials {
        Value::Object(entries) => entries
            .into_iter()
            .map(|(name, v)| {
                let path = format!("materials.{name}");
                at(v, &path).map(|mat| (name, mat))
            })
            .collect::<Result<_, _>>()?,
        other => at(other, "materials")?,
    };
    Ok(Mesh {
        nodes,
        elements,
        materials,
        initial_curvature,
    })
}

/// Parse a batch of strain states: an array of `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, or an object whose
/// `strains` is that array (the HTTP request body; its other keys are not read here). Errors name
/// `strains[i]` (not six numbers: `wrong_length`) or `strains[i][k]`.
pub fn strains_from_json(text: &str) -> Result<Vec<Vec6>, SectionError> {
    let list = match parse_value(text, "strains")? {
        Value::Array(items) => items,
        Value::Object(mut m) => match m.remove("strains") {
            Some(Value::Array(items)) => items,
            Some(_) => {
                return Err(SectionError::input(
                    "invalid_request",
                    "strains",
                    "expected an array of strain states",
                ))
            }
            None => {
                return Err(SectionError::input(
                    "invalid_request",
                    "strains",
                    "missing field `strains` (an array of strain states)",
                ))
            }
        },
        _ => {
            return Err(SectionError::input(
                "invalid_request",
                "strains",
                "expected an array of 6-component strain states [γ11, 2γ12, 2γ13, κ1, κ2, κ3] or {\"strains\": [...]}",
            ))
        }
    };
    list.into_iter()
        .enumerate()
        .map(|(i, state)| {
            let path = format!("strains[{i}]");
            let Value::Array(parts) = state else {
                return Err(SectionError::input(
                    "invalid_request",
                    path,
                    "a strain state is an array [γ11, 2γ12, 2γ13, κ1, κ2, κ3]",
                ));
            };
            check_strain_length(parts.len(), &path).map_err(strain_error)?;
            let mut e = [0.0; 6];
            for (k, p) in parts.into_iter().enumerate() {
                e[k] = at(p, &format!("{path}[{k}]"))?;
            }
            Ok(e)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(r: Result<impl std::fmt::Debug, SectionError>) -> String {
        r.unwrap_err().info().field.clone().unwrap_or_default()
    }

    #[test]
    fn mesh_errors_name_their_field() {
        let ok = r#"{"nodes": [[0, 0], [1, 0], [0, 1]],
                     "elements": [{"nodes": [0, 1, 2], "material": "m"}],
                     "materials": {"m": {"kind": "isotropic", "E": 1e9, "nu": 0.3, "rho": 1000}}}"#;
        let mesh = mesh_from_json(ok).unwrap();
        assert_eq!(mesh.nodes.len(), 3);
        assert_eq!(mesh.elements[0].nodes, [0, 1, 2]);
        let bad = |from: &str, to: &str| mesh_from_json(&ok.replace(from, to));
        assert_eq!(field(bad("[1, 0]", "[1, \"x\"]")), "nodes[1]");
        assert_eq!(field(bad("[0, 1, 2]", "[0, -1, 2]")), "elements[0].nodes");
        assert_eq!(
            field(bad("\"material\": \"m\"", "\"material\": 3")),
            "elements[0].material"
        );
        assert_eq!(field(bad("\"E\": 1e9, ", "")), "materials.m.E");
        assert_eq!(
            field(bad("\"rho\": 1000", "\"rho\": 1000, \"x\": 1")),
            "materials.m.x"
        );
        assert_eq!(
            field(bad(
                "\"nodes\": [[0, 0]",
                "\"extra\": 1, \"nodes\": [[0, 0]"
            )),
            "extra"
        );
        assert_eq!(field(bad("\"materials\"", "\"material\"")), "material");
        // the optional initial curvature: read when present, its errors named below it
        let curved = |k: &str| {
            ok.replacen(
                "{\"nodes\"",
                &format!("{{\"initial_curvature\": {k}, \"nodes\""),
                1,
            )
        };
        let mesh = mesh_from_json(&curved(r#"{"k1": 0.5, "k3": -2}"#)).unwrap();
        let k = mesh.initial_curvature.unwrap();
        assert_eq!((k.k1, k.k2, k.k3), (0.5, 0.0, -2.0));
        assert_eq!(mesh_from_json(ok).unwrap().initial_curvature, None);
        assert_eq!(
            field(mesh_from_json(&curved(r#"{"k4": 1}"#))),
            "initial_curvature.k4"
        );
        assert_eq!(
            field(mesh_from_json(&curved(r#"{"k1": "x"}"#))),
            "initial_curvature"
        );
        assert_eq!(field(mesh_from_json("{\"nodes\": [")), "mesh");
        assert!(mesh_from_json("{\n\"nodes\": [,]}")
            .unwrap_err()
            .to_string()
            .contains("line 2 column"));
    }

    #[test]
    fn strain_errors_name_their_state() {
        assert_eq!(
            strains_from_json("[[0, 0, 0, 0, 0, 1e-3]]").unwrap(),
            [[0.0, 0.0, 0.0, 0.0, 0.0, 1e-3]]
        );
        assert_eq!(
            strains_from_json(r#"{"model": "linear", "strains": [[1, 2, 3, 4, 5, 6]]}"#).unwrap(),
            [[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]]
        );
        let e = strains_from_json("[[0, 0, 0, 0, 0, 0], [1, 2, 3, 4, 5, 6, 7]]").unwrap_err();
        assert_eq!(e.info().field.as_deref(), Some("strains[1]"));
        assert_eq!(e.info().code, "wrong_length");
        assert_eq!(
            field(strains_from_json("[[0, 0, 0, \"a\", 0, 0]]")),
            "strains[0][3]"
        );
        assert_eq!(field(strains_from_json("[7]")), "strains[0]");
        assert_eq!(field(strains_from_json("{\"x\": []}")), "strains");
        assert_eq!(
            field(strains_from_json("[[0, 0, 0, 0, 0, 1e999]]")),
            "strains"
        );
    }
}
