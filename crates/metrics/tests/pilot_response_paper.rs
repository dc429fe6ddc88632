//! The pilot-response model against the paper: Table 4 and every point of its last figure.

use casx_metrics::ResponseModel;
use casx_metrics::reference::PAPER_TABLE4_PNMAC;

fn paper_model() -> ResponseModel {
    ResponseModel::parse(PAPER_TABLE4_PNMAC).expect("the paper's Table 4 is a complete model")
}

fn probability(r: &casx_metrics::SystemResponse, subset: &str) -> f64 {
    r.subsets
        .iter()
        .find(|s| s.subset == subset)
        .unwrap_or_else(|| panic!("{subset} in {}", r.system))
        .probability
}

#[test]
fn table4_with_speed() {
    // N = 3, P_none = 0.1: p = 1 - 0.1^(1/3) = 0.535841; single p (1-p)^2 = 0.11544 (0.12),
    // pair p^2 (1-p) = 0.13327 (0.13), all p^3 = 0.15385 (0.15). Total
    // 0.1*3.01e-3 + 0.11544*(8.08e-5+2.14e-5+1.32e-3) + 0.13327*(4.33e-5+1.5e-5+1.68e-5)
    // + 0.15385*1.41e-5 = 3.010e-4 + 1.6418e-4 + 1.0009e-5 + 2.169e-6 = 4.7736e-4 (paper 4.77e-4).
    let r = paper_model().evaluate(0.1).unwrap();
    assert_eq!(r.system, "H+V+S");
    assert_eq!(r.dimensions, ["H", "V", "S"]);
    assert!((r.p_response - 0.535_841).abs() < 1e-6);
    assert!((probability(&r, "None") - 0.1).abs() < 1e-12);
    for single in ["H", "V", "S"] {
        let p = probability(&r, single);
        assert!((p - 0.115_44).abs() < 1e-5, "{single}: {p}");
        assert_eq!(format!("{p:.2}"), "0.12");
    }
    for pair in ["H+S", "V+S", "H+V"] {
        let p = probability(&r, pair);
        assert!((p - 0.133_27).abs() < 1e-5, "{pair}: {p}");
        assert_eq!(format!("{p:.2}"), "0.13");
    }
    assert_eq!(format!("{:.2}", probability(&r, "H+V+S")), "0.15");
    assert!(
        (r.total_p_nmac - 4.7736e-4).abs() < 1e-8,
        "{}",
        r.total_p_nmac
    );
    assert_eq!(format!("{:.2e}", r.total_p_nmac), "4.77e-4");
    assert_eq!(r.subsets.len(), 8);
}

#[test]
fn table4_without_speed() {
    // N = 2: p = 1 - sqrt(0.1) = 0.683772; single p (1-p) = 0.216228 (0.22); pair p^2 = 0.467544
    // (the paper prints 0.46; FORMULATION notes it is 0.4675). Total
    // 3.01e-4 + 0.216228*(8.08e-5+2.14e-5) + 0.467544*1.68e-5 = 3.01e-4 + 2.2099e-5 + 7.855e-6
    // = 3.3095e-4 (paper 3.31e-4).
    let r = paper_model().without("S").unwrap().evaluate(0.1).unwrap();
    assert_eq!(r.system, "H+V");
    assert!((probability(&r, "H") - 0.216_228).abs() < 1e-6);
    assert!((probability(&r, "V") - 0.216_228).abs() < 1e-6);
    assert!((probability(&r, "H+V") - 0.467_544).abs() < 1e-6);
    assert!(
        (r.total_p_nmac - 3.3095e-4).abs() < 1e-8,
        "{}",
        r.total_p_nmac
    );
    assert_eq!(format!("{:.2e}", r.total_p_nmac), "3.31e-4");
    // The paper's "44% increase" from adding speed: 4.77 / 3.31 = 1.44.
    let with = paper_model().evaluate(0.1).unwrap().total_p_nmac;
    assert!((with / r.total_p_nmac - 1.44).abs() < 0.01);
}

#[test]
fn formulation_curve_points() {
    // FORMULATION section 7: ratio to None 0.0056 / 0.0047 at P_none = 0 (H+V = 1.68e-5 / 3.01e-3,
    // H+V+S = 1.41e-5 / 3.01e-3), 0.110 / 0.1586 at 0.1, 1 at 1.
    let with = paper_model().sweep(200).unwrap();
    let without = paper_model().without("S").unwrap().sweep(200).unwrap();
    assert_eq!((with.len(), without.len()), (201, 201));
    let ratio = |curve: &[casx_metrics::SweepPoint], i: usize| curve[i].ratio_to_none.unwrap();
    assert!((ratio(&without, 0) - 0.0056).abs() < 5e-5);
    assert!((ratio(&with, 0) - 0.0047).abs() < 5e-5);
    assert!((ratio(&without, 20) - 0.110).abs() < 5e-4);
    assert!((ratio(&with, 20) - 0.1586).abs() < 5e-5);
    assert!((ratio(&without, 200) - 1.0).abs() < 1e-12);
    assert!((ratio(&with, 200) - 1.0).abs() < 1e-12);
}

/// The (P_none, ratio) coordinates of the two curves of the paper's last figure, by legend entry.
fn paper_curves(tex: &str) -> Vec<(String, Vec<(f64, f64)>)> {
    let figure = &tex[tex.find("%% file: figures/pr.tex").expect("the pr figure")..];
    let mut curves = Vec::new();
    let mut rest = figure;
    while let Some(start) = rest.find("coordinates {") {
        let body_start = start + "coordinates {".len();
        let end = body_start + rest[body_start..].find('}').expect("closing brace");
        let points: Vec<(f64, f64)> = rest[body_start..end]
            .split(')')
            .filter_map(|chunk| chunk.split_once('('))
            .map(|(_, pair)| {
                let (x, y) = pair.split_once(',').expect("x, y");
                (x.trim().parse().unwrap(), y.trim().parse().unwrap())
            })
            .collect();
        let after = &rest[end..];
        let legend_at = after.find("\\addlegendentry{").expect("legend entry");
        let legend = &after[legend_at..];
        let label = if legend.starts_with("\\addlegendentry{{}{Without Speed}}") {
            "without"
        } else if legend.starts_with("\\addlegendentry{{}{With Speed}}") {
            "with"
        } else {
            panic!("unexpected legend {}", &legend[..40])
        };
        curves.push((label.to_string(), points));
        rest = &after[legend_at + 1..];
    }
    curves
}

#[test]
fn every_point_of_the_paper_figure() {
    let Some(path) = casx_testutil::shared_path("reference/speed-advisories-paper.tex") else {
        return;
    };
    let tex = std::fs::read_to_string(&path).expect("read the paper");
    let curves = paper_curves(&tex);
    assert_eq!(curves.len(), 2, "two curves in the figure");
    let with_model = paper_model();
    let without_model = paper_model().without("S").unwrap();
    let mut checked = 0;
    for (label, points) in &curves {
        assert_eq!(points.len(), 201, "{label}: 201 points");
        let model = if label == "with" {
            &with_model
        } else {
            &without_model
        };
        for &(p_none, paper_ratio) in points {
            let ours = model.evaluate(p_none).unwrap().ratio_to_none.unwrap();
            // The figure prints 4 decimals: half a unit of the last digit plus float noise.
            assert!(
                (ours - paper_ratio).abs() <= 5e-5 + 1e-12,
                "{label} speed at P_none {p_none}: ours {ours:.6}, paper {paper_ratio}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 402);
}
