//! Solve a preset and print its figures: `cargo run -p casx-logics --release --example solve_preset -- hcas-v6`.
fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "horizontal-tiny".into());
    let config = casx_logics::presets::preset_config(&name).expect("preset");
    let estimate = casx_logics::estimate_memory(&config).expect("estimate");
    println!(
        "{name}: estimate {:.3} GiB: {}",
        estimate.total_bytes() as f64 / (1u64 << 30) as f64,
        estimate.breakdown()
    );
    if std::env::args().nth(2).as_deref() == Some("--estimate") {
        return;
    }
    let t = std::time::Instant::now();
    let solution =
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).expect("solve");
    let stats = solution.table.stats();
    println!(
        "{name}: {:.2} s, {:.3e} updates/s, mean {:.6}, range {:.6} (min {:.6}, max {:.6}), structure {:?}",
        t.elapsed().as_secs_f64(),
        solution.stats.updates_per_second,
        stats.mean,
        stats.max - stats.min,
        stats.min,
        stats.max,
        solution.stats.structure
    );
}
