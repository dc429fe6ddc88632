//! IEEE 754 binary16 ("f16") rounding of Q values: the storage option measured for tables that do
//! not fit (docs/decisions/mdp.md, "Storage of tables that do not fit"). Not a file format yet:
//! [`round_to_f16`] gives the value an f16 table would return, so its effect on the policy can
//! be measured against the f32 table.

/// `x` rounded to the nearest binary16 value (ties to even), returned as f32. Overflow gives
/// +-infinity, values below the smallest subnormal (2^-24) round to +-0, NaN stays NaN.
pub fn round_to_f16(x: f32) -> f32 {
    f16_bits_to_f32(f32_to_f16_bits(x))
}

/// The binary16 bits of `x` (round to nearest, ties to even).
pub fn f32_to_f16_bits(x: f32) -> u16 {
    let bits = x.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xff) as i32;
    let man = bits & 0x7f_ffff;
    if exp == 0xff {
        return sign | 0x7c00 | if man != 0 { 0x200 } else { 0 };
    }
    let e = exp - 127 + 15;
    if e >= 0x1f {
        return sign | 0x7c00;
    }
    if e <= 0 {
        if e < -10 {
            return sign;
        }
        // Subnormal: shift the full significand (with its implicit 1) into place.
        let m = man | 0x80_0000;
        let shift = (14 - e) as u32;
        let half = 1u32 << (shift - 1);
        let rest = m & ((1u32 << shift) - 1);
        let mut h = m >> shift;
        if rest > half || (rest == half && (h & 1) == 1) {
            h += 1;
        }
        return sign | h as u16;
    }
    let rest = man & 0x1fff;
    let mut h = ((e as u32) << 10) | (man >> 13);
    if rest > 0x1000 || (rest == 0x1000 && (h & 1) == 1) {
        h += 1; // may carry into the exponent, up to infinity: correct
    }
    sign | h as u16
}

/// The f32 value of binary16 bits.
pub fn f16_bits_to_f32(h: u16) -> f32 {
    let sign = u32::from(h & 0x8000) << 16;
    let exp = u32::from((h >> 10) & 0x1f);
    let man = u32::from(h & 0x3ff);
    let bits = match (exp, man) {
        (0, 0) => sign,
        (0, m) => {
            // Subnormal: value m * 2^-24.
            return f32::from_bits(sign)
                + if sign != 0 { -1.0 } else { 1.0 } * m as f32 * 2f32.powi(-24);
        }
        (0x1f, 0) => sign | 0x7f80_0000,
        (0x1f, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values_round_as_binary16() {
        assert_eq!(round_to_f16(1.0), 1.0);
        assert_eq!(round_to_f16(65504.0), 65504.0);
        assert_eq!(round_to_f16(65520.0), f32::INFINITY);
        assert_eq!(round_to_f16(-2.0), -2.0);
        // 1 + 2^-11 is a tie between 1 and 1 + 2^-10: to even (1).
        assert_eq!(round_to_f16(1.0 + 2f32.powi(-11)), 1.0);
        assert_eq!(
            round_to_f16(1.0 + 3.0 * 2f32.powi(-11)),
            1.0 + 2.0 * 2f32.powi(-10)
        );
        assert_eq!(round_to_f16(0.1), 0.099975586);
        assert_eq!(round_to_f16(2f32.powi(-24)), 2f32.powi(-24));
        assert_eq!(round_to_f16(2f32.powi(-26)), 0.0);
        assert_eq!(round_to_f16(-3.0 * 2f32.powi(-24)), -3.0 * 2f32.powi(-24));
        assert!(round_to_f16(f32::NAN).is_nan());
        assert_eq!(f32_to_f16_bits(1.0), 0x3c00);
        assert_eq!(f32_to_f16_bits(-0.0), 0x8000);
    }

    #[test]
    fn rounding_is_nearest_over_a_range() {
        for i in 0..20000 {
            let x = (i as f32 - 10000.0) * 0.0137;
            let r = round_to_f16(x);
            let h = f32_to_f16_bits(r);
            // The neighbours of r in binary16 are no closer to x.
            for n in [h.wrapping_sub(1), h.wrapping_add(1)] {
                let v = f16_bits_to_f32(n);
                if v.is_finite() && (v.is_sign_negative() == r.is_sign_negative()) {
                    assert!((v - x).abs() >= (r - x).abs(), "x {x} r {r} neighbour {v}");
                }
            }
        }
    }
}
