//! LLCEM sampling against the model's own exact marginals (chi-square tests that can fail), the
//! reference statistic P(hmd < 500 ft, vmd < 100 ft), reproducibility at any thread count, and
//! `llcem-close`'s importance weights.

use std::path::PathBuf;

use casx_encounters::units::FT_PER_NM;
use casx_encounters::{
    BayesNetModel, CloseProposal, Encounter, EncounterGenerator, LlcemGenerator, LlcemModel,
    NoObserver, SampleStats, generate_range,
};

fn model_file() -> Option<PathBuf> {
    casx_testutil::encounter_model_dir().map(|d| d.join("cor_v1.txt"))
}

fn llcem() -> Option<LlcemModel> {
    let path = model_file()?;
    Some(LlcemModel::new(BayesNetModel::from_file(&path).unwrap()).unwrap())
}

fn generate(generator: &LlcemGenerator, seed: u64, n: u64) -> (Vec<Encounter>, SampleStats) {
    let mut out = Vec::with_capacity(n as usize);
    let stats = generate_range(generator, seed, 0, n, &NoObserver, |e| {
        out.push(e);
        Ok(())
    })
    .unwrap();
    (out, stats)
}

/// Regularized upper incomplete gamma Q(a, x) (Numerical Recipes: series below a + 1, continued
/// fraction above), for the chi-square survival function Q(df/2, x/2).
fn gamma_q(a: f64, x: f64) -> f64 {
    let ln_gamma_a = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - ln_gamma_a).exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (-x + a * x.ln() - ln_gamma_a).exp() * h
    }
}

/// Lanczos approximation (g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

fn chi_square_p_value(observed: &[u64], expected_probabilities: &[f64]) -> (f64, usize) {
    let n: u64 = observed.iter().sum();
    let mut stat = 0.0;
    let mut df = 0usize;
    for (&o, &p) in observed.iter().zip(expected_probabilities) {
        let e = p * n as f64;
        if e > 0.0 {
            stat += (o as f64 - e).powi(2) / e;
            df += 1;
        } else {
            assert_eq!(o, 0, "a bin of probability 0 was sampled");
        }
    }
    let df = df - 1;
    (gamma_q(df as f64 / 2.0, stat / 2.0), df)
}

#[test]
fn chi_square_helper_known_values() {
    // Chi-square critical values: P(X > 9.488) = 0.05 at 4 df; P(X > 27.877) = 0.001 at 9 df;
    // P(X > 3.841) = 0.05 at 1 df.
    assert!((gamma_q(2.0, 9.488 / 2.0) - 0.05).abs() < 1e-4);
    assert!((gamma_q(4.5, 27.877 / 2.0) - 0.001).abs() < 1e-5);
    assert!((gamma_q(0.5, 3.841 / 2.0) - 0.05).abs() < 1e-4);
}

#[test]
fn exact_reference_statistics_of_cor_v1() {
    let Some(m) = llcem() else { return };
    let (hmd, vmd, layer) = (m.hmd_variable(), m.vmd_variable(), m.layer_variable());
    // FORMULATION 9.2: exact enumeration with all-zero columns drawn uniformly gives 0.00244.
    let p = m
        .model()
        .exact_event_probability(&[(hmd, vec![0]), (vmd, vec![0])]);
    assert!((p - 0.00244).abs() < 5e-6, "{p}");
    // L marginals from the counts 194779, 164300, 27406, 2608, 3984 of 393077.
    let counts = [194_779.0, 164_300.0, 27_406.0, 2_608.0, 3_984.0];
    for (bin, c) in counts.iter().enumerate() {
        let p = m.model().exact_event_probability(&[(layer, vec![bin])]);
        assert!((p - c / 393_077.0).abs() < 1e-12, "L bin {bin}: {p}");
    }
}

#[test]
fn samples_match_the_models_marginals_and_are_thread_independent() {
    let Some(m) = llcem() else { return };
    let model = m.model().clone();
    let (hmd, vmd, layer, beta) = (
        m.hmd_variable(),
        m.vmd_variable(),
        m.layer_variable(),
        m.variable(3),
    );
    let generator = LlcemGenerator::new(m);
    let n = 100_000u64;
    let (encounters, stats) = generate(&generator, 2024, n);

    // Chi-square of the sampled bins against the exact marginals, at p = 0.001 (fixed seed).
    // Bins are recovered from the variables (L: 1-based index; hmd in NM, vmd in ft, beta in deg).
    let bin_of = |edges: &[f64], v: f64| {
        edges
            .windows(2)
            .position(|w| v >= w[0] && v <= w[1])
            .unwrap()
    };
    for (var, slot, name) in [
        (layer, 1, "L"),
        (hmd, 14, "hmd"),
        (vmd, 15, "vmd"),
        (beta, 3, "beta"),
    ] {
        let bins = model.bin_count(var);
        let mut observed = vec![0u64; bins];
        for e in &encounters {
            let v = e.variables[slot];
            let b = match model.boundaries(var) {
                None => v as usize - 1,
                Some(edges) => bin_of(edges, v),
            };
            observed[b] += 1;
        }
        let expected: Vec<f64> = (0..bins)
            .map(|b| model.exact_event_probability(&[(var, vec![b])]))
            .collect();
        let (p, df) = chi_square_p_value(&observed, &expected);
        eprintln!("chi-square {name}: p = {p:.4} ({df} df), observed {observed:?}");
        assert!(
            p > 0.001,
            "{name}: p = {p}, observed {observed:?}, expected {expected:?}"
        );
    }

    // The reference statistic: P(hmd < 500 ft and vmd < 100 ft) = 0.00244, sd of the estimate
    // sqrt(p (1 - p) / n) = 1.56e-4: within 4 sd.
    let close = encounters
        .iter()
        .filter(|e| e.nominal.hmd_ft < 500.0 && e.nominal.vmd_ft < 100.0)
        .count() as f64
        / n as f64;
    eprintln!("P(hmd < 500 ft, vmd < 100 ft) = {close:.5} from {n} samples; {stats:?}");
    assert!((close - 0.00244).abs() < 4.0 * 1.56e-4, "{close}");
    // About 0.1% of initial samples meet an all-zero column (FORMULATION 9.1); transitions add a few.
    assert!(
        stats.all_zero_columns > 20 && stats.all_zero_columns < 1000,
        "{stats:?}"
    );

    // The nominal geometry is what the sample asked for.
    for e in encounters.iter().take(2000) {
        assert!(
            (e.nominal.hmd_ft - e.variables[14] * FT_PER_NM).abs() < 1e-6,
            "{e:?}"
        );
        assert!((e.nominal.vmd_ft - e.variables[15]).abs() < 1e-6);
        let rel = (-e.variables[3]).to_radians();
        let d = (e.nominal.rel_heading_rad - rel).rem_euclid(std::f64::consts::TAU);
        assert!(
            !(1e-9..=std::f64::consts::TAU - 1e-9).contains(&d),
            "{} vs {}",
            e.nominal.rel_heading_rad,
            rel
        );
        assert_eq!(e.weight, 1.0);
        let own = e.own.states()[e.nominal.tca_s as usize];
        assert!(own.x_ft.abs() < 1e-6 && own.y_ft.abs() < 1e-6 && own.heading_rad.abs() < 1e-9);
    }

    // Bitwise identical at 1, 2 and 8 threads, and encounter i alone equals encounter i of the set.
    let first = &encounters[..3000];
    for threads in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let again = pool.install(|| generate(&generator, 2024, 3000).0);
        assert!(again == first, "{threads} threads");
    }
    let mut s = SampleStats::default();
    assert_eq!(generator.generate(2024, 1234, &mut s), encounters[1234]);
}

#[test]
fn llcem_close_weights_reproduce_direct_sampling() {
    let Some(m) = llcem() else { return };
    let exact = m
        .model()
        .exact_event_probability(&[(m.hmd_variable(), vec![0]), (m.vmd_variable(), vec![0])]);
    let exact_layer1 = m
        .model()
        .exact_event_probability(&[(m.layer_variable(), vec![0])]);
    let exact_hmd_far = m
        .model()
        .exact_event_probability(&[(m.hmd_variable(), vec![3])]);
    let close = LlcemGenerator::close(m.clone(), CloseProposal::default()).unwrap();
    let n = 40_000u64;
    let (encounters, _) = generate(&close, 99, n);
    let w_sum: f64 = encounters.iter().map(|e| e.weight).sum();
    let weighted = |f: &dyn Fn(&Encounter) -> bool| {
        encounters
            .iter()
            .filter(|e| f(e))
            .map(|e| e.weight)
            .sum::<f64>()
            / n as f64
    };
    let nmac = |e: &Encounter| e.nominal.hmd_ft < 500.0 && e.nominal.vmd_ft < 100.0;
    let p_nmac = weighted(&nmac);
    let raw_fraction = encounters.iter().filter(|e| nmac(e)).count() as f64 / n as f64;
    let max_w = encounters.iter().map(|e| e.weight).fold(0.0, f64::max);
    // Standard error of the weighted estimate from the sample itself.
    let var = encounters
        .iter()
        .map(|e| {
            let x = if nmac(e) { e.weight } else { 0.0 };
            (x - p_nmac).powi(2)
        })
        .sum::<f64>()
        / (n as f64 - 1.0);
    let se = (var / n as f64).sqrt();
    eprintln!(
        "llcem-close: mean weight {:.4}, max {max_w:.3}, raw NMAC-at-TCA fraction {raw_fraction:.4}, \
         weighted {p_nmac:.5} +- {se:.5} (exact {exact:.5})",
        w_sum / n as f64
    );
    // E_q[w] = 1; weights bounded by 1 / (1 - 0.5)^2 = 4.
    assert!((w_sum / n as f64 - 1.0).abs() < 0.02);
    assert!(max_w <= 4.0 + 1e-12);
    assert!(
        raw_fraction > 0.05,
        "the proposal concentrates on close encounters"
    );
    assert!(
        (p_nmac - exact).abs() < 4.0 * se,
        "{p_nmac} vs {exact} (se {se})"
    );
    // The importance-sampled estimate is far more precise than direct sampling with the same n
    // (direct: sd = sqrt(p / n) = 2.5e-4).
    assert!(se < 0.5 * (exact / n as f64).sqrt());
    // Statistics of variables the proposal does not touch directly are unbiased too.
    let p_l1 = weighted(&|e: &Encounter| e.variables[1] == 1.0);
    assert!(
        (p_l1 - exact_layer1).abs() < 0.015,
        "{p_l1} vs {exact_layer1}"
    );
    let p_far = weighted(&|e: &Encounter| e.variables[14] > 1.0);
    assert!(
        (p_far - exact_hmd_far).abs() < 0.02,
        "{p_far} vs {exact_hmd_far}"
    );

    // And they agree with direct sampling.
    let direct = LlcemGenerator::new(m);
    let (direct_set, _) = generate(&direct, 99, n);
    let direct_l1 = direct_set.iter().filter(|e| e.variables[1] == 1.0).count() as f64 / n as f64;
    assert!(
        (p_l1 - direct_l1).abs() < 0.02,
        "{p_l1} vs direct {direct_l1}"
    );
    let direct_vmd = direct_set.iter().map(|e| e.nominal.vmd_ft).sum::<f64>() / n as f64;
    let weighted_vmd = encounters
        .iter()
        .map(|e| e.weight * e.nominal.vmd_ft)
        .sum::<f64>()
        / n as f64;
    assert!(
        (direct_vmd - weighted_vmd).abs() / direct_vmd < 0.05,
        "{weighted_vmd} vs {direct_vmd}"
    );
}
