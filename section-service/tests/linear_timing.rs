//! Quick timing print of the phases (not a benchmark, no assertion; run with
//! `cargo test -p section-service --test linear_timing -- --ignored --nocapture`).
mod common;
use common::*;
use std::time::Instant;

#[test]
#[ignore]
fn phase_timings() {
    faer::set_global_parallelism(faer::Par::Seq);
    for n in [10usize, 10, 10, 20, 40, 80] {
        let mesh = rect(1.0, 1.0, n, n, Kind::Q8, iso(1.0, 0.3, 1.0));
        let t0 = Instant::now();
        let model = section_service::fe::SectionModel::build(&mesh).unwrap();
        let t1 = Instant::now();
        let mats = section_service::fe::assemble(&model);
        let t2 = Instant::now();
        let sys = section_service::linear::SaddleSystem::factor(&mats).unwrap();
        let t3 = Instant::now();
        let _sol = section_service::linear::giavotto(&mats, &sys);
        let t4 = Instant::now();
        let _v0 = section_service::linear::zeroth_order_warping(&mats, &sys);
        let t5 = Instant::now();
        let _ = section_service::analyze(&mesh, &Default::default()).unwrap();
        let t6 = Instant::now();
        println!(
            "{n}x{n} Q8: model {:?} assemble {:?} factor {:?} giavotto {:?} classical {:?} | analyze {:?}",
            t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5
        );
    }
}
