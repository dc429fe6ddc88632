//! `casx table info` and `casx table export` on a table solved from a small test MDP.

use std::path::Path;
use std::process::Command;

use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use casx_mdp::solver::{NoObserver, SolveOptions, solve};

/// x in {0, 10, 20} and prev in {0, 1}; action a moves x by -5 and sets prev = a; cost -1 at
/// x = 0 in layer 0 and -0.1 for action 1.
struct Small {
    grid: RectilinearGrid,
    actions: Vec<String>,
}

impl StateSpace for Small {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for Small {
    fn action_names(&self) -> &[String] {
        &self.actions
    }
}

impl Transition for Small {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let mut point = [0.0; MAX_AXES];
        point[0] = state[0] - 5.0;
        point[1] = action as f64;
        out.push(SuccessorSample { weight: 1.0, point });
    }
    fn action_changes_only_discrete_axes(&self) -> bool {
        true
    }
}

impl Reward for Small {
    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        let terminal = if tau_index == 0 && state[0] == 0.0 {
            -1.0
        } else {
            0.0
        };
        terminal - 0.1 * action as f64
    }
}

const HASH: u64 = 0xfeed_beef_0000_0042;

fn write_table(dir: &Path) -> std::path::PathBuf {
    let mdp = Small {
        grid: RectilinearGrid::new(vec![
            Axis::continuous("x", vec![0.0, 10.0, 20.0]).unwrap(),
            Axis::discrete("prev", 2).unwrap(),
        ])
        .unwrap(),
        actions: vec!["COC".into(), "ALERT".into()],
    };
    let mut options = SolveOptions::new(vec![0.0, 1.0, 2.0]);
    options.warm_start_iterations = 3;
    let mut solution = solve(&mdp, &options, &mut NoObserver).unwrap();
    solution
        .table
        .set_logic(HASH, "kind = \"test\"\nname = \"small\"\n");
    let path = dir.join("small.casxq");
    solution.table.write(&path).unwrap();
    path
}

fn casx(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_casx"))
        .args(args)
        .output()
        .expect("run casx")
}

#[test]
fn info_json_describes_the_table() {
    let dir = tempfile::TempDir::new().unwrap();
    let path = write_table(dir.path());
    let out = casx(&["table", "info", path.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["states_per_layer"], 6);
    assert_eq!(v["actions"], serde_json::json!(["COC", "ALERT"]));
    assert_eq!(v["tau"], serde_json::json!([0.0, 1.0, 2.0]));
    assert_eq!(v["axes"][0]["name"], "x");
    assert_eq!(v["axes"][0]["cuts"], serde_json::json!([0.0, 10.0, 20.0]));
    assert_eq!(v["axes"][1]["kind"], "discrete");
    assert_eq!(v["logic_hash"], "0xfeedbeef00000042");
    assert_eq!(v["values"]["count"], 3 * 6 * 2);
    assert!(v["metadata"].as_str().unwrap().contains("name = \"small\""));
    // Hand check of the extremes. Rewards and continuous successors ignore `prev`, so
    // U(x, prev) = u(x) and COC (0.1 cheaper) is always best; one layer-0 backup is
    // u'(x) = -1[x = 0] + u(x - 5) with u(-5) clamped to u(0), u(5) = (u(0) + u(10)) / 2,
    // u(15) = (u(10) + u(20)) / 2. From u = (0, 0, 0) over x = (0, 10, 20):
    //   warm 1: (-1, 0, 0); warm 2: (-2, -0.5, 0); warm 3: (-3, -1.25, -0.25).
    // Layer 0: Q(20, COC) = u(15) = -0.75 is the largest value of the table (later layers only
    // get worse: layer 1 has u(15) = (-2.125 - 0.75) / 2); the smallest is Q(0, ALERT) = -4.1
    // (layer 0: -1 - 0.1 + u(0) = -4.1; layers 1, 2: -0.1 + (-4)).
    let max = v["values"]["max"].as_f64().unwrap();
    let min = v["values"]["min"].as_f64().unwrap();
    assert_eq!(max, -0.75);
    assert!((min + 4.1).abs() < 1e-6, "{min}");
}

#[test]
fn info_text_and_expect_hash() {
    let dir = tempfile::TempDir::new().unwrap();
    let path = write_table(dir.path());
    let p = path.to_str().unwrap();
    let out = casx(&["table", "info", p]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("COC, ALERT") && text.contains("0xfeedbeef00000042"),
        "{text}"
    );
    assert!(
        casx(&["table", "info", p, "--expect-hash", "0xfeedbeef00000042"])
            .status
            .success()
    );
    let out = casx(&["table", "info", p, "--expect-hash", "0x1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("logic configuration hash"));
}

#[test]
fn export_npy_writes_the_values() {
    let dir = tempfile::TempDir::new().unwrap();
    let path = write_table(dir.path());
    let npy = dir.path().join("small.npy");
    let out = casx(&[
        "table",
        "export",
        path.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&npy).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let dict = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(dict.contains("'shape': (3, 2, 3, 2)"), "{dict}");
    let table = casx_mdp::QTable::open(&path, Some(HASH)).unwrap();
    let data = &bytes[10 + header_len..];
    assert_eq!(data, bytemuck_le(table.values()).as_slice());
}

fn bytemuck_le(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

#[test]
fn bad_files_exit_2_with_the_reason() {
    let dir = tempfile::TempDir::new().unwrap();
    let path = write_table(dir.path());
    let missing = dir.path().join("missing.casxq");
    let out = casx(&["table", "info", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 1] ^= 0xff;
    std::fs::write(&path, &bytes).unwrap();
    let out = casx(&["table", "info", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("payload checksum mismatch"), "{stderr}");
    let out = casx(&[
        "table",
        "export",
        path.to_str().unwrap(),
        "--npy",
        dir.path().join("x.npy").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.path().join("x.npy").exists());
}
