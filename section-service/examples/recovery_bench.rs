//! Time of one nonlinear 3-D recovery on the seed mesh (the four-bar's bar-1 square, 0.26833 m, 10x10 Q8: 900
//! Gauss points and 800 element nodes), and where it goes.
//!
//! Run: `cargo run --release -p section-service --no-default-features --example recovery_bench [rounds]`.
//! Prints one line per measured quantity: `name median min max` in milliseconds over `rounds` (default 40)
//! calls, after the section's laws are built. The state is the 5 % fibre-strain state of BENCHMARKS.md; each
//! call perturbs it in the last bits, so that no call is answered from the exact solver's kept states
//! (`repeat` measures that case on purpose). Models the binary does not know are skipped, so the same file
//! times older builds too (BENCHMARKS.md compares them interleaved). The `recover_curved_*` rows time the
//! same square with an initial twist and curvature.
use nalgebra::Vector6;
use section_service::mesh::{rectangle, ElementKind};
use section_service::nonlinear::exact_solver;
use shared::api::SectionOptions;
use shared::recovery::RecoverInput;
use shared::Material;
use std::hint::black_box;
use std::time::Instant;

const STATE: [f64; 6] = [1e-3, 1e-4, -1e-4, 0.5, 0.05, -0.02];

/// `median min max` of `ms`.
fn stats(ms: &mut [f64]) -> String {
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    let median = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    format!("{median:.3} {:.3} {:.3}", ms[0], ms[n - 1])
}

/// The state of call `k`: [`STATE`] scaled by `1 + k·1e-12`.
fn state(k: usize) -> [f64; 6] {
    STATE.map(|v| v * (1.0 + k as f64 * 1e-12))
}

fn input(model: &str, e: [f64; 6]) -> Option<RecoverInput> {
    serde_json::from_value(serde_json::json!({ "model": model, "strains": e })).ok()
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("rounds: a positive integer"))
        .unwrap_or(40);
    let mesh = rectangle(
        0.26833,
        0.26833,
        10,
        10,
        ElementKind::Quad8,
        "bar1",
        Material::Isotropic {
            E: 555.55556e6,
            nu: -0.28,
            rho: 44.44444,
        },
    )
    .expect("mesh");
    let section = section_service::analyze(&mesh, &SectionOptions::default()).expect("analysis");
    let solver = exact_solver(&section).expect("exact solver");
    for model in ["linear", "trapeze", "exact"] {
        let Some(first) = input(model, STATE) else {
            println!("{model}: not known to this build");
            continue;
        };
        // first call builds what the model needs per section (trapeze: its modes)
        if section_service::recover(&section, &first).is_err() {
            println!("{model}: not known to this build");
            continue;
        }
        let mut ms = Vec::with_capacity(rounds);
        for k in 1..=rounds {
            let inp = input(model, state(k)).expect("known model");
            let t = Instant::now();
            black_box(section_service::recover(&section, &inp).expect("recovery"));
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!("recover_{model} {}", stats(&mut ms));
    }
    // the exact Newton solve alone, from the default start
    let mut ms = Vec::with_capacity(rounds);
    for k in 1..=rounds {
        let e = Vector6::from(state(rounds + k));
        let t = Instant::now();
        let st = black_box(solver.solve(&e, None, false).expect("solve"));
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        if k == 1 {
            println!("exact_newton_iterations {}", st.iterations);
        }
    }
    println!("exact_solve {}", stats(&mut ms));
    // a state recovered again (the law, or an earlier recovery, has solved it)
    let again = input("exact", STATE).expect("exact");
    let _ = section_service::recover(&section, &again).expect("recovery");
    let mut ms = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let t = Instant::now();
        black_box(section_service::recover(&section, &again).expect("recovery"));
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!("recover_exact_repeat {}", stats(&mut ms));
    // the same square as a slice of a twisted and curved bar (k1 = k3 = 0.5 rad/m, k·a/2 ≈ 0.07; the
    // default expansion analysis): its curved fields (the first call solves the curved classical problem)
    let mut curved_mesh = mesh.clone();
    curved_mesh.initial_curvature = Some(shared::InitialCurvature {
        k1: 0.5,
        k2: 0.0,
        k3: 0.5,
    });
    let curved =
        section_service::analyze(&curved_mesh, &SectionOptions::default()).expect("analysis");
    for model in ["linear", "trapeze", "exact"] {
        let Some(first) = input(model, STATE) else {
            continue;
        };
        if section_service::recover(&curved, &first).is_err() {
            println!("curved {model}: not known to this build");
            continue;
        }
        let mut ms = Vec::with_capacity(rounds);
        for k in 1..=rounds {
            let inp = input(model, state(k)).expect("known model");
            let t = Instant::now();
            black_box(section_service::recover(&curved, &inp).expect("recovery"));
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!("recover_curved_{model} {}", stats(&mut ms));
    }
}
