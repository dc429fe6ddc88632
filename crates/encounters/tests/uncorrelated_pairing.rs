//! MIT LL's importance-sampling pairing of uncorrelated tracks (`uncor`, FORMULATION 9.3): each
//! step's distribution and weight against known answers, the generator's geometry and weights,
//! its weighted statistics against a direct (no importance sampling) reference sampler, and
//! reproducibility at any thread count.

use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

use casx_dynamics::AircraftKind;
use casx_encounters::pairing::{
    HmdProposal, VmdRejection, elliptic_e, relative_speed, relative_speed_heading_integral,
    sample_flux_heading,
};
use casx_encounters::units::FT_PER_NM;
use casx_encounters::{
    BayesNetModel, Encounter, EncounterGenerator, FIXED_WING_ALTITUDE_LAYERS_FT, NoObserver,
    PairedTrackSource, PairingConfig, SampleStats, UNCOR_VARIABLE_NAMES, UncorrelatedPairs,
    generate_range, place_pair, stream_rng,
};
use rand::Rng;

const DH: usize = 5;
const HMD: usize = 6;

fn var(name: &str) -> usize {
    UNCOR_VARIABLE_NAMES
        .iter()
        .position(|n| *n == name)
        .unwrap()
}

fn model(file: &str) -> Option<BayesNetModel> {
    let path: PathBuf = casx_testutil::encounter_model_dir()?.join(file);
    Some(BayesNetModel::from_file(&path).unwrap())
}

fn fixed_wing(config: PairingConfig) -> Option<UncorrelatedPairs> {
    let m = model("uncor_1200code_v2p1.txt")?;
    let layers = Some(FIXED_WING_ALTITUDE_LAYERS_FT.to_vec());
    let own = PairedTrackSource::new(m.clone(), AircraftKind::FixedWing, layers.clone()).unwrap();
    let intruder = PairedTrackSource::new(m, AircraftKind::FixedWing, layers).unwrap();
    Some(UncorrelatedPairs::new("uncor", own, intruder, config).unwrap())
}

/// A short configuration: cheap tracks, and the start-separation rejection is active (at 30 s
/// to TCA many slow pairs start within 1.5 NM), so the reference comparison covers it too.
fn short_config() -> PairingConfig {
    PairingConfig {
        tca_s: 30,
        steps: 40,
        ..PairingConfig::default()
    }
}

fn generate(generator: &UncorrelatedPairs, seed: u64, n: u64) -> (Vec<Encounter>, SampleStats) {
    let mut out = Vec::with_capacity(n as usize);
    let stats = generate_range(generator, seed, 0, n, &NoObserver, |e| {
        out.push(e);
        Ok(())
    })
    .unwrap();
    (out, stats)
}

/// Self-normalised weighted frequency of `event` and its delta-method standard error.
fn weighted_frequency(encounters: &[Encounter], event: &dyn Fn(&Encounter) -> bool) -> (f64, f64) {
    let total: f64 = encounters.iter().map(|e| e.weight).sum();
    let p = encounters
        .iter()
        .filter(|e| event(e))
        .map(|e| e.weight)
        .sum::<f64>()
        / total;
    let var = encounters
        .iter()
        .map(|e| {
            let x = if event(e) { 1.0 } else { 0.0 };
            (e.weight * (x - p)).powi(2)
        })
        .sum::<f64>()
        / (total * total);
    (p, var.sqrt())
}

#[test]
fn vmd_rejection_keeps_each_bin_at_its_mass_and_the_weights_restore_the_input() {
    let vmd = VmdRejection::default();
    assert_eq!(
        vmd.bin_acceptance(),
        &[0.5, 1.0 / 1.5, 1.0, 1.0, 1.0 / 1.5, 0.5]
    );
    assert_eq!(vmd.bin(-1500.0), Some(0));
    assert_eq!(vmd.bin(0.0), Some(3));
    assert_eq!(vmd.bin(-0.1), Some(2));
    assert_eq!(vmd.bin(1500.0), None);
    assert_eq!(vmd.bin(-1500.1), None);
    assert_eq!(vmd.acceptance(f64::NAN), 0.0);
    // Candidates uniform on [-2000, 2000] ft: in bin b a fraction a_b = mass_b / max is kept
    // (binomial, 5 sd); nothing outside the edges; and sum(w) per bin / candidates per unit
    // width is flat: the weighted density is the input's (uniform) on [-1500, 1500].
    let n = 400_000u64;
    let mut rng = stream_rng(1, 0, 77);
    let bins = vmd.bin_acceptance().len();
    let (mut candidates, mut kept, mut weight_sum, mut weight_sq) = (
        vec![0u64; bins],
        vec![0u64; bins],
        vec![0.0; bins],
        vec![0.0; bins],
    );
    let mut kept_outside = 0;
    for _ in 0..n {
        let dh = -2000.0 + 4000.0 * rng.random::<f64>();
        let bin = vmd.bin(dh);
        if let Some(b) = bin {
            candidates[b] += 1;
        }
        if let Some(w) = vmd.accept(dh, &mut rng) {
            match bin {
                Some(b) => {
                    kept[b] += 1;
                    weight_sum[b] += w;
                    weight_sq[b] += w * w;
                }
                None => kept_outside += 1,
            }
        }
    }
    assert_eq!(kept_outside, 0);
    let edges = vmd.edges_ft();
    for b in 0..bins {
        let a = vmd.bin_acceptance()[b];
        let frequency = kept[b] as f64 / candidates[b] as f64;
        let sd = (a * (1.0 - a) / candidates[b] as f64).sqrt();
        assert!(
            (frequency - a).abs() <= 5.0 * sd + 1e-12,
            "bin {b}: kept {frequency} of candidates, expected {a}"
        );
        // Weighted density (per ft, per candidate) = 1 / 4000 in every bin.
        let width = edges[b + 1] - edges[b];
        let density = weight_sum[b] / (n as f64 * width);
        let se = (weight_sq[b] / n as f64 - (weight_sum[b] / n as f64).powi(2)).sqrt()
            / (n as f64).sqrt()
            / width;
        assert!(
            (density - 1.0 / 4000.0).abs() < 5.0 * se,
            "bin {b}: weighted density {density} vs {} (se {se})",
            1.0 / 4000.0
        );
    }
}

#[test]
fn hmd_weighted_density_is_uniform_on_the_target_support() {
    for max_hmd in [18_240.0, 10_000.0] {
        let proposal = HmdProposal::new(
            vec![0.0, 500.0, 1500.0, 18_240.0],
            vec![1.0, 1.0 / 1.25, 1.0 / 1.5],
            max_hmd,
        )
        .unwrap();
        // The proposal is a density: integral 1 (midpoint rule on a fine grid).
        let m = 200_000;
        let integral: f64 = (0..m)
            .map(|k| {
                let x = -max_hmd + 2.0 * max_hmd * (k as f64 + 0.5) / m as f64;
                proposal.density(x)
            })
            .sum::<f64>()
            * 2.0
            * max_hmd
            / m as f64;
        // (Cells straddling the bin edges make the midpoint rule off by ~1e-6.)
        assert!((integral - 1.0).abs() < 1e-5, "{max_hmd}: {integral}");
        // Weighted histogram over 40 equal bins of the target's support: each holds 1/40 of the
        // weight (5 se), and nothing falls outside the support.
        let n = 400_000u64;
        let mut rng = stream_rng(2, 0, 78);
        let nbins = 40;
        let (mut w, mut w2) = (vec![0.0; nbins], vec![0.0; nbins]);
        let mut inner = 0u64;
        for _ in 0..n {
            let hmd = proposal.sample(&mut rng);
            assert!(hmd.abs() <= max_hmd, "{hmd}");
            inner += u64::from(hmd.abs() < 500.0);
            let b = (((hmd + max_hmd) / (2.0 * max_hmd)) * nbins as f64) as usize;
            let weight = proposal.weight(hmd);
            w[b.min(nbins - 1)] += weight;
            w2[b.min(nbins - 1)] += weight * weight;
        }
        for b in 0..nbins {
            let mass = w[b] / n as f64;
            let se = ((w2[b] / n as f64 - mass * mass) / n as f64).sqrt();
            assert!(
                (mass - 1.0 / nbins as f64).abs() < 5.0 * se,
                "{max_hmd}: bin {b}: weighted mass {mass} (se {se})"
            );
        }
        // The proposal concentrates on small HMDs: P_q(|hmd| < 500) = 1 / (1 + 0.8 + 2/3 x
        // share of the outer bin inside the support).
        let outer_share = (max_hmd - 1500.0) / (18_240.0 - 1500.0);
        let expected = 1.0 / (1.0 + 0.8 + outer_share / 1.5);
        let frequency = inner as f64 / n as f64;
        assert!(
            (frequency - expected).abs() < 5.0 * (expected * (1.0 - expected) / n as f64).sqrt(),
            "{frequency} vs {expected}"
        );
        assert!((proposal.weight(100.0) - 0.5 / max_hmd / proposal.density(100.0)).abs() < 1e-15);
    }
    // The target's support must lie within the proposal's.
    assert!(
        HmdProposal::new(vec![0.0, 500.0, 18_240.0], vec![1.0, 1.0], 10.0 * FT_PER_NM).is_err()
    );
    assert!(VmdRejection::new(vec![-1.0, 1.0], vec![0.0]).is_err());
}

#[test]
fn heading_integral_and_flux_heading_distribution() {
    for (v1, v2, dh) in [
        (200.0, 150.0, 0.0),
        (300.0, 50.0, 20.0),
        (120.0, 120.0, -5.0),
    ] {
        let exact = relative_speed_heading_integral(v1, v2, dh);
        // Monte-Carlo mean of |v_rel| over uniform headings = integral / 2 pi.
        let n = 200_000;
        let mut rng = stream_rng(3, 0, 79);
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let v = relative_speed(v1, v2, dh, rng.random::<f64>() * TAU);
            s += v;
            s2 += v * v;
        }
        let mean = s / n as f64;
        let se = ((s2 / n as f64 - mean * mean) / n as f64).sqrt();
        assert!(
            (mean - exact / TAU).abs() < 5.0 * se,
            "{v1} {v2} {dh}: MC {mean} vs {} (se {se})",
            exact / TAU
        );
        // LL's MATLAB passes sqrt(m) as the parameter: FORMULATION 9.3 gives -1.2% for 200/150
        // and -8.4% for 300/50 with dh 20.
        let s_ = (v1 + v2) * (v1 + v2) + dh * dh;
        let ll = 4.0 * s_.sqrt() * elliptic_e((4.0 * v1 * v2 / s_).sqrt());
        let low = 1.0 - ll / exact;
        match (v1, v2) {
            (200.0, 150.0) => assert!((low - 0.012).abs() < 0.001, "{low}"),
            (300.0, 50.0) => assert!((low - 0.084).abs() < 0.001, "{low}"),
            _ => assert!(low >= 0.0, "{low}"),
        }
        // Accepted headings have density |v_rel| / integral: E[1 / |v_rel|] = 2 pi / integral,
        // and the 12 sectors of 30 deg hold their exact share (5 sd).
        let mut sectors = [0u64; 12];
        let (mut inv, mut inv2) = (0.0, 0.0);
        for _ in 0..n {
            let (psi, draws) = sample_flux_heading(&mut rng, v1, v2, dh);
            assert!(draws >= 1 && (-PI..PI).contains(&psi));
            let x = 1.0 / relative_speed(v1, v2, dh, psi);
            inv += x;
            inv2 += x * x;
            sectors[(((psi + PI) / TAU * 12.0) as usize).min(11)] += 1;
        }
        let mean_inv = inv / n as f64;
        let se = ((inv2 / n as f64 - mean_inv * mean_inv) / n as f64).sqrt();
        assert!((mean_inv - TAU / exact).abs() < 5.0 * se, "{mean_inv}");
        for (k, &count) in sectors.iter().enumerate() {
            let q = 10_000;
            let share: f64 = (0..q)
                .map(|j| {
                    let psi = -PI + (k as f64 + (j as f64 + 0.5) / q as f64) * TAU / 12.0;
                    relative_speed(v1, v2, dh, psi)
                })
                .sum::<f64>()
                * (TAU / 12.0 / q as f64)
                / exact;
            let sd = (share * (1.0 - share) / n as f64).sqrt();
            let f = count as f64 / n as f64;
            assert!((f - share).abs() < 5.0 * sd, "sector {k}: {f} vs {share}");
        }
    }
}

#[test]
fn pairs_have_the_drawn_geometry_and_the_documented_weight() {
    let Some(generator) = fixed_wing(PairingConfig::default()) else {
        return;
    };
    let c = generator.config().clone();
    let (encounters, stats) = generate(&generator, 11, 2000);
    let mut pair_draws = 0.0;
    for e in &encounters {
        let v = &e.variables;
        // Geometry at TCA: the drawn HMD and the natural relative altitude, to 1 ft.
        assert!((e.nominal.hmd_ft - v[HMD].abs()).abs() < 1.0, "{e:?}");
        assert!((e.nominal.vmd_ft - v[DH].abs()).abs() < 1.0, "{e:?}");
        assert!(v[DH] >= -1500.0 && v[DH] < 1500.0);
        assert!(v[HMD].abs() <= c.max_hmd_ft);
        assert_eq!(e.nominal.tca_s, c.tca_s as f64);
        let own = e.own.states();
        let intruder = e.intruder.states();
        assert_eq!(own.len(), c.steps + 1);
        // No kept pair starts too close.
        let (a, b) = (own[0], intruder[0]);
        assert!(
            (b.h_ft - a.h_ft).abs() >= c.min_start_dh_ft
                || (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft) >= c.min_start_range_ft,
            "{e:?}"
        );
        // The intruder is perpendicular to the relative velocity at TCA, on the side of the sign.
        let (o, i) = (own[c.tca_s], intruder[c.tca_s]);
        let (rx, ry) = (i.x_ft - o.x_ft, i.y_ft - o.y_ft);
        let (vx, vy) = (
            i.ground_speed_fps * i.heading_rad.cos() - o.ground_speed_fps * o.heading_rad.cos(),
            i.ground_speed_fps * i.heading_rad.sin() - o.ground_speed_fps * o.heading_rad.sin(),
        );
        let vnorm = vx.hypot(vy);
        if vnorm > 1.0 {
            assert!((rx * vx + ry * vy).abs() / vnorm < 1e-3 * (1.0 + v[HMD].abs()));
            assert!((vx * ry - vy * rx) / vnorm * v[HMD].signum() >= -1e-6);
        }
        // The weight, recomputed from the encounter's own speeds and vertical rates at TCA.
        let integral = relative_speed_heading_integral(
            o.ground_speed_fps,
            i.ground_speed_fps,
            i.vertical_rate_fps - o.vertical_rate_fps,
        );
        let expected = integral
            * generator.hmd_proposal().weight(v[HMD])
            * (1.0 / generator.vmd_rejection().acceptance(v[DH]));
        assert!(
            (e.weight - expected).abs() <= 1e-9 * expected,
            "{} vs {expected}",
            e.weight
        );
        assert!(e.weight > 0.0 && e.weight.is_finite());
        pair_draws += v[var("pair_draws")];
    }
    // Rejections are counted: every pair draw but the kept one, plus heading retries and low
    // tracks, so at least the pair rejections.
    let pair_rejections = pair_draws as u64 - encounters.len() as u64;
    eprintln!(
        "uncor: {:.2} pair draws per encounter, stats {stats:?}",
        pair_draws / encounters.len() as f64
    );
    assert!(stats.rejections >= pair_rejections && pair_rejections > 0);
}

#[derive(Debug, Clone, Copy)]
struct ReferencePair {
    dh: f64,
    hmd: f64,
    own_speed: f64,
    relative_speed: f64,
}

/// Direct sampling of the target the weighted set stands for, without importance sampling: two
/// independent tracks, kept when `-1500 <= dh < 1500` at TCA; a uniform relative heading and
/// the whole candidate kept with probability `|v_rel| / V` (V a global bound, so speed pairs are
/// kept in proportion to their flux); HMD uniform on the target; pairs that start too close
/// rejected. Any rejection restarts from new tracks.
fn reference_pairs(generator: &UncorrelatedPairs, seed: u64, n: u64) -> Vec<ReferencePair> {
    const V_BOUND: f64 = 1100.0;
    let c = generator.config();
    let mut stats = SampleStats::default();
    (0..n)
        .map(|k| {
            let mut own_rng = stream_rng(seed, k, 101);
            let mut intruder_rng = stream_rng(seed, k, 102);
            let mut rng = stream_rng(seed, k, 103);
            loop {
                let own = generator
                    .own_source()
                    .sample(&mut own_rng, c.steps, &mut stats);
                let intruder =
                    generator
                        .intruder_source()
                        .sample(&mut intruder_rng, c.steps, &mut stats);
                let o = own.states()[c.tca_s];
                let i = intruder.states()[c.tca_s];
                let dh = i.h_ft - o.h_ft;
                if !(-1500.0..1500.0).contains(&dh) {
                    continue;
                }
                let psi = (rng.random::<f64>() - 0.5) * TAU;
                let v_rel = relative_speed(
                    o.ground_speed_fps,
                    i.ground_speed_fps,
                    i.vertical_rate_fps - o.vertical_rate_fps,
                    psi,
                );
                assert!(v_rel <= V_BOUND, "relative speed {v_rel} above the bound");
                if rng.random::<f64>() * V_BOUND > v_rel {
                    continue;
                }
                let hmd = (2.0 * rng.random::<f64>() - 1.0) * c.max_hmd_ft;
                let placed = place_pair(&own, intruder, c.tca_s, psi, hmd);
                let (a, b) = (own.initial, placed.initial);
                if (b.h_ft - a.h_ft).abs() < c.min_start_dh_ft
                    && (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft) < c.min_start_range_ft
                {
                    continue;
                }
                let horizontal = relative_speed(o.ground_speed_fps, i.ground_speed_fps, 0.0, psi);
                return ReferencePair {
                    dh,
                    hmd,
                    own_speed: o.ground_speed_fps,
                    relative_speed: horizontal,
                };
            }
        })
        .collect()
}

/// An event on (dh at TCA, signed hmd, ownship speed at TCA, horizontal relative speed at TCA).
type Event = fn(f64, f64, f64, f64) -> bool;

fn holds(e: &Encounter, event: Event) -> bool {
    let tca = e.nominal.tca_s as usize;
    let (o, i) = (e.own.states()[tca], e.intruder.states()[tca]);
    let vr = relative_speed(
        o.ground_speed_fps,
        i.ground_speed_fps,
        0.0,
        e.nominal.rel_heading_rad,
    );
    event(e.variables[DH], e.variables[HMD], o.ground_speed_fps, vr)
}

#[test]
fn importance_weights_reproduce_direct_sampling() {
    let Some(generator) = fixed_wing(short_config()) else {
        return;
    };
    let n_ref = 60_000u64;
    let n_is = 30_000u64;
    let reference = reference_pairs(&generator, 5, n_ref);
    let (encounters, stats) = generate(&generator, 6, n_is);
    eprintln!("uncor (short): {stats:?} for {n_is} encounters");
    // Events: NMAC-like (|dh| < 100, |hmd| < 500), close (|dh| < 500, |hmd| < 1500), the outer
    // VMD bins (w_vmd = 2), fast closure (horizontal |v_rel| > 300 ft/s: the flux weight), a
    // slow ownship (< 150 ft/s) and the left side (hmd > 0, a symmetry check).
    let events: [(&str, Event); 6] = [
        ("nmac", |dh, hmd, _, _| {
            dh.abs() < 100.0 && hmd.abs() < 500.0
        }),
        ("close", |dh, hmd, _, _| {
            dh.abs() < 500.0 && hmd.abs() < 1500.0
        }),
        ("outer vmd", |dh, _, _, _| dh.abs() >= 500.0),
        ("fast closure", |_, _, _, vr| vr > 300.0),
        ("slow ownship", |_, _, v1, _| v1 < 150.0),
        ("left", |_, hmd, _, _| hmd > 0.0),
    ];
    for (name, event) in events {
        let hits = reference
            .iter()
            .filter(|r| event(r.dh, r.hmd, r.own_speed, r.relative_speed))
            .count() as f64;
        let p_ref = hits / n_ref as f64;
        let se_ref = (p_ref * (1.0 - p_ref) / n_ref as f64).sqrt();
        let (p_is, se_is) = weighted_frequency(&encounters, &|e: &Encounter| holds(e, event));
        let raw = encounters.iter().filter(|e| holds(e, event)).count() as f64 / n_is as f64;
        let z = (p_is - p_ref) / (se_is * se_is + se_ref * se_ref).sqrt();
        eprintln!(
            "{name:>13}: weighted {p_is:.5} +- {se_is:.5}, direct {p_ref:.5} +- {se_ref:.5} \
             (z {z:+.2}), unweighted {raw:.5}"
        );
        assert!(z.abs() < 4.0, "{name}: {p_is} vs {p_ref} (z = {z})");
    }
    // Power check: without the heading integral in the weight, the flux-weighting of speed pairs
    // is lost and the speed events move away from direct sampling (the comparison can fail).
    let heading_integral = var("heading_integral_fps");
    let unfluxed: Vec<Encounter> = encounters
        .iter()
        .map(|e| Encounter {
            weight: e.weight / e.variables[heading_integral],
            ..e.clone()
        })
        .collect();
    for (name, event) in [&events[3], &events[4]] {
        let hits = reference
            .iter()
            .filter(|r| event(r.dh, r.hmd, r.own_speed, r.relative_speed))
            .count() as f64;
        let p_ref = hits / n_ref as f64;
        let se_ref = (p_ref * (1.0 - p_ref) / n_ref as f64).sqrt();
        let (p, se) = weighted_frequency(&unfluxed, &|e: &Encounter| holds(e, *event));
        let z = (p - p_ref) / (se * se + se_ref * se_ref).sqrt();
        eprintln!("{name:>13} without the heading integral: {p:.5} (z {z:+.2})");
        assert!(
            z.abs() > 6.0,
            "{name}: z = {z} without the heading integral"
        );
    }
    // The weighted relative-altitude histogram over the VMD bins is the direct one (the
    // rejection's weights restore the natural distribution), chi-square-like per bin (4 sd).
    let edges = generator.vmd_rejection().edges_ft().to_vec();
    for b in 0..edges.len() - 1 {
        let in_bin = |dh: f64| dh >= edges[b] && dh < edges[b + 1];
        let p_ref = reference.iter().filter(|r| in_bin(r.dh)).count() as f64 / n_ref as f64;
        let se_ref = (p_ref * (1.0 - p_ref) / n_ref as f64).sqrt();
        let (p_is, se_is) = weighted_frequency(&encounters, &|e| in_bin(e.variables[DH]));
        let z = (p_is - p_ref) / (se_is * se_is + se_ref * se_ref).sqrt();
        assert!(z.abs() < 4.0, "VMD bin {b}: {p_is} vs {p_ref} (z = {z})");
    }
    // NMAC-like pairs are over-represented (what the proposal is for): >= 5x the direct rate.
    let raw_nmac = encounters
        .iter()
        .filter(|e| e.variables[DH].abs() < 100.0 && e.variables[HMD].abs() < 500.0)
        .count() as f64
        / n_is as f64;
    let ref_nmac = reference
        .iter()
        .filter(|r| r.dh.abs() < 100.0 && r.hmd.abs() < 500.0)
        .count() as f64
        / n_ref as f64;
    assert!(raw_nmac > 5.0 * ref_nmac, "{raw_nmac} vs {ref_nmac}");
}

#[test]
fn reproducible_from_seed_and_index_at_any_thread_count() {
    let Some(generator) = fixed_wing(short_config()) else {
        return;
    };
    let (all, _) = generate(&generator, 2026, 600);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let again = pool.install(|| generate(&generator, 2026, 600).0);
        assert!(again == all, "{threads} threads");
        // A shard starting elsewhere holds the same encounters.
        let mut shard = Vec::new();
        pool.install(|| {
            generate_range(&generator, 2026, 250, 100, &NoObserver, |e| {
                shard.push(e);
                Ok(())
            })
        })
        .unwrap();
        assert!(shard[..] == all[250..350]);
    }
    let mut s = SampleStats::default();
    let one = generator.generate(2026, 417, &mut s);
    assert_eq!(one, all[417]);
    assert_eq!(one.weight.to_bits(), all[417].weight.to_bits());
    assert_ne!(generator.generate(2027, 417, &mut s), all[417]);
}

#[test]
fn rotorcraft_pairs_fly_the_rotorcraft_model() {
    let Some(m) = model("uncor_1200only_rotorcraft_v1p2.txt") else {
        return;
    };
    let own = PairedTrackSource::new(m.clone(), AircraftKind::Rotorcraft, None).unwrap();
    let intruder = PairedTrackSource::new(m.clone(), AircraftKind::Rotorcraft, None).unwrap();
    let generator =
        UncorrelatedPairs::new("uncor-rotorcraft", own, intruder, short_config()).unwrap();
    let (encounters, _) = generate(&generator, 3, 300);
    for e in &encounters {
        assert_eq!(e.own.kind, AircraftKind::Rotorcraft);
        assert_eq!(e.intruder.kind, AircraftKind::Rotorcraft);
        assert!(e.weight.is_finite() && e.weight >= 0.0);
        assert!((e.nominal.hmd_ft - e.variables[HMD].abs()).abs() < 1.0);
        // The model's layers: 50..5000 ft at the start.
        assert!(e.own.initial.h_ft >= 50.0 && e.own.initial.h_ft <= 5000.0);
    }
    // Layers that do not match the model's `L` are refused.
    assert!(PairedTrackSource::new(m, AircraftKind::Rotorcraft, Some(vec![0.0, 1.0])).is_err());
}

/// A configuration that keeps no pair is refused when the generator is built, with the reasons,
/// instead of looping for ever in `generate`.
#[test]
fn a_configuration_that_keeps_nothing_is_refused() {
    let Some(m) = model("uncor_1200code_v2p1.txt") else {
        return;
    };
    let layers = Some(FIXED_WING_ALTITUDE_LAYERS_FT.to_vec());
    let own = PairedTrackSource::new(m.clone(), AircraftKind::FixedWing, layers.clone()).unwrap();
    let intruder = PairedTrackSource::new(m, AircraftKind::FixedWing, layers).unwrap();
    // Every pair "starts too close".
    let config = PairingConfig {
        min_start_dh_ft: 1e12,
        min_start_range_ft: 1e12,
        ..short_config()
    };
    let err = UncorrelatedPairs::new("uncor", own.clone(), intruder.clone(), config)
        .expect_err("a configuration that keeps nothing must be refused")
        .to_string();
    assert!(
        err.contains("kept none of 2000 candidate pairs")
            && err.contains("(0 without a track above 50 ft")
            && err.contains("starting too close")
            && !err.contains(", 0 starting too close"),
        "{err}"
    );
    // The default keeps pairs.
    assert!(UncorrelatedPairs::new("uncor", own.clone(), intruder, short_config()).is_ok());
    // Altitude layers no track fits (all below ground) run out of track draws quickly.
    let m = model("uncor_1200code_v2p1.txt").unwrap();
    let underground: Vec<f64> = FIXED_WING_ALTITUDE_LAYERS_FT
        .iter()
        .map(|e| e - 100_000.0)
        .collect();
    let low = PairedTrackSource::new(m, AircraftKind::FixedWing, Some(underground)).unwrap();
    let err = UncorrelatedPairs::new("uncor", own, low, short_config())
        .expect_err("layers no track fits must be refused")
        .to_string();
    assert!(
        err.contains("kept none of") && !err.contains("(0 without a track"),
        "{err}"
    );
}
