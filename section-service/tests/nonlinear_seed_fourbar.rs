//! The seed's four-bar bar-1 section (seed Table 2: 0.26833 m square, E = 555.55556e6 Pa, ν = −0.28, 10x10
//! eight-node elements) at the strains the seed reports for bar 1 (κ2 ≈ 0.07, κ1 ≈ 0.03, κ3 ≈ 0.005,
//! γ11 ≈ 2e-4): the extension couplings (1,4), (1,5), (1,6) of the tangent and of the secant.
//!
//! Hand-derived closed forms (isotropic doubly-symmetric square, leading order): the cubic energy holds
//! `a·γ11κ1² + b·γ11(κ2² + κ3²)` with `a = ½E·Ip − 2ν·GJ`, `b = (3/2 − ν)·E·I22` (docs/theory/nonlinear-laws.md), and no
//! other monomial linear in γ11 (symmetry), so `K14 = 2aκ1`, `K15 = 2bκ2`, `K16 = 2bκ3` (+ O(|e|²) from the
//! quartic terms), and the secant (`K6 + ½K₃ + ⅓K₄`) has half of each.
//! The seed (Figs. 9–11) reports S15 up to about 6e4, S14 about 2.5e4, S16 about 4e3.
mod nonlinear_common;
use nalgebra::Vector6;
use nonlinear_common::*;
use section_service::nonlinear::{exact_solver, trapeze_law};

#[test]
fn seed_bar1_extension_couplings() {
    let (side, e_mod, nu) = (0.26833, 555.55556e6, -0.28);
    let section = rect_section(side, side, 10, 10, iso(e_mod, nu));
    assert_eq!(section.model.elements.len(), 100);
    let law = trapeze_law(&section).unwrap();
    let e = Vector6::new(2e-4, 0.0, 0.0, 0.03, 0.07, 0.005);
    let st = law.state(&e);
    let gj = law.k6()[(3, 3)];
    let (i22, ip) = (side.powi(4) / 12.0, side.powi(4) / 6.0);
    let a = 0.5 * e_mod * ip - 2.0 * nu * gj;
    let b = (1.5 - nu) * e_mod * i22;
    let hand = [2.0 * a * e[3], 2.0 * b * e[4], 2.0 * b * e[5]];
    let solver = exact_solver(&section).unwrap();
    let (sec_exact, st_exact, iters) = solver.secant(&e).unwrap();
    let k_exact = st_exact.tangent.unwrap();
    println!("bar 1: GJ = {gj:.6e} N·m², a = {a:.6e}, b = {b:.6e}; exact secant used {iters} Newton iterations");
    println!(
        "entry | trapeze K | exact K | hand 2aκ1/2bκ2/2bκ3 | trapeze S | exact S | hand/2 | seed"
    );
    let seed = ["~2.5e4", "~6e4", "~4e3"];
    for (n, j) in [3usize, 4, 5].iter().enumerate() {
        println!(
            "(1,{}) | {:.5e} | {:.5e} | {:.5e} | {:.5e} | {:.5e} | {:.5e} | {}",
            j + 1,
            st.tangent[(0, *j)],
            k_exact[(0, *j)],
            hand[n],
            st.secant[(0, *j)],
            sec_exact[(0, *j)],
            hand[n] / 2.0,
            seed[n]
        );
        // trapeze vs hand closed form: quartic terms change these by O(γ11/κ·…) ≲ 1 % here
        assert!(rel(st.tangent[(0, *j)], hand[n]) < 2e-2, "K(1,{})", j + 1);
        assert!(
            rel(st.secant[(0, *j)], hand[n] / 2.0) < 2e-2,
            "S(1,{})",
            j + 1
        );
        // exact vs trapeze: O(|e|) relative at this strain level (ρ|κ2| ≈ 0.013)
        assert!(
            rel(k_exact[(0, *j)], st.tangent[(0, *j)]) < 5e-2,
            "exact K(1,{})",
            j + 1
        );
    }
}
