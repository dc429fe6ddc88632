//! The risk-ratio bootstrap: reproducible, thread-count independent, and its 95% interval covers
//! the true ratio about 95% of the time.

use casx_metrics::{
    BootstrapConfig, EncounterOutcome, bootstrap_risk_ratio, quantile_sorted, risk_ratio,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A synthetic set with a known population risk ratio: each encounter has a nominal NMAC with
/// probability 0.3 (p_nmac_nominal = 1); the CAS resolves it with probability 0.8, and induces an
/// NMAC in a harmless encounter with probability 0.02. Weights are uniform in [0.5, 1.5] and
/// independent of the outcome, so the population ratio is
/// (0.3 * 0.2 + 0.7 * 0.02) / 0.3 = 0.074 / 0.3 = 0.246667.
const TRUE_RATIO: f64 = 0.074 / 0.3;

fn synthetic_set(n: usize, seed: u64) -> Vec<EncounterOutcome> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let weight = rng.random_range(0.5..1.5);
            let nominal = rng.random_bool(0.3);
            let with_cas = if nominal {
                rng.random_bool(0.2)
            } else {
                rng.random_bool(0.02)
            };
            EncounterOutcome::with_risk(
                i as u64,
                weight,
                f64::from(u8::from(with_cas)),
                f64::from(u8::from(nominal)),
            )
        })
        .collect()
}

#[test]
fn same_seed_same_bits_different_seed_different_interval() {
    let set = synthetic_set(500, 1);
    let config = BootstrapConfig::with_seed(42);
    let a = bootstrap_risk_ratio(&set, &config).unwrap();
    let b = bootstrap_risk_ratio(&set, &config).unwrap();
    assert_eq!(a.ci_low.to_bits(), b.ci_low.to_bits());
    assert_eq!(a.ci_high.to_bits(), b.ci_high.to_bits());
    assert_eq!(a.standard_error.to_bits(), b.standard_error.to_bits());
    let c = bootstrap_risk_ratio(&set, &BootstrapConfig::with_seed(43)).unwrap();
    assert_ne!((a.ci_low, a.ci_high), (c.ci_low, c.ci_high));
    assert_eq!(a.risk_ratio, c.risk_ratio);
    assert_eq!((a.resamples, a.confidence), (1000, 0.95));
}

#[test]
fn identical_at_1_2_and_8_threads() {
    let set = synthetic_set(2000, 2);
    let config = BootstrapConfig::with_seed(9);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| bootstrap_risk_ratio(&set, &config).unwrap())
    };
    let one = run(1);
    for threads in [2, 8] {
        let other = run(threads);
        assert_eq!(
            one.ci_low.to_bits(),
            other.ci_low.to_bits(),
            "{threads} threads"
        );
        assert_eq!(
            one.ci_high.to_bits(),
            other.ci_high.to_bits(),
            "{threads} threads"
        );
        assert_eq!(
            one.standard_error.to_bits(),
            other.standard_error.to_bits(),
            "{threads} threads"
        );
    }
}

#[test]
fn interval_covers_the_true_ratio_about_95_percent_of_the_time() {
    // 200 independent sets of 300 encounters; the percentile interval should cover TRUE_RATIO in
    // about 95% of them (binomial sd 1.5%). A too-narrow interval (e.g. resampling a fixed subset or
    // a wrong quantile) drops well below 88%; an interval that ignores the data (always huge) gives
    // 100%.
    let replications = 200;
    let mut covered = 0;
    let mut mean_width = 0.0;
    for r in 0..replications {
        let set = synthetic_set(300, 1000 + r);
        let config = BootstrapConfig {
            seed: r,
            resamples: 400,
            confidence: 0.95,
        };
        let e = bootstrap_risk_ratio(&set, &config).unwrap();
        assert!(e.ci_low <= e.risk_ratio && e.risk_ratio <= e.ci_high);
        if e.ci_low <= TRUE_RATIO && TRUE_RATIO <= e.ci_high {
            covered += 1;
        }
        mean_width += (e.ci_high - e.ci_low) / replications as f64;
    }
    let coverage = f64::from(covered) / replications as f64;
    eprintln!("coverage {coverage}, mean 95% width {mean_width:.4}");
    assert!(
        (0.88..=0.99).contains(&coverage),
        "coverage {coverage} (expected about 0.95)"
    );
    // Delta-method width for n = 300: the ratio's sd is about
    // sqrt(Var(a - R b) / n) / E[b] with a, b the weighted indicators; simulated it is ~0.05, so
    // the 95% width ~ 4 * 0.05 = 0.2. Check the order of magnitude.
    assert!((0.1..0.35).contains(&mean_width), "mean width {mean_width}");
}

/// A textbook bootstrap (draw n indices from all n encounters), to check the binomial shortcut
/// over harmless encounters gives the same distribution.
fn naive_bootstrap(set: &[EncounterOutcome], resamples: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ratios: Vec<f64> = (0..resamples)
        .filter_map(|_| {
            let (mut a, mut b) = (0.0, 0.0);
            for _ in 0..set.len() {
                let o = &set[rng.random_range(0..set.len())];
                a += o.weight * o.p_nmac;
                b += o.weight * o.p_nmac_nominal;
            }
            (b > 0.0).then(|| a / b)
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    ratios
}

#[test]
fn shortcut_matches_the_textbook_bootstrap() {
    // 95% of the encounters are harmless (zero risk either way): the shortcut skips them.
    let mut set = synthetic_set(100, 3);
    let harmless = (100..2000).map(|i| EncounterOutcome::with_risk(i, 1.0, 0.0, 0.0));
    set.extend(harmless);
    let ours = bootstrap_risk_ratio(
        &set,
        &BootstrapConfig {
            seed: 5,
            resamples: 4000,
            confidence: 0.9,
        },
    )
    .unwrap();
    let naive = naive_bootstrap(&set, 4000, 77);
    let naive_low = quantile_sorted(&naive, 0.05);
    let naive_high = quantile_sorted(&naive, 0.95);
    let mean = naive.iter().sum::<f64>() / naive.len() as f64;
    let naive_se =
        (naive.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (naive.len() - 1) as f64).sqrt();
    // With 4000 resamples the quantiles and sd agree to a few percent of the sd.
    assert!(
        (ours.standard_error / naive_se - 1.0).abs() < 0.08,
        "se {} vs {naive_se}",
        ours.standard_error
    );
    assert!(
        (ours.ci_low - naive_low).abs() < 0.15 * naive_se,
        "{} vs {naive_low}",
        ours.ci_low
    );
    assert!(
        (ours.ci_high - naive_high).abs() < 0.15 * naive_se,
        "{} vs {naive_high}",
        ours.ci_high
    );
}

#[test]
fn constant_sets_collapse_the_interval() {
    // Every encounter identical: every resample has ratio 0.2 / 0.5 = 0.4.
    let set: Vec<_> = (0..50)
        .map(|i| EncounterOutcome::with_risk(i, 2.0, 0.2, 0.5))
        .collect();
    let e = bootstrap_risk_ratio(&set, &BootstrapConfig::default()).unwrap();
    for v in [e.risk_ratio, e.ci_low, e.ci_high] {
        assert!((v - 0.4).abs() < 1e-12, "{v}");
    }
    assert!(e.standard_error < 1e-12);
    assert_eq!(e.degenerate_resamples, 0);
}

#[test]
fn resamples_without_nominal_risk_are_counted() {
    // One nominal NMAC among 10 encounters: a resample misses it with probability 0.9^10 = 0.3487,
    // so about 349 of 1000 resamples are degenerate (binomial sd 15).
    let mut set: Vec<_> = (0..10)
        .map(|i| EncounterOutcome::with_risk(i, 1.0, 0.0, 0.0))
        .collect();
    set[4].p_nmac_nominal = 1.0;
    set[4].p_nmac = 0.5;
    let e = bootstrap_risk_ratio(&set, &BootstrapConfig::with_seed(3)).unwrap();
    assert!(
        (290..=410).contains(&e.degenerate_resamples),
        "{}",
        e.degenerate_resamples
    );
    // Every valid resample holds only copies of encounter 4: ratio 0.5 exactly.
    assert_eq!((e.ci_low, e.ci_high), (0.5, 0.5));
}

#[test]
fn invalid_configurations_are_rejected() {
    let set = synthetic_set(20, 4);
    for config in [
        BootstrapConfig {
            resamples: 1,
            ..BootstrapConfig::default()
        },
        BootstrapConfig {
            confidence: 1.0,
            ..BootstrapConfig::default()
        },
    ] {
        assert!(bootstrap_risk_ratio(&set, &config).is_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn interval_is_ordered_and_scales_with_the_cas_risk(
        seed in 0u64..1000,
        data_seed in 0u64..1000,
        scale in 0.01f64..1.0,
    ) {
        let set = synthetic_set(80, data_seed);
        prop_assume!(risk_ratio(&set).is_ok());
        let config = BootstrapConfig { seed, resamples: 200, confidence: 0.95 };
        let e = bootstrap_risk_ratio(&set, &config).unwrap();
        prop_assert!(e.ci_low <= e.ci_high && e.ci_low >= 0.0);
        // Scaling every P(NMAC | CAS) by c keeps the resampled indices (the same streams, the same
        // contributing encounters) and scales every ratio, hence the interval, by c.
        let scaled: Vec<_> = set.iter().map(|o| EncounterOutcome { p_nmac: o.p_nmac * scale, ..*o }).collect();
        // Encounters with p_nmac > 0 stay contributing; those with only p_nmac > 0 would not if
        // scale were 0, which the range excludes.
        let s = bootstrap_risk_ratio(&scaled, &config).unwrap();
        prop_assert!((s.ci_low - scale * e.ci_low).abs() <= 1e-12 * (1.0 + e.ci_low));
        prop_assert!((s.ci_high - scale * e.ci_high).abs() <= 1e-12 * (1.0 + e.ci_high));
    }
}
