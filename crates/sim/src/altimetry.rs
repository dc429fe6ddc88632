//! Altimetry error (FORMULATION section 10: ICAO Annex 10 Vol IV 4.4.2.4 as coded in MIT LL's
//! DEGAS): a zero-mean Laplace bias per aircraft per encounter, and the exact P(NMAC) of an
//! encounter given its horizontal and vertical miss distances, from the closed-form distribution
//! of the difference of two independent Laplace errors.

use rand::Rng;

/// The NMAC horizontal radius (ft).
pub const NMAC_HORIZONTAL_FT: f64 = 500.0;
/// The NMAC vertical half-height (ft).
pub const NMAC_VERTICAL_FT: f64 = 100.0;

/// One altitude layer of the altimetry-error table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltimetryLayer {
    /// Upper edge of the layer (ft, exclusive); the last layer is unbounded.
    pub upper_ft: f64,
    /// Laplace scale of the better altimeter class (ft).
    pub lambda1_ft: f64,
    /// Laplace scale of the worse altimeter class (ft).
    pub lambda2_ft: f64,
    /// Probability that an unequipped aircraft has the better class.
    pub p_lambda1: f64,
}

/// The six layers of FORMULATION section 10 (< 2300, 2300-5000, 5000-10000, 10000-20000,
/// 20000-41000, > 41000 ft).
pub const DEGAS_LAYERS: [AltimetryLayer; 6] = [
    AltimetryLayer {
        upper_ft: 2300.0,
        lambda1_ft: 35.0,
        lambda2_ft: 60.0,
        p_lambda1: 0.391,
    },
    AltimetryLayer {
        upper_ft: 5000.0,
        lambda1_ft: 38.0,
        lambda2_ft: 60.0,
        p_lambda1: 0.320,
    },
    AltimetryLayer {
        upper_ft: 10000.0,
        lambda1_ft: 43.0,
        lambda2_ft: 69.0,
        p_lambda1: 0.345,
    },
    AltimetryLayer {
        upper_ft: 20000.0,
        lambda1_ft: 58.0,
        lambda2_ft: 87.0,
        p_lambda1: 0.610,
    },
    AltimetryLayer {
        upper_ft: 41000.0,
        lambda1_ft: 72.0,
        lambda2_ft: 101.0,
        p_lambda1: 0.610,
    },
    AltimetryLayer {
        upper_ft: f64::INFINITY,
        lambda1_ft: 94.0,
        lambda2_ft: 101.0,
        p_lambda1: 0.610,
    },
];

/// The layer of the altimetry table that contains `altitude_ft` (below the first edge: the first
/// layer; a value on an edge belongs to the layer above it).
pub fn layer_for_altitude(altitude_ft: f64) -> &'static AltimetryLayer {
    DEGAS_LAYERS
        .iter()
        .find(|layer| altitude_ft < layer.upper_ft)
        .unwrap_or(&DEGAS_LAYERS[DEGAS_LAYERS.len() - 1])
}

/// The altimeter classes an aircraft may have in a layer: `(lambda, probability)` pairs summing
/// to 1. An ACAS-equipped aircraft has lambda1; an unequipped one lambda1 with `p_lambda1`.
pub fn lambda_mixture(layer: &AltimetryLayer, equipped: bool) -> [(f64, f64); 2] {
    if equipped {
        [(layer.lambda1_ft, 1.0), (layer.lambda2_ft, 0.0)]
    } else {
        [
            (layer.lambda1_ft, layer.p_lambda1),
            (layer.lambda2_ft, 1.0 - layer.p_lambda1),
        ]
    }
}

/// `P(D > z)` for `z >= 0`, where `D = E_a - E_b` is the difference of independent zero-mean
/// Laplace errors with scales `la` and `lb` (ft).
///
/// Integrating the density of FORMULATION section 10 from `z` to infinity:
/// equal scales, `(1/2) exp(-z/l) (1 + z/(2 l))`; different scales,
/// `(la^2 exp(-z/la) - lb^2 exp(-z/lb)) / (2 (la^2 - lb^2))`.
pub fn laplace_difference_tail(z: f64, la: f64, lb: f64) -> f64 {
    debug_assert!(z >= 0.0);
    // Close scales make the general form cancel catastrophically; the equal-scale limit is exact
    // to first order there.
    if (la - lb).abs() <= 1e-6 * la.max(lb) {
        let l = 0.5 * (la + lb);
        0.5 * (-z / l).exp() * (1.0 + z / (2.0 * l))
    } else {
        (la * la * (-z / la).exp() - lb * lb * (-z / lb).exp()) / (2.0 * (la * la - lb * lb))
    }
}

/// The cumulative distribution `P(D <= z)` of the difference of two Laplace errors.
pub fn laplace_difference_cdf(z: f64, la: f64, lb: f64) -> f64 {
    if z >= 0.0 {
        1.0 - laplace_difference_tail(z, la, lb)
    } else {
        laplace_difference_tail(-z, la, lb)
    }
}

/// `P(|v + D| < half_height)`: the probability that the true vertical separation is within
/// `half_height` when the reported one is `v` and the altimetry errors' difference is `D`.
pub fn p_vertical_within(v_ft: f64, half_height_ft: f64, la: f64, lb: f64) -> f64 {
    // D is symmetric, so only |v| matters; computing both ends from the tails keeps full relative
    // precision when |v| is large (both probabilities tiny).
    let v = v_ft.abs();
    let upper = v + half_height_ft;
    let lower = v - half_height_ft;
    if lower >= 0.0 {
        laplace_difference_tail(lower, la, lb) - laplace_difference_tail(upper, la, lb)
    } else {
        1.0 - laplace_difference_tail(-lower, la, lb) - laplace_difference_tail(upper, la, lb)
    }
}

/// The exact P(NMAC | encounter, altimetry model) at one time of closest approach: the indicator
/// of `hmd < 500 ft` times the probability that the true vertical separation is under 100 ft
/// given the reported `vmd_ft`, averaged over the lambda combinations of the two aircraft in the
/// layer of `mean_altitude_ft` (DEGAS picks the layer from the mean of both altitudes at TCA).
pub fn p_nmac(
    hmd_ft: f64,
    vmd_ft: f64,
    mean_altitude_ft: f64,
    own_equipped: bool,
    intruder_equipped: bool,
) -> f64 {
    if hmd_ft >= NMAC_HORIZONTAL_FT {
        return 0.0;
    }
    p_vertical_nmac(vmd_ft, mean_altitude_ft, own_equipped, intruder_equipped)
}

/// The vertical factor of [`p_nmac`]: the probability that the true vertical separation is under
/// 100 ft given the reported `vmd_ft`, averaged over the lambda combinations of the layer of
/// `mean_altitude_ft`. It is P(NMAC) at a TCA known to be inside the 500 ft disc.
pub fn p_vertical_nmac(
    vmd_ft: f64,
    mean_altitude_ft: f64,
    own_equipped: bool,
    intruder_equipped: bool,
) -> f64 {
    let layer = layer_for_altitude(mean_altitude_ft);
    let mut p = 0.0;
    for (la, pa) in lambda_mixture(layer, own_equipped) {
        for (lb, pb) in lambda_mixture(layer, intruder_equipped) {
            if pa * pb > 0.0 {
                p += pa * pb * p_vertical_within(vmd_ft, NMAC_VERTICAL_FT, la, lb);
            }
        }
    }
    p
}

/// Draw one aircraft's altimetry bias (ft) for an encounter: its class from the layer's mixture,
/// then a zero-mean Laplace value of that scale (inverse-CDF sampling).
pub fn sample_bias<R: Rng + ?Sized>(rng: &mut R, layer: &AltimetryLayer, equipped: bool) -> f64 {
    let lambda = if equipped || rng.random::<f64>() < layer.p_lambda1 {
        layer.lambda1_ft
    } else {
        layer.lambda2_ft
    };
    // u in (0, 1): Laplace inverse CDF.
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    if u < 0.5 {
        lambda * (2.0 * u).ln()
    } else {
        -lambda * (2.0 * (1.0 - u)).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertical_factor_is_p_nmac_inside_the_disc() {
        for v in [0.0, 50.0, 174.0, 400.0] {
            let inside = p_nmac(499.0, v, 8000.0, true, false);
            assert_eq!(inside, p_vertical_nmac(v, 8000.0, true, false));
            assert!(inside > 0.0);
            assert_eq!(p_nmac(500.0, v, 8000.0, true, false), 0.0);
        }
    }
    use rand::SeedableRng;

    /// Numerical integral of the density of FORMULATION section 10 (Simpson, fine grid).
    fn density(z: f64, la: f64, lb: f64) -> f64 {
        let z = z.abs();
        if la == lb {
            (1.0 / (4.0 * la)) * (1.0 + z / la) * (-z / la).exp()
        } else {
            (la * (-z / la).exp() - lb * (-z / lb).exp()) / (2.0 * (la * la - lb * lb))
        }
    }
    fn integrate(a: f64, b: f64, la: f64, lb: f64) -> f64 {
        let n = 20_000;
        let h = (b - a) / n as f64;
        let mut s = density(a, la, lb) + density(b, la, lb);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            s += w * density(a + i as f64 * h, la, lb);
        }
        s * h / 3.0
    }

    #[test]
    fn tail_matches_integral_of_density() {
        for &(la, lb) in &[(35.0, 35.0), (35.0, 60.0), (101.0, 58.0)] {
            for &z in &[0.0, 10.0, 100.0, 250.0] {
                let numeric = integrate(z, z + 3000.0, la, lb);
                let closed = laplace_difference_tail(z, la, lb);
                assert!(
                    (numeric - closed).abs() < 1e-9,
                    "la {la} lb {lb} z {z}: {numeric} vs {closed}"
                );
            }
        }
    }

    #[test]
    fn p_vertical_within_hand_value() {
        // Equal scales l = 50, v = 0: P(|D| < 100) = 1 - 2 * (1/2) e^-2 (1 + 1) = 1 - 2 e^-2.
        let expected = 1.0 - 2.0 * (-2.0f64).exp();
        assert!((p_vertical_within(0.0, 100.0, 50.0, 50.0) - expected).abs() < 1e-15);
        // v = 100, equal l = 50: P(-200 < D < 0) = 1/2 - tail(200) = 1/2 - (1/2) e^-4 (1 + 2).
        let expected = 0.5 - 1.5 * (-4.0f64).exp();
        assert!((p_vertical_within(100.0, 100.0, 50.0, 50.0) - expected).abs() < 1e-15);
        assert!((p_vertical_within(-100.0, 100.0, 50.0, 50.0) - expected).abs() < 1e-15);
    }

    #[test]
    fn p_nmac_mixture_hand_value() {
        // Mean altitude 3000 ft: layer 2300-5000, lambda1 38, lambda2 60, P(lambda1) 0.32.
        // Both unequipped, hmd 0, vmd 0: sum over the four combinations of
        // P(|D| < 100 | la, lb) weighted 0.32^2, 0.32*0.68 (twice), 0.68^2.
        let t = |la: f64, lb: f64| 1.0 - 2.0 * laplace_difference_tail(100.0, la, lb);
        let expected = 0.32 * 0.32 * t(38.0, 38.0)
            + 2.0 * 0.32 * 0.68 * t(38.0, 60.0)
            + 0.68 * 0.68 * t(60.0, 60.0);
        assert!((p_nmac(0.0, 0.0, 3000.0, false, false) - expected).abs() < 1e-15);
        // Equipped ownship: lambda1 for it.
        let expected = 0.32 * t(38.0, 38.0) + 0.68 * t(38.0, 60.0);
        assert!((p_nmac(100.0, 0.0, 3000.0, true, false) - expected).abs() < 1e-15);
        assert_eq!(p_nmac(500.0, 0.0, 3000.0, false, false), 0.0);
    }

    #[test]
    fn layers_by_altitude() {
        assert_eq!(layer_for_altitude(100.0).lambda1_ft, 35.0);
        assert_eq!(layer_for_altitude(2300.0).lambda1_ft, 38.0);
        assert_eq!(layer_for_altitude(41000.0).lambda1_ft, 94.0);
        assert_eq!(layer_for_altitude(15000.0).p_lambda1, 0.610);
    }

    #[test]
    fn sampled_bias_has_laplace_moments() {
        // E|e| = lambda for a Laplace(lambda) variable; equipped aircraft always use lambda1.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let layer = &DEGAS_LAYERS[0];
        let n = 200_000;
        let mean_abs: f64 = (0..n)
            .map(|_| sample_bias(&mut rng, layer, true).abs())
            .sum::<f64>()
            / n as f64;
        assert!((mean_abs - 35.0).abs() < 0.5, "{mean_abs}");
        // Unequipped: E|e| = 0.391 * 35 + 0.609 * 60 = 50.225.
        let mean_abs: f64 = (0..n)
            .map(|_| sample_bias(&mut rng, layer, false).abs())
            .sum::<f64>()
            / n as f64;
        assert!((mean_abs - 50.225).abs() < 0.6, "{mean_abs}");
    }
}
