//! `casx study --quick`: runs the real binary, checks its files, that an interrupted run resumes
//! without half-written files, that its numbers have the paper's shape, that `report.html` draws
//! every figure in headless Chromium, and that the hovering histogram concentrates near head-on
//! and overtake.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

fn study(out: &Path) -> Command {
    let mut cmd = Command::new(CASX);
    cmd.current_dir(casx_testutil::repo_root())
        .args(["study", "--quick", "--seed", "1", "--out"])
        .arg(out);
    cmd
}

/// `results.csv` keyed by (set, equipage, logics) -> column -> value.
type Results = HashMap<(String, String, String), HashMap<String, String>>;

fn read_results(path: &Path) -> Results {
    let text = std::fs::read_to_string(path).expect("results.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for column in [
        "set",
        "equipage",
        "logics",
        "encounters",
        "p_nmac",
        "risk_ratio",
        "ci_low",
        "ci_high",
        "alert_rate",
    ] {
        assert!(
            header.contains(&column),
            "results.csv lacks column {column}: {header:?}"
        );
    }
    lines
        .map(|line| {
            let cells: HashMap<String, String> = header
                .iter()
                .map(|h| h.to_string())
                .zip(line.split(',').map(String::from))
                .collect();
            (
                (
                    cells["set"].clone(),
                    cells["equipage"].clone(),
                    cells["logics"].clone(),
                ),
                cells,
            )
        })
        .collect()
}

fn value(results: &Results, set: &str, equipage: &str, logics: &str, column: &str) -> f64 {
    let row = results
        .get(&(set.into(), equipage.into(), logics.into()))
        .unwrap_or_else(|| panic!("no row {set} {equipage} {logics}"));
    row[column].parse().unwrap_or_else(|_| {
        panic!(
            "{set} {equipage} {logics} {column} = `{}` is not a number",
            row[column]
        )
    })
}

#[test]
fn quick_study_resumes_and_renders() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("study");

    // Interrupt a first run once it has written some simulation results.
    let mut child = study(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    loop {
        let runs = std::fs::read_dir(out.join("runs"))
            .map(|d| d.count())
            .unwrap_or(0);
        if runs >= 3 || started.elapsed() > Duration::from_secs(240) {
            break;
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let _ = child.kill();
    let _ = child.wait();

    // The resumed run finishes the study.
    let output = study(&out).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "casx study failed: {stderr}");
    assert!(
        stderr.contains("reusing"),
        "the resumed run reused nothing: {stderr}"
    );

    for file in [
        "report.html",
        "summary.json",
        "results.csv",
        "alerting_profile.csv",
        "heading_histograms.csv",
        "pilot_response.csv",
        "study.json",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    // Nothing half-written anywhere: no temporary files, every run file complete.
    for sub in ["", "tables", "sets", "runs", "figures"] {
        for entry in std::fs::read_dir(out.join(sub)).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().to_string();
            assert!(
                !name.starts_with(".tmp"),
                "temporary file {sub}/{name} left behind"
            );
        }
    }
    let results = read_results(&out.join("results.csv"));
    // No negative zeros ("-0" for the alert rate of the unequipped baseline).
    for row in results.values() {
        for (column, cell) in row {
            assert!(
                cell.parse::<f64>()
                    .map_or(true, |x| x != 0.0 || x.is_sign_positive()),
                "results.csv column {column}: {cell}"
            );
        }
    }
    assert_eq!(
        results.len(),
        3 * 2 * 8,
        "one row per (set, equipage, logic set)"
    );
    check_advisory_behaviour(&results);
    for ((set, equipage, logics), row) in &results {
        let n: u64 = row["encounters"].parse().unwrap();
        let runs_file = out.join("runs").join(format!(
            "{set}-{}-{}.csv",
            if logics == "none" {
                "eu"
            } else {
                equipage.as_str()
            },
            if logics == "none" {
                "none".to_string()
            } else {
                logics.split('+').map(|p| p.to_ascii_lowercase()).collect()
            }
        ));
        let rows = std::fs::read_to_string(&runs_file).unwrap().lines().count() as u64;
        assert_eq!(
            rows,
            n + 1,
            "{} has {} rows for {n} encounters",
            runs_file.display(),
            rows - 1
        );
    }

    // A rerun reuses everything and gives the same numbers.
    let before = std::fs::read(out.join("results.csv")).unwrap();
    let again = study(&out).output().unwrap();
    assert!(again.status.success());
    assert_eq!(
        before,
        std::fs::read(out.join("results.csv")).unwrap(),
        "a rerun changed results.csv"
    );
    assert!(
        !String::from_utf8_lossy(&again.stderr).contains("simulating"),
        "a rerun simulated again"
    );

    // A study made with other logic settings (another casx's presets) is not resumed.
    let manifest = std::fs::read_to_string(out.join("study.json")).unwrap();
    let plan: serde_json::Value = serde_json::from_str(&manifest).unwrap();
    let speed_hash = plan["logic_hashes"][0].as_str().unwrap().to_string();
    assert_eq!(speed_hash.len(), 16, "{manifest}");
    std::fs::write(
        out.join("study.json"),
        manifest.replace(&speed_hash, "0123456789abcdef"),
    )
    .unwrap();
    let refused = study(&out).output().unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("holds a study with other options"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    std::fs::write(out.join("study.json"), manifest).unwrap();
    // Another pilot is another study; a bad pilot is refused before anything is made.
    let other_pilot = study(&out).args(["--pilot-delay", "0,0"]).output().unwrap();
    assert_eq!(other_pilot.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&other_pilot.stderr).contains("holds a study with other options"),
        "{}",
        String::from_utf8_lossy(&other_pilot.stderr)
    );
    let fresh = dir.path().join("bad-pilot");
    let bad = study(&fresh).arg("--pilot-delay=5,soon").output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&bad.stderr)
            .contains("--pilot-delay: pilot delay `5,soon`: the subsequent delay `soon` is not a number of seconds >= 0"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    assert!(
        !fresh.exists(),
        "a refused study created {}",
        fresh.display()
    );
    assert!(
        std::fs::read_to_string(out.join("report.html"))
            .unwrap()
            .contains("the classic ACAS X pilot"),
        "the report names the pilot"
    );

    // The paper's shape on the quick study's own numbers.
    check_papers_shape(&read_results(&out.join("results.csv")));
    check_alerts_at_start(&read_results(&out.join("results.csv")), &stderr);
    check_hovering_concentration(&out.join("heading_histograms.csv"));

    // The report opens in a real browser and draws every figure at its size.
    let Some(browser) = casx_testutil::chromium::chromium() else {
        return;
    };
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    casx_testutil::chromium::assert_figures_drawn(&browser, &html, dir.path(), 7);
    // Each highest-risk encounter's page draws its figure too.
    for page in check_highest_risk_encounters(&out, "llcem") {
        casx_testutil::chromium::assert_figures_drawn(&browser, &page, dir.path(), 1);
    }
}

/// The advisory-behaviour columns: filled exactly for the dimensions a logic set flies and that
/// alerted, shares in [0, 1], the median no more than the largest possible and the counts of
/// alerted encounters no more than the set's; the speed logic never strengthens (MA -> SA is a
/// change of sense, not a strengthening).
fn check_advisory_behaviour(results: &Results) {
    let fields = [
        "alerted",
        "changes_median",
        "changes_mean",
        "strengthened",
        "reversed",
        "realerted",
        "changed_early",
        "alert_s_mean",
    ];
    for ((set, equipage, logics), row) in results {
        for (dimension, tag) in [("speed", 'S'), ("horizontal", 'H'), ("vertical", 'V')] {
            let flown = logics != "none" && logics.contains(tag);
            let cells: Vec<&str> = fields
                .iter()
                .map(|f| row[&format!("{dimension}_{f}")].as_str())
                .collect();
            let key = format!("{set} {equipage} {logics} {dimension}");
            if !flown {
                assert!(cells.iter().all(|c| c.is_empty()), "{key}: {cells:?}");
                continue;
            }
            if cells[0].is_empty() {
                assert!(cells.iter().all(|c| c.is_empty()), "{key}: {cells:?}");
                continue;
            }
            let alerted: u64 = cells[0].parse().unwrap();
            let encounters: u64 = row["encounters"].parse().unwrap();
            assert!(alerted >= 1 && alerted <= encounters, "{key}: {alerted}");
            for (f, c) in fields.iter().zip(&cells).skip(1) {
                let x: f64 = c.parse().unwrap_or_else(|_| panic!("{key} {f} = {c}"));
                assert!(x.is_finite() && x >= 0.0, "{key} {f} = {x}");
                if !f.starts_with("changes") && *f != "alert_s_mean" {
                    assert!(x <= 1.0, "{key} {f} = {x}");
                }
            }
            if dimension == "speed" {
                assert_eq!(cells[3], "0", "{key}: the speed logic strengthened");
            }
        }
    }
    // Some logic changes its advisory at all: the columns are not all zero.
    assert!(
        results.values().any(|row| row["vertical_changes_mean"]
            .parse::<f64>()
            .is_ok_and(|x| x > 0.0)),
        "no vertical advisory changes anywhere"
    );
}

/// The paper's shape (FORMULATION section 11) on the LLCEM risk ratios and OpSuit alert rates,
/// tolerant of noise but able to fail: the speed-only risk ratio is at least 3x the better of H
/// and V, the speed-only alert rate at least 2x that of H, every blend with speed is safer than
/// speed alone, and S+V+H is no worse than the best single logic (within its confidence
/// interval), equipped against unequipped and against equipped intruders. Against unequipped
/// intruders, the paper's first conclusions: speed advisories alone make LLCEM encounters safer
/// (risk ratio below 1), and every blend with speed is below each of its single logics.
fn check_papers_shape(results: &Results) {
    let rr = |eq: &str, logics: &str| value(results, "llcem", eq, logics, "risk_ratio");
    let alert = |eq: &str, logics: &str| value(results, "opsuit", eq, logics, "alert_rate");
    assert!(
        rr("eu", "S") < 1.0,
        "eu: speed-only risk ratio {} is not below 1",
        rr("eu", "S")
    );
    for (blend, singles) in [
        ("S+H", &["S", "H"][..]),
        ("S+V", &["S", "V"][..]),
        ("S+V+H", &["S", "V", "H"][..]),
    ] {
        for single in singles {
            assert!(
                rr("eu", blend) < rr("eu", single),
                "eu: {blend} risk ratio {} is not below {single}'s ({})",
                rr("eu", blend),
                rr("eu", single)
            );
        }
    }
    for eq in ["eu", "ee"] {
        let best_hv = rr(eq, "H").min(rr(eq, "V"));
        assert!(
            rr(eq, "S") >= 3.0 * best_hv,
            "{eq}: speed-only risk ratio {} is not 3x the better of H and V ({best_hv})",
            rr(eq, "S")
        );
        assert!(
            alert(eq, "S") >= 2.0 * alert(eq, "H"),
            "{eq}: speed-only alert rate {} is not 2x that of H ({})",
            alert(eq, "S"),
            alert(eq, "H")
        );
        for blended in ["S+H", "S+V", "S+V+H"] {
            assert!(
                rr(eq, blended) < rr(eq, "S"),
                "{eq}: {blended} risk ratio {} is not below speed alone ({})",
                rr(eq, blended),
                rr(eq, "S")
            );
        }
        // "No worse" within the best single logic's sampling noise: at most its 95% upper
        // bound (the quick EE risk ratios are near 1e-3 from a few weighted NMACs), and never
        // more than 5% + 1e-4 above it when that bound is tighter.
        let best = ["S", "H", "V"]
            .into_iter()
            .min_by(|a, b| rr(eq, a).total_cmp(&rr(eq, b)))
            .unwrap();
        let best_single = rr(eq, best);
        let upper = value(results, "llcem", eq, best, "ci_high");
        let allowed = upper.max(best_single * 1.05 + 1e-4);
        assert!(
            rr(eq, "S+V+H") <= allowed,
            "{eq}: S+V+H risk ratio {} is worse than the best single logic ({best} {best_single}, CI upper {upper})",
            rr(eq, "S+V+H")
        );
    }
}

/// Every set begins outside every logic's alerting region: no run has more than 1% of its
/// alerted encounters (weighted or unweighted) alerting within 5 s of the first surveillance
/// report, and the study warned about none.
fn check_alerts_at_start(results: &Results, study_log: &str) {
    for ((set, equipage, logics), row) in results {
        for column in ["alerts_at_start", "alerts_at_start_unweighted"] {
            let cell = row
                .get(column)
                .unwrap_or_else(|| panic!("results.csv lacks column {column}"));
            if logics == "none" {
                assert_eq!(cell, "", "the unequipped baseline never alerts");
                continue;
            }
            let fraction: f64 = cell.parse().unwrap();
            assert!(
                fraction <= 0.01,
                "{set} {equipage} {logics}: {column} = {fraction} (limit 0.01)"
            );
        }
    }
    assert!(
        !study_log.contains("WARNING"),
        "the study warned: {study_log}"
    );
}

/// The paper's hovering histogram: the speed logic's NMACs pile up near 0, 180 and 360 deg
/// relative heading (head-on and overtake along the ownship's north axis, which a speed change
/// cannot resolve), and the horizontal logic's are more uniform.
///
/// Measured as the NMAC count per degree within 30 deg of those headings over the count per degree
/// in the crossing bands 60..120 and 240..300 deg (1 for a uniform spread). `casx study --quick
/// --seed 1`: 23.6 for the speed logic (21 of its 24 NMACs near the axis), 1.9 for the
/// horizontal logic (the paper's bins: 135-833 per 7.2 deg for speed, 201-381 for horizontal).
/// The check asks 2 for speed and more than H. (On the default study the speed logic's NMACs
/// are mostly loiterers at every heading; among straight intruders all are near the axis:
/// docs/decisions/study.md.)
fn check_hovering_concentration(histograms_csv: &Path) {
    let text = std::fs::read_to_string(histograms_csv).unwrap();
    let concentration = |logics: &str| {
        // (NMACs, degrees) near the axis and in the crossing bands.
        let (mut axis, mut crossing) = ((0u64, 0.0f64), (0u64, 0.0f64));
        for line in text.lines().skip(1) {
            let cells: Vec<&str> = line.split(',').collect();
            if cells[0] != logics {
                continue;
            }
            let start: f64 = cells[1].parse().unwrap();
            let end: f64 = cells[2].parse().unwrap();
            let count: u64 = cells[3].parse().unwrap();
            let center = 0.5 * (start + end);
            let to_axis = [0.0, 180.0, 360.0]
                .iter()
                .map(|c| (center - c).abs())
                .fold(f64::INFINITY, f64::min);
            let to_crossing = (center - 90.0).abs().min((center - 270.0).abs());
            let region = if to_axis <= 30.0 {
                &mut axis
            } else if to_crossing <= 30.0 {
                &mut crossing
            } else {
                continue;
            };
            region.0 += count;
            region.1 += end - start;
        }
        assert!(
            axis.0 + crossing.0 >= 20,
            "only {} hovering {logics} NMACs near the axis and crossing headings",
            axis.0 + crossing.0
        );
        (axis.0 as f64 / axis.1) / (crossing.0.max(1) as f64 / crossing.1)
    };
    let speed = concentration("S");
    let horizontal = concentration("H");
    assert!(
        speed >= 2.0,
        "hovering speed-logic NMACs do not concentrate near head-on/overtake: {speed:.2} times the crossing density"
    );
    assert!(
        speed > horizontal,
        "hovering speed-logic NMACs ({speed:.2}) are no more concentrated than the horizontal logic's ({horizontal:.2})"
    );
}

/// The report's "Highest-risk encounters": for every logic set flown on `risk_set` equipped
/// against unequipped, `figures/encounter-<set>-eu-<tag>.svg` and `.html` exist, the SVG is one,
/// the report links the page, and the page shows the encounter the rule picks from the run file
/// (largest weight x P(NMAC), lowest index on ties; no NMAC: smallest max(HMD/500, VMD/100)) with
/// the run record's miss distances. Returns the pages.
fn check_highest_risk_encounters(out: &Path, risk_set: &str) -> Vec<String> {
    let results = read_results(&out.join("results.csv"));
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("<h2>Highest-risk encounters</h2>"));
    let mut logic_sets: Vec<&String> = results
        .keys()
        .filter(|(set, equipage, logics)| set == risk_set && equipage == "eu" && logics != "none")
        .map(|(_, _, logics)| logics)
        .collect();
    logic_sets.sort();
    assert!(!logic_sets.is_empty(), "no eu runs on {risk_set}");
    let mut pages = Vec::new();
    for logics in logic_sets {
        let tag: String = logics.split('+').map(|p| p.to_ascii_lowercase()).collect();
        let stem = format!("encounter-{risk_set}-eu-{tag}");
        let records =
            casx_sim::read_records(&out.join("runs").join(format!("{risk_set}-eu-{tag}.csv")))
                .unwrap();
        let contribution = |r: &casx_sim::EncounterRecord| r.weight * r.p_nmac;
        let miss = |r: &casx_sim::EncounterRecord| (r.hmd_ft / 500.0).max(r.vmd_ft / 100.0);
        let mut picked = &records[0];
        for r in &records[1..] {
            let better = if contribution(picked) > 0.0 || contribution(r) > 0.0 {
                contribution(r) > contribution(picked)
            } else {
                miss(r) < miss(picked)
            };
            if better {
                picked = r;
            }
        }
        let svg = std::fs::read_to_string(out.join("figures").join(format!("{stem}.svg")))
            .unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
        assert!(
            svg.starts_with("<svg ") && svg.trim_end().ends_with("</svg>"),
            "{stem}.svg"
        );
        assert!(
            svg.contains(&format!("Encounter {} (id {})", picked.index, picked.id)),
            "{stem}.svg does not draw encounter {}",
            picked.index
        );
        let page = std::fs::read_to_string(out.join("figures").join(format!("{stem}.html")))
            .unwrap_or_else(|e| panic!("{stem}.html: {e}"));
        for (quantity, value) in [
            ("index in the set", picked.index.to_string()),
            ("HMD at TCA (ft)", format!("{:.1}", picked.hmd_ft)),
            ("VMD at TCA (ft)", format!("{:.1}", picked.vmd_ft)),
            ("P(NMAC)", format!("{:.6}", picked.p_nmac)),
        ] {
            assert!(
                page.contains(&format!("<tr><td>{quantity}</td><td>{value}</td></tr>")),
                "{stem}.html: {quantity} is not {value}"
            );
        }
        assert!(
            report.contains(&format!(
                "<a href=\"figures/{stem}.html\">{logics}: encounter {} of set {risk_set}",
                picked.index
            )),
            "report.html does not link {stem}.html"
        );
        pages.push(page);
    }
    pages
}

#[test]
fn a_run_file_of_the_older_layout_is_flown_again() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("study");
    let tiny = |out: &Path| {
        let output = Command::new(CASX)
            .current_dir(casx_testutil::repo_root())
            .args(["study", "--tiny", "--seed", "1", "--out"])
            .arg(out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert!(output.status.success(), "casx study failed: {stderr}");
        stderr
    };
    tiny(&out);
    check_highest_risk_encounters(&out, "llcem");
    let run = out.join("runs").join("llcem-eu-v.csv");
    let flown = std::fs::read_to_string(&run).unwrap();
    let results = std::fs::read(out.join("results.csv")).unwrap();
    // The same file as an older casx wrote it: the columns before the per-dimension ones.
    let old_columns = casx_sim::CSV_HEADER_WITHOUT_BEHAVIOUR.split(',').count();
    let old: String = flown
        .lines()
        .map(|l| l.split(',').take(old_columns).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    assert!(old.starts_with(&format!("{}\n", casx_sim::CSV_HEADER_WITHOUT_BEHAVIOUR)));
    std::fs::write(&run, old).unwrap();
    let stderr = tiny(&out);
    assert!(
        stderr.contains("llcem-eu-v.csv has the older layout"),
        "{stderr}"
    );
    // Flown again, to the same bytes; the results do not move.
    assert!(std::fs::read_to_string(&run).unwrap() == flown);
    assert!(std::fs::read(out.join("results.csv")).unwrap() == results);
}

/// `casx study --logics held`: the tiny study flies the held presets (its plan names them) and
/// their advisories hold: the vertical and horizontal logics change at most twice in the median
/// alerted LLCEM encounter, seldom alert again after COC and do not change inside the pilot's
/// 5 s delay (the paper's tiny V changes 4 times in the median and re-alerts in 47%).
#[test]
fn the_held_study_flies_the_held_presets_and_they_hold() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("study");
    let output = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args([
            "study", "--tiny", "--logics", "held", "--seed", "1", "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "casx study failed: {stderr}");
    let plan = std::fs::read_to_string(out.join("study.json")).unwrap();
    for preset in [
        "speed-hold-tiny",
        "horizontal-hold-tiny",
        "vertical-hold-tiny",
    ] {
        assert!(plan.contains(preset), "study.json lacks {preset}: {plan}");
    }
    let results = read_results(&out.join("results.csv"));
    for (logics, dimension) in [("V", "vertical"), ("H", "horizontal")] {
        let v = |field: &str| {
            value(
                &results,
                "llcem",
                "eu",
                logics,
                &format!("{dimension}_{field}"),
            )
        };
        assert!(
            v("changes_median") <= 2.0,
            "{logics}: {}",
            v("changes_median")
        );
        assert!(v("realerted") <= 0.10, "{logics}: {}", v("realerted"));
        assert!(
            v("changed_early") <= 0.05,
            "{logics}: {}",
            v("changed_early")
        );
    }
    // An unknown family is refused by name before any work.
    let refused = Command::new(CASX)
        .args(["study", "--tiny", "--logics", "holding", "--out"])
        .arg(dir.path().join("refused"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("expected paper or held"));
    assert!(!dir.path().join("refused").exists());
}
