//! Headless Chromium for report tests: open an HTML page and measure every figure after layout.
//!
//! Chromium is not on a fresh machine: `.ci/run` installs the Debian package `chromium`. When the
//! browser is absent [`chromium`] prints why the test skips and returns `None`, unless
//! `CASX_REQUIRE_CHROMIUM=1`, in which case the absence is a failure. `CASX_CHROMIUM` overrides
//! the browser path.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Measures every `figure.casx-figure` after layout and writes the numbers into the DOM as JSON.
const MEASURE_SCRIPT: &str = r#"<script>
(function () {
  var out = [];
  document.querySelectorAll('figure.casx-figure').forEach(function (f) {
    var s = f.querySelector('svg');
    var r = s ? s.getBoundingClientRect() : { width: 0, height: 0 };
    var visible = 0, texts = 0;
    if (s) {
      s.querySelectorAll('rect,circle,line,polyline,polygon,path,text').forEach(function (e) {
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

/// One figure as Chromium laid it out.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureLayout {
    /// The figure's element id.
    pub id: String,
    /// Laid-out width of its `<svg>` (CSS px).
    pub width: f64,
    /// Laid-out height.
    pub height: f64,
    /// The width the figure declares (`data-width`).
    pub expected_width: f64,
    /// The height the figure declares (`data-height`).
    pub expected_height: f64,
    /// Shapes and texts with a non-empty bounding box.
    pub visible: u64,
    /// Texts with a non-empty bounding box.
    pub texts: u64,
}

/// The browser, or `None` (with a printed reason) when it is absent.
///
/// # Panics
/// When it is absent and `CASX_REQUIRE_CHROMIUM=1`.
pub fn chromium() -> Option<PathBuf> {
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

/// Opens the HTML text `html` (written with a measuring script into `work_dir`) in headless
/// Chromium and returns the layout of every `figure.casx-figure`.
pub fn measure_figures(browser: &Path, html: &str, work_dir: &Path) -> Vec<FigureLayout> {
    let instrumented = html.replacen("</body>", &format!("{MEASURE_SCRIPT}</body>"), 1);
    let page = work_dir.join("measured-report.html");
    std::fs::write(&page, instrumented).expect("write the instrumented page");
    let profile = work_dir.join("chromium-profile");
    std::fs::create_dir_all(&profile).expect("create the browser profile");
    let dom = dump_dom(browser, &profile, &format!("file://{}", page.display()));
    let start = dom
        .find("<pre id=\"casx-measurements\">")
        .unwrap_or_else(|| panic!("no measurements in the DOM (script did not run?): {dom:.400}"))
        + "<pre id=\"casx-measurements\">".len();
    let end = start + dom[start..].find("</pre>").expect("end of measurements");
    let values: Vec<serde_json::Value> =
        serde_json::from_str(&dom[start..end]).expect("measurement JSON");
    values
        .iter()
        .map(|m| {
            let number = |key: &str| m[key].as_f64().unwrap_or(f64::NAN);
            FigureLayout {
                id: m["id"].as_str().unwrap_or_default().to_string(),
                width: number("width"),
                height: number("height"),
                expected_width: number("expected_width"),
                expected_height: number("expected_height"),
                visible: m["visible"].as_u64().unwrap_or(0),
                texts: m["texts"].as_u64().unwrap_or(0),
            }
        })
        .collect()
}

/// Opens `html` in headless Chromium (via [`measure_figures`]) and asserts that it has at least
/// `min_figures` figures and that each is laid out at its declared size, at least 200 px wide,
/// with at least 10 shapes and 3 texts drawn.
///
/// # Panics
/// When a figure is missing, mis-sized or empty.
pub fn assert_figures_drawn(browser: &Path, html: &str, work_dir: &Path, min_figures: usize) {
    let figures = html.matches("class=\"casx-figure\"").count();
    assert!(
        figures >= min_figures,
        "only {figures} figures in the page (expected at least {min_figures})"
    );
    let layouts = measure_figures(browser, html, work_dir);
    assert_eq!(layouts.len(), figures);
    for m in &layouts {
        assert!(
            (m.width - m.expected_width).abs() < 0.5
                && (m.height - m.expected_height).abs() < 0.5
                && m.width >= 200.0,
            "{}: laid out at {} x {}, expected {} x {}",
            m.id,
            m.width,
            m.height,
            m.expected_width,
            m.expected_height
        );
        assert!(
            m.visible >= 10 && m.texts >= 3,
            "{}: {} shapes, {} texts",
            m.id,
            m.visible,
            m.texts
        );
    }
}
