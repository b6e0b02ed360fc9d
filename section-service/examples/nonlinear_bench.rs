//! Time against error of the sectional laws, on the seed's four-bar bar-1 section
//! (0.26833 m square, E = 555.55556e6 Pa, ν = −0.28, 10x10 Q8 = 100 elements).
//!
//! Run: `cargo run --release -p section-service --example nonlinear_bench` (prints a Markdown report).
//! Errors are force errors against `exact`, with forces made comparable by the linear stiffness
//! (`|Δf_i| / K6_ii` for forces, `|Δf_i| ρ / K6_ii` for moments, ρ the section radius), relative to the same
//! norm of the exact forces.
use nalgebra::Vector6;
use section_service::mesh::{rectangle, ElementKind};
use section_service::nonlinear::{exact_solver, trapeze_law};
use shared::api::SectionOptions;
use shared::Material;
use std::hint::black_box;
use std::time::Instant;
use vamflex_law::ConstitutiveLaw;

fn main() {
    let side = 0.26833;
    let mesh = rectangle(
        side,
        side,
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
    let t = Instant::now();
    let section = section_service::analyze(&mesh, &SectionOptions::default()).expect("analysis");
    let t_analyze = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let law = trapeze_law(&section).expect("trapeze");
    let t_trap_build = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let exact = exact_solver(&section).expect("exact");
    let t_exact_build = t.elapsed().as_secs_f64();
    let k6 = *law.k6();
    let rho = law.radius();
    let scale = |f: &Vector6<f64>| -> f64 {
        (0..6)
            .map(|i| {
                let s = if i >= 3 { k6[(i, i)] / rho } else { k6[(i, i)] };
                (f[i] / s).powi(2)
            })
            .sum::<f64>()
            .sqrt()
    };

    println!(
        "# Sectional laws: time against error (seed four-bar bar 1, 10x10 Q8, {} dofs)\n",
        section.model.ndof
    );
    println!("Command: `cargo run --release -p section-service --example nonlinear_bench` (one core for the");
    println!(
        "per-state timings; `exact` uses faer's default parallelism inside each factorization).\n"
    );
    println!("Setup: linear analysis {:.1} ms, trapeze law build {:.1} ms, exact solver setup {:.1} ms.\n",
        t_analyze * 1e3, t_trap_build * 1e3, t_exact_build * 1e3);

    // --- time per state ---
    let n = 2_000_000usize;
    let states: Vec<Vector6<f64>> = (0..1024)
        .map(|i| {
            let x = i as f64 * 0.618;
            Vector6::new(
                1e-4 * x.sin(),
                1e-4 * (2.0 * x).cos(),
                1e-4 * (3.0 * x).sin(),
                0.03 * x.cos(),
                0.07 * (0.5 * x).sin(),
                0.005 * x.sin(),
            )
        })
        .collect();
    let t = Instant::now();
    let mut acc = 0.0;
    for i in 0..n {
        let s = law.state(black_box(&states[i & 1023]));
        acc += s.secant[(0, 4)] + s.tangent[(3, 3)] + s.forces[0];
    }
    let trap_all = t.elapsed().as_secs_f64() / n as f64;
    black_box(acc);
    // The same with every entry of the state kept: with `law.state` inlined, the loop above lets the
    // optimiser drop the entries it does not read, which a caller that keeps the outputs cannot.
    let t = Instant::now();
    for i in 0..n {
        black_box(law.state(black_box(&states[i & 1023])));
    }
    let trap_kept = t.elapsed().as_secs_f64() / n as f64;
    let t = Instant::now();
    let mut acc = Vector6::zeros();
    for i in 0..n {
        acc += law.forces(black_box(&states[i & 1023]));
    }
    let trap_f = t.elapsed().as_secs_f64() / n as f64;
    black_box(acc);
    // The job of a batch call (the HTTP service's and the Python package's): 10^5 states read from one
    // flat array, each checked as the library checks input, the forces stored in another flat array.
    let batch = 100_000usize;
    let flat: Vec<f64> = (0..batch)
        .flat_map(|i| states[i & 1023].iter().copied().collect::<Vec<_>>())
        .collect();
    let mut stored = vec![0.0; 6 * batch];
    let reps = n / batch;
    let t = Instant::now();
    for _ in 0..reps {
        for (e, f) in black_box(&flat)
            .chunks_exact(6)
            .zip(stored.chunks_exact_mut(6))
        {
            let e = law.check_strain(e, "").expect("in range");
            f.copy_from_slice(law.forces(&e).as_slice());
        }
        black_box(&mut stored);
    }
    let trap_f_batch = t.elapsed().as_secs_f64() / (reps * batch) as f64;
    let t = Instant::now();
    let mut acc = Vector6::zeros();
    for i in 0..n {
        acc += k6 * black_box(&states[i & 1023]);
    }
    let lin_f = t.elapsed().as_secs_f64() / n as f64;
    black_box(acc);
    let m = 20;
    let t = Instant::now();
    let mut iters = 0;
    for s in states.iter().take(m) {
        iters += exact.solve(s, None, false).expect("exact").iterations;
    }
    let ex_f = t.elapsed().as_secs_f64() / m as f64;
    let t = Instant::now();
    for s in states.iter().take(m) {
        exact.solve(s, None, true).expect("exact");
    }
    let ex_k = t.elapsed().as_secs_f64() / m as f64;
    let t = Instant::now();
    let mut sec_iters = 0;
    for s in states.iter().take(5) {
        sec_iters += exact.secant(s).expect("exact").2;
    }
    let ex_s = t.elapsed().as_secs_f64() / 5.0;
    println!("## Time per state (seed bar-1 strain magnitudes)\n");
    println!("| model | outputs | time per state | states/s |");
    println!("|---|---|---|---|");
    println!(
        "| linear | forces | {:.1} ns | {:.2e} |",
        lin_f * 1e9,
        1.0 / lin_f
    );
    println!(
        "| trapeze | forces | {:.1} ns | {:.2e} |",
        trap_f * 1e9,
        1.0 / trap_f
    );
    println!(
        "| trapeze | forces of 10^5 states, each checked, stored in an array | {:.1} ns | {:.2e} |",
        trap_f_batch * 1e9,
        1.0 / trap_f_batch
    );
    println!(
        "| trapeze | forces + tangent + secant | {:.1} ns | {:.2e} |",
        trap_all * 1e9,
        1.0 / trap_all
    );
    println!(
        "| trapeze | forces + tangent + secant, every entry kept | {:.1} ns | {:.2e} |",
        trap_kept * 1e9,
        1.0 / trap_kept
    );
    println!(
        "| exact | forces ({:.1} Newton iterations avg) | {:.2} ms | {:.0} |",
        iters as f64 / m as f64,
        ex_f * 1e3,
        1.0 / ex_f
    );
    println!(
        "| exact | forces + tangent | {:.2} ms | {:.0} |",
        ex_k * 1e3,
        1.0 / ex_k
    );
    println!(
        "| exact | forces + tangent + secant ({:.0} Newton iterations avg) | {:.2} ms | {:.0} |\n",
        sec_iters as f64 / 5.0,
        ex_s * 1e3,
        1.0 / ex_s
    );

    // --- error against exact ---
    let dirs: [(&str, Vector6<f64>); 4] = [
        (
            "extension-twist",
            Vector6::new(1.0, 0.0, 0.0, 1.0 / rho, 0.0, 0.0),
        ),
        (
            "seed bar-1 mix (κ2 : κ1 : κ3 : γ11 = 0.07 : 0.03 : 0.005 : 2e-4)",
            {
                let v = Vector6::new(2e-4, 0.0, 0.0, 0.03, 0.07, 0.005);
                v / (0.07 * rho)
            },
        ),
        (
            "pure twist",
            Vector6::new(0.0, 0.0, 0.0, 1.0 / rho, 0.0, 0.0),
        ),
        (
            "all six (shears included)",
            Vector6::new(0.5, 0.3, -0.4, 0.6 / rho, -0.8 / rho, 0.7 / rho),
        ),
    ];
    println!("## Force error against `exact` (relative, stiffness-scaled norm)\n");
    println!("Amplitude = largest dimensionless strain (γ's and ρ·κ's).\n");
    println!("| direction | amplitude | linear | trapeze | trapeze error estimate / actual | exact Newton its |");
    println!("|---|---|---|---|---|---|");
    for (name, d) in dirs.iter() {
        let dmax = (0..6)
            .map(|i| d[i].abs() * if i >= 3 { rho } else { 1.0 })
            .fold(0.0, f64::max);
        for a in [1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1] {
            let e = d * (a / dmax);
            match exact.solve(&e, None, false) {
                Ok(st) => {
                    let fe = st.forces;
                    let nrm = scale(&fe);
                    let lin = scale(&(k6 * e - fe)) / nrm;
                    let ft = law.forces(&e);
                    let tr = scale(&(ft - fe)) / nrm;
                    let est =
                        section_service::nonlinear::error_estimate(&law, &e) / (ft - fe).norm();
                    println!(
                        "| {name} | {a:.0e} | {lin:.2e} | {tr:.2e} | {est:.1} | {} |",
                        st.iterations
                    );
                }
                Err(err) => println!("| {name} | {a:.0e} | — | — | — | failed: {err} |"),
            }
        }
    }
}
