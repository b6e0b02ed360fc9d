//! `section-service stiffness MESH.json --model trapeze --strains STRAINS.json`: evaluate a sectional law
//! (docs/theory/nonlinear-laws.md) at strain states and print, per state, the forces, tangent and secant.
//!
//! `STRAINS.json` is either an array of states `[[γ11, 2γ12, 2γ13, κ1, κ2, κ3], ...]` or an object
//! `{ "strains": [...] }` (the HTTP request body shape). Output (stdout, JSON):
//! `{ "model", "results": [ { "forces": [6], "tangent": [[6]x6], "secant": [[6]x6],
//!    "error_estimate"?: f (trapeze: estimated force error vs exact, N / N·m),
//!    "newton_iterations"?: n (exact) } ], "non_classical"?: { "A_gamma11", "B_kappa1", "C_kappa2", "D_kappa3" } }`
//! (4x4 each, with `--summary`), matrices row-major, about the mesh origin.
use super::CliError;
use section_service::analyze;
use section_service::mesh::mesh_from_json;
use section_service::nonlinear::{
    check_strains, evaluate, evaluate_exact, strains_from_json, trapeze_error_estimates,
    trapeze_law,
};
use serde::Serialize;
use shared::api::{SectionOptions, StiffnessResult};
use shared::{LawModel, LawOutput, Mesh, Vec6};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh JSON file (docs/http-api.md).
    pub mesh: PathBuf,
    /// Law: linear, trapeze or exact.
    #[arg(long, default_value = "trapeze")]
    pub model: String,
    /// Strain states JSON (see the module doc).
    #[arg(long)]
    pub strains: PathBuf,
    /// Comma-separated outputs among forces, tangent, secant.
    #[arg(long, default_value = "forces,tangent,secant")]
    pub outputs: String,
    /// One-line JSON.
    #[arg(long)]
    pub compact: bool,
    /// Also print the 4x4 "non-classical" matrices of the seed's eq. (5) (trapeze cubic energy
    /// `u₃ = cᵀ(γ11·A + κ1·B + κ2·C + κ3·D)c`, `c = (γ11, κ1, κ2, κ3)`, fully symmetric split).
    #[arg(long)]
    pub summary: bool,
}

#[derive(Serialize)]
struct NonClassical {
    #[serde(rename = "A_gamma11")]
    a: [[f64; 4]; 4],
    #[serde(rename = "B_kappa1")]
    b: [[f64; 4]; 4],
    #[serde(rename = "C_kappa2")]
    c: [[f64; 4]; 4],
    #[serde(rename = "D_kappa3")]
    d: [[f64; 4]; 4],
}

#[derive(Serialize)]
struct Row {
    #[serde(flatten)]
    result: StiffnessResult,
    #[serde(skip_serializing_if = "Option::is_none")]
    error_estimate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    newton_iterations: Option<usize>,
}

#[derive(Serialize)]
struct Answer {
    model: LawModel,
    results: Vec<Row>,
    #[serde(skip_serializing_if = "Option::is_none")]
    non_classical: Option<NonClassical>,
}

fn parse_model(s: &str) -> Result<LawModel, CliError> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).map_err(|_| {
        format!("--model: unknown model '{s}' (expected linear, trapeze or exact)").into()
    })
}

fn parse_outputs(s: &str) -> Result<Vec<LawOutput>, CliError> {
    s.split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            serde_json::from_value(serde_json::Value::String(p.trim().to_string())).map_err(|_| {
                format!("--outputs: unknown output '{p}' (expected forces, tangent, secant)").into()
            })
        })
        .collect()
}

pub fn run(args: Args) -> Result<(), CliError> {
    let model = parse_model(&args.model)?;
    let outputs = parse_outputs(&args.outputs)?;
    if outputs.is_empty() {
        return Err("--outputs: name at least one of forces, tangent, secant".into());
    }
    let text = std::fs::read_to_string(&args.mesh)
        .map_err(|e| format!("{}: cannot read: {e}", args.mesh.display()))?;
    let mesh: Mesh = mesh_from_json(&text)
        .map_err(|e| format!("{}: not a mesh JSON: {e}", args.mesh.display()))?;
    let text = std::fs::read_to_string(&args.strains)
        .map_err(|e| format!("{}: cannot read: {e}", args.strains.display()))?;
    let strains: Vec<Vec6> =
        strains_from_json(&text).map_err(|e| format!("{}: {e}", args.strains.display()))?;
    let section = analyze(&mesh, &SectionOptions::default())?;
    let results: Vec<Row> = match model {
        LawModel::Exact => {
            let states = check_strains(&section, &strains)?;
            evaluate_exact(&section, &states, &outputs)?
                .into_iter()
                .map(|r| Row {
                    result: r.result,
                    error_estimate: None,
                    newton_iterations: Some(r.newton_iterations),
                })
                .collect()
        }
        LawModel::Trapeze => {
            let res = evaluate(&section, model, &strains, &outputs)?;
            let states = check_strains(&section, &strains)?;
            let est = trapeze_error_estimates(&section, &states)?;
            res.into_iter()
                .zip(est)
                .map(|(result, e)| Row {
                    result,
                    error_estimate: Some(e),
                    newton_iterations: None,
                })
                .collect()
        }
        LawModel::Linear => evaluate(&section, model, &strains, &outputs)?
            .into_iter()
            .map(|result| Row {
                result,
                error_estimate: None,
                newton_iterations: None,
            })
            .collect(),
    };
    let non_classical = if args.summary {
        let m = trapeze_law(&section)?.cubic_matrices();
        let arr = |i: usize| shared::matrix::mat4_from_na(&m[i]);
        Some(NonClassical {
            a: arr(0),
            b: arr(1),
            c: arr(2),
            d: arr(3),
        })
    } else {
        None
    };
    let answer = Answer {
        model,
        results,
        non_classical,
    };
    super::print_json(&answer, args.compact)
}
