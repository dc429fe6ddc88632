//! Opens a rendered `report.html` in headless Chromium and checks that every figure is drawn: an
//! `<svg>` laid out at its stated size with visible shapes and text.
//!
//! Skips (with a printed reason) when `/usr/bin/chromium` is absent, unless
//! `CASX_REQUIRE_CHROMIUM=1`, in which case its absence fails the test. `CASX_CHROMIUM` overrides
//! the browser path.

mod common;

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use casx_metrics::report::render_html;

/// Measures every figure after layout and writes the numbers into the DOM as JSON.
const MEASURE_SCRIPT: &str = r#"<script>
(function () {
  var out = [];
  document.querySelectorAll('figure.casx-figure').forEach(function (f) {
    var s = f.querySelector('svg');
    var r = s ? s.getBoundingClientRect() : { width: 0, height: 0 };
    var visible = 0, texts = 0;
    if (s) {
      s.querySelectorAll('rect,circle,line,polyline,polygon,text').forEach(function (e) {
        var b = e.getBBox();
        if (b.width > 0 || b.height > 0) { visible += 1; }
        if (e.tagName === 'text' && b.width > 0) { texts += 1; }
      });
    }
    out.push({ id: f.id, width: r.width, height: r.height,
               expected_width: Number(f.dataset.width), expected_height: Number(f.dataset.height),
               visible: visible, texts: texts });
  });
  var pre = document.createElement('pre');
  pre.id = 'casx-measurements';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
})();
</script>
"#;

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("CASX_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.is_file() {
        return Some(path);
    }
    let required = std::env::var("CASX_REQUIRE_CHROMIUM").is_ok_and(|v| v == "1");
    assert!(
        !required,
        "CASX_REQUIRE_CHROMIUM=1 but {} is absent (Debian package `chromium`)",
        path.display()
    );
    eprintln!(
        "skipping: {} is absent (install the Debian package `chromium`, or set CASX_CHROMIUM; \
         CASX_REQUIRE_CHROMIUM=1 makes this a failure)",
        path.display()
    );
    None
}

/// Runs Chromium with `--dump-dom` on `url` and returns the serialized DOM (60 s timeout).
fn dump_dom(browser: &Path, profile: &Path, url: &str) -> String {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1280,2000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start chromium");
    let mut stdout = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        stdout.read_to_string(&mut text).map(|_| text)
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            break status;
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    assert!(status.success(), "chromium failed ({status}): {stderr}");
    reader
        .join()
        .expect("reader thread")
        .expect("chromium stdout")
}

#[test]
fn every_figure_is_drawn_in_chromium() {
    let Some(browser) = chromium() else {
        return;
    };
    let dir = tempfile::TempDir::new().unwrap();
    let html = render_html(&common::report()).unwrap();
    let figures = html.matches("class=\"casx-figure\"").count();
    assert_eq!(figures, 6);
    let instrumented = html.replacen("</body>", &format!("{MEASURE_SCRIPT}</body>"), 1);
    let page = dir.path().join("report.html");
    std::fs::write(&page, instrumented).unwrap();
    let profile = dir.path().join("chromium-profile");
    std::fs::create_dir(&profile).unwrap();
    let dom = dump_dom(&browser, &profile, &format!("file://{}", page.display()));

    let start = dom
        .find("<pre id=\"casx-measurements\">")
        .unwrap_or_else(|| panic!("no measurements in the DOM (script did not run?): {dom:.400}"))
        + "<pre id=\"casx-measurements\">".len();
    let end = start + dom[start..].find("</pre>").expect("end of measurements");
    let measurements: Vec<serde_json::Value> =
        serde_json::from_str(&dom[start..end]).expect("measurement JSON");
    assert_eq!(measurements.len(), figures, "every figure measured");
    for m in &measurements {
        let id = m["id"].as_str().unwrap();
        let number = |key: &str| m[key].as_f64().unwrap_or_else(|| panic!("{id}: {key}"));
        assert!(
            (number("width") - number("expected_width")).abs() < 0.5
                && (number("height") - number("expected_height")).abs() < 0.5,
            "{id}: laid out at {} x {}, expected {} x {}",
            number("width"),
            number("height"),
            number("expected_width"),
            number("expected_height")
        );
        assert!(number("expected_width") >= 200.0, "{id}: size");
        assert!(
            number("visible") >= 20.0,
            "{id}: only {} visible shapes",
            number("visible")
        );
        assert!(
            number("texts") >= 5.0,
            "{id}: only {} laid-out labels",
            number("texts")
        );
    }
}
