//! Opens a rendered `report.html` in headless Chromium and checks that every figure is drawn: an
//! `<svg>` laid out at its stated size with visible shapes and text.
//!
//! Skips (with a printed reason) when `/usr/bin/chromium` is absent, unless
//! `CASX_REQUIRE_CHROMIUM=1`, in which case its absence fails the test. `CASX_CHROMIUM` overrides
//! the browser path.

mod common;

use casx_metrics::report::render_html;

#[test]
fn every_figure_is_drawn_in_chromium() {
    let Some(browser) = casx_testutil::chromium::chromium() else {
        return;
    };
    let dir = tempfile::TempDir::new().unwrap();
    let html = render_html(&common::report()).unwrap();
    let figures = html.matches("class=\"casx-figure\"").count();
    assert_eq!(figures, 6);
    let measurements = casx_testutil::chromium::measure_figures(&browser, &html, dir.path());
    assert_eq!(measurements.len(), figures, "every figure measured");
    for m in &measurements {
        let id = &m.id;
        assert!(
            (m.width - m.expected_width).abs() < 0.5 && (m.height - m.expected_height).abs() < 0.5,
            "{id}: laid out at {} x {}, expected {} x {}",
            m.width,
            m.height,
            m.expected_width,
            m.expected_height
        );
        assert!(m.expected_width >= 200.0, "{id}: size");
        assert!(m.visible >= 20, "{id}: only {} visible shapes", m.visible);
        assert!(m.texts >= 5, "{id}: only {} laid-out labels", m.texts);
    }
}
