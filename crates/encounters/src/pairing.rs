//! Pieces of MIT LL's importance-sampling pairing of uncorrelated tracks (FORMULATION 9.3): the
//! exact mean relative speed over uniform intruder headings, through the complete elliptic
//! integral of the second kind.

/// Complete elliptic integral of the second kind E(m) = int_0^{pi/2} sqrt(1 - m sin^2 t) dt for
/// parameter `m` in `[0, 1]` (note: the parameter m = k^2, not the modulus k), by the
/// arithmetic-geometric mean: E(m) = K(m) (1 - sum_n 2^(n-1) c_n^2), K(m) = pi / (2 AGM(1, sqrt(1 - m))).
pub fn elliptic_e(m: f64) -> f64 {
    assert!(
        (0.0..=1.0).contains(&m),
        "elliptic_e: parameter {m} outside [0, 1]"
    );
    if m == 1.0 {
        return 1.0;
    }
    let mut a = 1.0f64;
    let mut b = (1.0 - m).sqrt();
    let mut sum = 0.5 * m; // n = 0 term: 2^(-1) c_0^2 with c_0 = sqrt(m)
    let mut power = 0.5;
    // Quadratic convergence: stop once a and b agree to rounding (later c_n are rounding noise
    // that the growing 2^n would amplify).
    for _ in 0..32 {
        if a - b <= 4.0 * f64::EPSILON * a {
            break;
        }
        let c = 0.5 * (a - b);
        let a_next = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = a_next;
        power *= 2.0;
        sum += power * c * c;
    }
    let k = std::f64::consts::FRAC_PI_2 / a;
    k * (1.0 - sum)
}

/// The integral over intruder headings psi in [0, 2 pi) of the relative speed
/// |v_rel| = sqrt(v1^2 + v2^2 - 2 v1 v2 cos psi + dh^2), where `dh` is the relative vertical rate:
/// 4 sqrt((v1 + v2)^2 + dh^2) E(m), m = 4 v1 v2 / ((v1 + v2)^2 + dh^2). (LL's MATLAB passes
/// sqrt(m) to its elliptic routine; this is the exact value.) Divide by 2 pi for the mean.
pub fn relative_speed_heading_integral(v1: f64, v2: f64, dh: f64) -> f64 {
    let s = (v1 + v2).powi(2) + dh * dh;
    if s == 0.0 {
        return 0.0;
    }
    let m = (4.0 * v1 * v2 / s).clamp(0.0, 1.0);
    4.0 * s.sqrt() * elliptic_e(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn elliptic_e_known_values() {
        // E(0) = pi/2; E(1) = 1; E(0.5) = 1.350643881047675 (Abramowitz & Stegun 17.3, table
        // 17.6 at alpha = 45 deg); E(0.9) = 1.104774732704073; E(0.1) = 1.530757636897763;
        // E(0.999999) = 1.00000389702617 (mpmath.ellipe).
        assert!((elliptic_e(0.0) - PI / 2.0).abs() < 1e-15);
        assert_eq!(elliptic_e(1.0), 1.0);
        assert!((elliptic_e(0.5) - 1.350_643_881_047_675_5).abs() < 1e-14);
        assert!((elliptic_e(0.9) - 1.104_774_732_704_073).abs() < 1e-14);
        assert!((elliptic_e(0.1) - 1.530_757_636_897_763).abs() < 1e-14);
        assert!((elliptic_e(0.999_999) - 1.000_003_897_026_17).abs() < 1e-12);
    }

    #[test]
    fn relative_speed_integral_matches_quadrature() {
        for (v1, v2, dh) in [
            (200.0, 150.0, 0.0),
            (300.0, 50.0, 20.0),
            (100.0, 100.0, 0.0),
            (250.0, 0.0, 10.0),
        ] {
            let n = 200_000;
            let q: f64 = (0..n)
                .map(|i| {
                    let psi = 2.0 * PI * (i as f64 + 0.5) / n as f64;
                    (v1 * v1 + v2 * v2 - 2.0 * v1 * v2 * psi.cos() + dh * dh).sqrt()
                })
                .sum::<f64>()
                * 2.0
                * PI
                / n as f64;
            let exact = relative_speed_heading_integral(v1, v2, dh);
            assert!(
                (exact - q).abs() < 1e-6 * q,
                "{v1} {v2} {dh}: {exact} vs {q}"
            );
        }
        // Equal speeds, level: mean |v_rel| = 4 v / pi (chord average), integral 8 v.
        assert!((relative_speed_heading_integral(100.0, 100.0, 0.0) - 800.0).abs() < 1e-9);
    }
}
