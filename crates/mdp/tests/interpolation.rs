//! Grid construction and multilinear interpolation: known answers and proptest invariants.

use casx_mdp::MdpError;
use casx_mdp::grid::{Axis, Interpolants, RectilinearGrid};
use proptest::prelude::*;

/// Axis description for proptest: continuous cut points or a discrete count.
#[derive(Debug, Clone)]
enum AxisSpec {
    Continuous(Vec<f64>),
    Discrete(usize),
}

fn axis_spec() -> impl Strategy<Value = AxisSpec> {
    prop_oneof![
        3 => (-50.0f64..50.0, prop::collection::vec(0.01f64..20.0, 0..6)).prop_map(|(start, steps)| {
            let mut cuts = vec![start];
            for s in steps {
                let next = cuts.last().unwrap() + s;
                cuts.push(next);
            }
            AxisSpec::Continuous(cuts)
        }),
        1 => (1usize..4).prop_map(AxisSpec::Discrete),
    ]
}

fn build(specs: &[AxisSpec]) -> RectilinearGrid {
    let axes = specs
        .iter()
        .enumerate()
        .map(|(d, s)| match s {
            AxisSpec::Continuous(c) => Axis::continuous(format!("x{d}"), c.clone()).unwrap(),
            AxisSpec::Discrete(n) => Axis::discrete(format!("x{d}"), *n).unwrap(),
        })
        .collect();
    RectilinearGrid::new(axes).unwrap()
}

/// A grid and a point whose coordinates range a bit beyond each axis (to exercise clamping);
/// `u` in [-0.2, 1.2] maps onto [lo - 0.2 span, hi + 0.2 span].
fn grid_and_point() -> impl Strategy<Value = (Vec<AxisSpec>, Vec<f64>)> {
    prop::collection::vec(axis_spec(), 1..6)
        .prop_flat_map(|specs| {
            let n = specs.len();
            (Just(specs), prop::collection::vec(-0.2f64..1.2, n))
        })
        .prop_map(|(specs, us)| {
            let x = specs
                .iter()
                .zip(&us)
                .map(|(s, &u)| match s {
                    AxisSpec::Continuous(c) => {
                        let (lo, hi) = (c[0], *c.last().unwrap());
                        let span = (hi - lo).max(1.0);
                        lo + u * span
                    }
                    AxisSpec::Discrete(n) => u * (*n as f64 - 1.0),
                })
                .collect();
            (specs, x)
        })
}

/// The coordinate the interpolation actually uses: clamped to the axis, rounded on discrete axes.
fn effective(spec: &AxisSpec, x: f64) -> f64 {
    match spec {
        AxisSpec::Continuous(c) => x.clamp(c[0], *c.last().unwrap()),
        AxisSpec::Discrete(n) => x.round().clamp(0.0, *n as f64 - 1.0),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// f(x) = prod_d (a_d + b_d x_d) is multilinear, so interpolating its node values reproduces it
    /// exactly (to rounding) at the clamped, rounded point.
    #[test]
    fn reproduces_multilinear_functions(
        (specs, x) in grid_and_point(),
        coeffs in prop::collection::vec((-2.0f64..2.0, -0.2f64..0.2), 6),
    ) {
        let grid = build(&specs);
        let f = |p: &[f64]| p.iter().zip(&coeffs).map(|(&v, &(a, b))| a + b * v).product::<f64>();
        let mut node = [0.0; 8];
        let values: Vec<f64> = (0..grid.len()).map(|i| { grid.point(i, &mut node); f(&node[..grid.dims()]) }).collect();
        let got = grid.interpolate(&values, &x);
        let eff: Vec<f64> = specs.iter().zip(&x).map(|(s, &v)| effective(s, v)).collect();
        let want = f(&eff);
        let scale = values.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        prop_assert!((got - want).abs() <= 1e-9 * scale, "got {got}, want {want}");
    }

    /// `interpolate_columns` is bitwise the corner sum over `interpolants`, column by column,
    /// on its fast path (every pair axis inside a cell, up to `COLUMNS_MAX` columns) and off it.
    #[test]
    fn columns_are_the_corner_sums((specs, x) in grid_and_point(), width in 1usize..13, seed in any::<u64>()) {
        let grid = build(&specs);
        let values: Vec<f32> = (0..(grid.len() * width) as u64)
            .map(|i| {
                let mut z = seed.wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z ^= z >> 27;
                (z % 200_001) as f32 / 1e4 - 10.0
            })
            .collect();
        let mut it = Interpolants::new();
        grid.interpolants(&x, &mut it);
        let mut want = vec![0.0f64; width];
        for (corner, w) in it.iter() {
            for (c, q) in want.iter_mut().enumerate() {
                *q += w * f64::from(values[corner * width + c]);
            }
        }
        let mut got = vec![f64::NAN; width];
        grid.interpolate_columns(&values, width, &x, &mut got);
        let bits = |v: &[f64]| v.iter().map(|q| q.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&got), bits(&want));
    }

    /// Weights are non-negative and sum to 1; the value lies between the min and max corner values;
    /// `interpolate` equals the weighted sum over `interpolants` (to rounding).
    #[test]
    fn weights_and_bounds((specs, x) in grid_and_point(), seed in any::<u64>()) {
        let grid = build(&specs);
        let mut it = Interpolants::new();
        grid.interpolants(&x, &mut it);
        prop_assert!(!it.is_empty() && it.len() <= 1 << grid.continuous_dims());
        prop_assert!(it.weights().iter().all(|&w| w >= 0.0));
        let total: f64 = it.weights().iter().sum();
        prop_assert!((total - 1.0).abs() < 1e-12, "sum {total}");
        // Pseudo-random values from a SplitMix64-style hash of (seed, index).
        let values: Vec<f32> = (0..grid.len() as u64)
            .map(|i| {
                let mut z = seed.wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z ^= z >> 27;
                (z % 2001) as f32 / 100.0 - 10.0
            })
            .collect();
        let corner_values: Vec<f64> = it.indices().iter().map(|&i| f64::from(values[i])).collect();
        let lo = corner_values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = corner_values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let v = grid.interpolate(&values, &x);
        prop_assert!(v >= lo - 1e-9 && v <= hi + 1e-9, "{v} outside [{lo}, {hi}]");
        let mut sum = 0.0;
        for (i, w) in it.iter() {
            sum += w * f64::from(values[i]);
        }
        prop_assert!((v - sum).abs() <= 1e-12 * (1.0 + sum.abs()), "{v} vs {sum}");
        // The batch API gives the same answers.
        let points: Vec<f64> = x.iter().chain(x.iter()).copied().collect();
        let mut out = [0.0; 2];
        grid.interpolate_batch(&values, &points, &mut out);
        prop_assert_eq!(out[0].to_bits(), v.to_bits());
        prop_assert_eq!(out[1].to_bits(), v.to_bits());
    }

    /// Beyond the edges the lookup is that of the clamped point, exactly.
    #[test]
    fn clamps_beyond_the_edges((specs, x) in grid_and_point()) {
        let grid = build(&specs);
        let values: Vec<f64> = (0..grid.len()).map(|i| (i as f64 * 0.37).sin()).collect();
        let clamped: Vec<f64> = specs.iter().zip(&x).map(|(s, &v)| match s {
            AxisSpec::Continuous(c) => v.clamp(c[0], *c.last().unwrap()),
            AxisSpec::Discrete(_) => v,
        }).collect();
        prop_assert_eq!(grid.interpolate(&values, &x).to_bits(), grid.interpolate(&values, &clamped).to_bits());
    }

    /// A grid node gives one corner, weight 1, at its own index; `point`, `multi_index` and
    /// `index_of` agree.
    #[test]
    fn nodes_are_single_corners(specs in prop::collection::vec(axis_spec(), 1..6), pick in any::<prop::sample::Index>()) {
        let grid = build(&specs);
        let index = pick.index(grid.len());
        let mut node = [0.0; 8];
        grid.point(index, &mut node);
        let mut it = Interpolants::new();
        grid.interpolants(&node, &mut it);
        prop_assert_eq!(it.indices(), &[index][..]);
        prop_assert_eq!(it.weights(), &[1.0][..]);
        let mut multi = [0usize; 8];
        grid.multi_index(index, &mut multi);
        prop_assert_eq!(grid.index_of(&multi[..grid.dims()]).unwrap(), index);
    }
}

/// Hand-derived 2-D example. Axes x in {0, 1, 3} and y in {10, 20}; values v(i, j) = 10 * j + i at
/// linear index i + 3 j (first axis fastest). At (2, 12.5): x lies in [1, 3] with low weight
/// 1 - (2 - 1)/(3 - 1) = 0.5; y lies in [10, 20] with low weight 1 - 2.5/10 = 0.75. Corners in
/// GridInterpolations.jl order: (1,0) w 0.5*0.75 = 0.375, (2,0) w 0.5*0.75 = 0.375,
/// (1,1) w 0.5*0.25 = 0.125, (2,1) w 0.125; linear indices 1, 2, 4, 5; values 1, 2, 11, 12;
/// interpolated value 0.375*1 + 0.375*2 + 0.125*11 + 0.125*12 = 4.0.
#[test]
fn two_dimensional_known_answer() {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("x", vec![0.0, 1.0, 3.0]).unwrap(),
        Axis::continuous("y", vec![10.0, 20.0]).unwrap(),
    ])
    .unwrap();
    assert_eq!(grid.len(), 6);
    assert_eq!(grid.strides(), &[1, 3]);
    let values = [0.0, 1.0, 2.0, 10.0, 11.0, 12.0f32];
    let mut it = Interpolants::new();
    grid.interpolants(&[2.0, 12.5], &mut it);
    assert_eq!(it.indices(), &[1, 2, 4, 5]);
    assert_eq!(it.weights(), &[0.375, 0.375, 0.125, 0.125]);
    assert_eq!(grid.interpolate(&values, &[2.0, 12.5]), 4.0);
    // On the cut point x = 1 only the y pair remains: indices 1, 4 with 0.75, 0.25 -> 1*0.75 + 11*0.25.
    grid.interpolants(&[1.0, 12.5], &mut it);
    assert_eq!(it.indices(), &[1, 4]);
    assert_eq!(grid.interpolate(&values, &[1.0, 12.5]), 3.5);
    // Far outside: clamped to the corner (3, 20), index 5.
    assert_eq!(grid.interpolate(&values, &[99.0, 1e9]), 12.0);
}

/// Discrete axes round to the nearest index and clamp.
#[test]
fn discrete_axes_are_exact() {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("r", vec![0.0, 10.0]).unwrap(),
        Axis::discrete("prev", 3).unwrap(),
    ])
    .unwrap();
    let values = [0.0, 1.0, 10.0, 11.0, 20.0, 21.0];
    assert_eq!(grid.interpolate(&values, &[5.0, 1.0]), 10.5);
    assert_eq!(grid.interpolate(&values, &[5.0, 1.4]), 10.5);
    assert_eq!(grid.interpolate(&values, &[5.0, 1.6]), 20.5);
    assert_eq!(grid.interpolate(&values, &[5.0, -3.0]), 0.5);
    assert_eq!(grid.interpolate(&values, &[5.0, 7.0]), 20.5);
}

#[test]
fn nan_coordinates_give_nan() {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("r", vec![0.0, 10.0, 20.0]).unwrap(),
        Axis::discrete("prev", 2).unwrap(),
        Axis::continuous("v", vec![200.0]).unwrap(),
    ])
    .unwrap();
    let values = [1.0f32; 6];
    for x in [
        [f64::NAN, 0.0, 200.0],
        [5.0, f64::NAN, 200.0],
        [5.0, 1.0, f64::NAN],
    ] {
        assert!(grid.interpolate(&values, &x).is_nan(), "{x:?}");
    }
}

/// The uniform-axis fast path finds the same cell as a binary search, on and between cut points.
#[test]
fn uniform_fast_path_matches_binary_search() {
    let n = 41;
    let cuts: Vec<f64> = (0..n)
        .map(|i| -std::f64::consts::PI + i as f64 * 2.0 * std::f64::consts::PI / 40.0)
        .collect();
    // A nearly-uniform axis is also detected as uniform; compare against a non-uniform twin that
    // only differs by one extra far-away cut (forcing the binary search).
    let uniform = RectilinearGrid::new(vec![Axis::continuous("t", cuts.clone()).unwrap()]).unwrap();
    let mut twin_cuts = cuts.clone();
    twin_cuts.push(1e6);
    let twin = RectilinearGrid::new(vec![Axis::continuous("t", twin_cuts).unwrap()]).unwrap();
    let mut a = Interpolants::new();
    let mut b = Interpolants::new();
    let mut probes: Vec<f64> = cuts.clone();
    probes.extend(cuts.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    probes.extend(cuts.iter().map(|c| c + 1e-12));
    probes.extend(cuts.iter().map(|c| c - 1e-12));
    for x in probes {
        if x >= *cuts.last().unwrap() || x <= cuts[0] {
            continue;
        }
        uniform.interpolants(&[x], &mut a);
        twin.interpolants(&[x], &mut b);
        assert_eq!(a.indices(), b.indices(), "x = {x}");
        assert_eq!(a.weights(), b.weights(), "x = {x}");
    }
}

#[test]
fn invalid_axes_are_rejected_with_the_axis_and_index() {
    let err = Axis::continuous("range", vec![0.0, 5.0, 5.0]).unwrap_err();
    assert!(
        matches!(err, MdpError::NotIncreasing { ref axis, index: 2, .. } if axis == "range"),
        "{err}"
    );
    assert!(
        err.to_string().contains("`range`") && err.to_string().contains("cut point 2"),
        "{err}"
    );
    let err = Axis::continuous("theta", vec![0.0, f64::INFINITY]).unwrap_err();
    assert!(
        matches!(err, MdpError::NonFiniteCut { ref axis, index: 1, .. } if axis == "theta"),
        "{err}"
    );
    let err = Axis::continuous("psi", vec![1.0, f64::NAN]).unwrap_err();
    assert!(
        matches!(err, MdpError::NonFiniteCut { index: 1, .. }),
        "{err}"
    );
    let err = Axis::continuous("v", Vec::new()).unwrap_err();
    assert!(
        matches!(err, MdpError::EmptyAxis { ref axis } if axis == "v"),
        "{err}"
    );
    assert!(matches!(
        Axis::discrete("prev", 0),
        Err(MdpError::EmptyAxis { .. })
    ));
    assert!(matches!(
        RectilinearGrid::new(Vec::new()),
        Err(MdpError::AxisCount { got: 0, .. })
    ));
    let nine = (0..9)
        .map(|d| Axis::discrete(format!("d{d}"), 2).unwrap())
        .collect();
    assert!(matches!(
        RectilinearGrid::new(nine),
        Err(MdpError::AxisCount { got: 9, .. })
    ));
    let grid = RectilinearGrid::new(vec![
        Axis::discrete("a", 2).unwrap(),
        Axis::discrete("b", 3).unwrap(),
    ])
    .unwrap();
    assert!(matches!(
        grid.index_of(&[1, 3]),
        Err(MdpError::IndexOutOfRange {
            index: 3,
            len: 3,
            ..
        })
    ));
    assert!(matches!(
        grid.index_of(&[1]),
        Err(MdpError::DimensionMismatch {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert_eq!(grid.index_of(&[1, 2]).unwrap(), 5);
}

#[test]
fn linspace_ends_exactly() {
    let axis = Axis::linspace("theta", -std::f64::consts::PI, std::f64::consts::PI, 41).unwrap();
    let cuts = axis.cuts().unwrap();
    assert_eq!(cuts.len(), 41);
    assert_eq!(cuts[0], -std::f64::consts::PI);
    assert_eq!(cuts[40], std::f64::consts::PI);
    assert_eq!(cuts[20], 0.0);
}
