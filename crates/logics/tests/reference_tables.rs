//! The reference configurations reproduce the published tables' whole-table statistics
//! (FORMULATION sections 4 and 5: the normalisation constants stored in the HorizontalCAS and
//! VerticalCAS network files).
//!
//! `hcas-v6` solves in a few seconds and always runs; `vcas-dasc` takes about a minute on 2
//! cores, so it is ignored by default. Run it with
//! `cargo test -p casx-logics --release --test reference_tables -- --ignored`.

use casx_logics::presets::preset_config;
use casx_mdp::solver::NoObserver;

fn stats(name: &str) -> (f64, f64) {
    let config = preset_config(name).unwrap();
    let solution = casx_logics::solve(&config, 8 << 30, &mut NoObserver).unwrap();
    let s = solution.table.stats();
    assert_eq!(s.nan_count, 0);
    (s.mean, s.max - s.min)
}

#[test]
fn hcas_v6_matches_the_published_mean_and_range() {
    let (mean, range) = stats("hcas-v6");
    // Published: mean -0.242819, range 17.479225 (f32 transition weights).
    assert!((mean - -0.242819).abs() < 5e-7, "mean {mean}");
    assert!((range - 17.479225).abs() < 5e-7, "range {range}");
}

#[test]
#[ignore = "solves the full VerticalCAS dasc MDP (about a minute on 2 idle cores)"]
fn vcas_dasc_matches_the_published_mean_and_range() {
    let (mean, range) = stats("vcas-dasc");
    // Published: mean -4.683445, range 30.305804. The table stores Q as f32, whose spacing near
    // 30 is 1.9e-6, so the range of the stored values can differ from the f64 one by ~2e-6.
    assert!((mean - -4.683445).abs() < 5e-7, "mean {mean}");
    assert!((range - 30.305804).abs() < 2.5e-6, "range {range}");
}
