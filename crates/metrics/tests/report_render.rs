//! Every figure renders from synthetic data into a well-formed, non-empty SVG of its stated size,
//! and the HTML page holds them all.

mod common;

use casx_metrics::report::{
    AlertingProfile, HistogramQuantity, ScatterFigure, ScatterPoint, alerting_profile,
    heading_histogram_overlay, pilot_response_curve, render_html, risk_alert_scatter,
    risk_ratio_bars,
};
use casx_metrics::{MetricsError, reference};

/// Checks the root element's size attributes and well-formedness; returns the element count.
fn check_svg(svg: &casx_metrics::report::Svg, min_elements: usize) -> usize {
    let head = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}""#,
        svg.width, svg.height, svg.width, svg.height
    );
    assert!(svg.markup.starts_with(&head), "{}", &svg.markup[..120]);
    assert!(svg.markup.ends_with("</svg>"));
    assert!(svg.width >= 200 && svg.height >= 200);
    let elements = common::check_well_formed(&svg.markup).expect("well-formed SVG");
    assert!(elements >= min_elements, "{elements} elements");
    assert!(!svg.markup.contains("NaN") && !svg.markup.contains("inf"));
    elements
}

#[test]
fn scatter_draws_both_panels_points_intervals_and_references() {
    let figure = common::scatter("Equipped-unequipped", &reference::PAPER_EU);
    let svg = risk_alert_scatter(&figure).unwrap();
    check_svg(&svg, 100);
    // Full panel: 7 study points + 7 references; zoomed: 6 + 6 (no speed-only); legend: 7 + 1.
    // Study points are drawn with a black outline, references dashed.
    let study_dots = svg.markup.matches(r#"r="5" fill="#).count();
    assert_eq!(
        study_dots,
        7 + 6 + 7,
        "points in both panels plus legend dots"
    );
    let reference_dots = svg.markup.matches(r#"stroke-dasharray="2 2""#).count();
    assert_eq!(reference_dots, 7 + 6 + 1);
    // Speed-only (yellow) is filled in the full panel (point, reference) and the legend only.
    assert_eq!(svg.markup.matches(r##"fill="#edb120""##).count(), 2 + 1);
    assert!(svg.markup.contains("Zoomed: without speed-only"));
    // Three lines per error bar, 13 points with intervals.
    assert!(svg.markup.matches(r#"stroke-width="1.5""#).count() >= 3 * 13);
}

#[test]
fn scatter_zoom_range_excludes_speed_only() {
    // Zoomed: the highest non-speed-only value is H's CI top, 0.0973 * 0.9 * 1.15 = 0.1007, times
    // the 5% margin 0.1057; nice step 0.02 -> axis to 0.12. Full: S's CI top 0.6758 * 0.95 * 1.15
    // = 0.7383, times 1.05 = 0.775; step 0.2 -> 0.8.
    let figure = common::scatter("eu", &reference::PAPER_EU);
    let svg = risk_alert_scatter(&figure).unwrap();
    assert!(svg.markup.contains(">0.12</text>"), "zoomed axis top 0.12");
    assert!(svg.markup.contains(">0.8</text>"), "full axis top 0.8");
}

#[test]
fn scatter_rejects_bad_data() {
    let bad = ScatterFigure {
        title: "t".into(),
        points: vec![ScatterPoint {
            logics: "H".into(),
            alert_rate: f64::NAN,
            risk_ratio: 0.1,
            ci_low: None,
            ci_high: None,
        }],
        reference: vec![],
    };
    let err = risk_alert_scatter(&bad).unwrap_err();
    assert_eq!(
        err.to_string(),
        "report risk-ratio/alert-rate scatter: H alert rate = NaN (expected a finite number)"
    );
    let reversed = ScatterFigure {
        points: vec![ScatterPoint {
            logics: "V".into(),
            alert_rate: 0.1,
            risk_ratio: 0.1,
            ci_low: Some(0.2),
            ci_high: Some(0.1),
        }],
        ..bad.clone()
    };
    assert!(risk_alert_scatter(&reversed).is_err());
    let empty = ScatterFigure {
        points: vec![],
        ..bad
    };
    assert!(risk_alert_scatter(&empty).is_err());
}

#[test]
fn bars_and_histogram_render() {
    let svg = risk_ratio_bars("Hovering", &common::hovering_bars()).unwrap();
    check_svg(&svg, 30);
    assert!(svg.markup.contains(">Speed (0.220)</text>"));
    // One dashed paper marker per bar plus the legend's.
    assert_eq!(svg.markup.matches(r#"stroke-dasharray="4 3""#).count(), 3);

    let series = common::hovering_series();
    let svg = heading_histogram_overlay("Headings", &series, HistogramQuantity::NmacCount).unwrap();
    check_svg(&svg, 100);
    // 50 bins per series, two series, plus the legend swatches.
    assert_eq!(
        svg.markup.matches(r#"fill-opacity="0.5""#).count(),
        2 * 50 + 2
    );
    assert!(svg.markup.contains(">Relative heading at CPA (deg)</text>"));
    // Mismatched bins are refused, naming the series.
    let mut mismatched = series.clone();
    mismatched[1].histogram = casx_metrics::heading_histogram(
        &[casx_metrics::EncounterOutcome::with_risk(0, 1.0, 1.0, 1.0)],
        36,
    )
    .unwrap();
    let err = heading_histogram_overlay("h", &mismatched, HistogramQuantity::WeightedPNmac)
        .unwrap_err()
        .to_string();
    assert!(err.contains("series `Speed logic` has 36 bins"), "{err}");
}

#[test]
fn alerting_profile_renders_with_equal_scales() {
    let profile = common::profile();
    let svg = alerting_profile("Profile", &profile).unwrap();
    check_svg(&svg, 100);
    // Extent 11.25 NM across, 19.75 NM along: the height limit (560 px) binds, 28.354 px/NM, so the
    // plot is 318.99 x 560 px and the document ceil(80 + 318.99 + 190) = 589 wide, 50 + 560 + 60 =
    // 670 high.
    assert_eq!((svg.width, svg.height), (589, 670));
    for category in ["COC", "H", "V", "S", "V+H", "V+S", "H+S", "V+H+S"] {
        assert!(
            svg.markup.contains(&format!(">{category}</text>")),
            "{category}"
        );
    }
    let wrong = AlertingProfile {
        cells: vec![0; 3],
        ..profile.clone()
    };
    let err = alerting_profile("p", &wrong).unwrap_err();
    assert!(matches!(err, MetricsError::InvalidFigureData { .. }));
    assert!(
        err.to_string()
            .contains("3 cells for 45 cross-track x 79 along-track")
    );
    let mut bad_mask = profile;
    bad_mask.cells[10] = 9;
    assert!(
        alerting_profile("p", &bad_mask)
            .unwrap_err()
            .to_string()
            .contains("cell 10 has mask 9")
    );
}

#[test]
fn pilot_response_curve_renders() {
    let svg = pilot_response_curve("Pilot", &common::curves(), &common::curves()).unwrap();
    check_svg(&svg, 20);
    // Two solid curves and two dashed references of 201 points each.
    assert_eq!(svg.markup.matches("<polyline").count(), 4);
    let first = svg.markup.find("<polyline points=\"").unwrap() + "<polyline points=\"".len();
    let points = svg.markup[first..].split('"').next().unwrap();
    assert_eq!(points.split(' ').count(), 201);
    assert!(pilot_response_curve("Pilot", &[], &[]).is_err());
}

#[test]
fn html_report_holds_every_figure_and_escapes_text() {
    let report = common::report();
    let html = render_html(&report).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    common::check_well_formed(&html).expect("well-formed HTML");
    for id in [
        "fig-eu",
        "fig-ee",
        "fig-hovering-rr",
        "fig-hovering-heading",
        "fig-profile",
        "fig-pilot",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "{id}");
    }
    assert_eq!(html.matches("<svg ").count(), 6);
    assert!(html.contains("&lt;not a study&gt; &amp; more"));
    // Warnings sit in the highlighted box, escaped.
    let warning = html
        .find("<div class=\"casx-warning\" role=\"alert\">")
        .expect("warning box");
    let text = html
        .find("2 runs alert at the start &lt;synthetic&gt;.")
        .expect("warning text");
    assert!(warning < text && text < html.find("<section").unwrap());
    assert!(html.contains("<th>Probability (H+V+S)</th>"));
    assert!(
        !html.contains("<script"),
        "the report itself needs no scripts"
    );
    // Duplicate ids are refused.
    let mut twice = report.clone();
    let first = twice.sections[0].blocks[0].clone();
    twice.sections[1].blocks.push(first);
    assert!(
        render_html(&twice)
            .unwrap_err()
            .to_string()
            .contains("`fig-eu` is used twice")
    );
}

#[test]
fn advisory_changes_figure_draws_a_line_per_series() {
    use casx_metrics::report::{ChangesSeries, advisory_changes_figure};
    let series = |label: &str, logics: &str, changes: &[u32]| ChangesSeries {
        label: label.into(),
        logics: logics.into(),
        counts: casx_metrics::changes_counts(changes.iter().copied()),
    };
    let svg = advisory_changes_figure(
        "Advisory changes per alerted encounter (LLCEM, eu)",
        &[
            series("V", "V", &[7, 7, 8, 3, 19, 1]),
            series("H", "H", &[1, 1, 0, 2]),
            series("S+V+H: vertical", "S+V+H", &[2, 40]),
            series("S+V+H: speed", "S+V+H", &[6, 5]),
        ],
    )
    .unwrap();
    check_svg(&svg, 60);
    // Four lines, the second S+V+H one dashed; 21 bins (0..=20+, 40 folded into 20+) each.
    assert_eq!(svg.markup.matches("<polyline").count(), 4);
    assert_eq!(svg.markup.matches(r#"r="3""#).count(), 4 * 21);
    assert!(svg.markup.contains(">20+</text>"));
    // The legend gives sizes and lower medians: V's six counts 1, 3, 7, 7, 8, 19 -> 7.
    assert!(svg.markup.contains("V (n 6, median 7)"), "legend");
    assert!(svg.markup.contains("H (n 4, median 1)"));
    assert_eq!(
        svg.markup
            .matches(r#"stroke-dasharray="5 3" stroke-opacity"#)
            .count(),
        1,
        "one dashed legend line"
    );
    // H: two of four encounters with one change: 50%, at the top of a 0..60% axis.
    assert!(svg.markup.contains(">60</text>"), "y axis to 60%");
    let err = advisory_changes_figure("t", &[]).unwrap_err();
    assert!(err.to_string().contains("no series"), "{err}");
    let err = advisory_changes_figure("t", &[series("S", "S", &[])]).unwrap_err();
    assert!(
        err.to_string().contains("`S` has no alerted encounters"),
        "{err}"
    );
}
