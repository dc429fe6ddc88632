//! `casx solve --backend slurm` on a real Slurm cluster (`scripts/slurm-local.sh` starts a
//! single-node one): one job array per step with `afterok` dependencies, the assembly as the last
//! job, and the table equal byte for byte to the in-memory solve.
//!
//! Where Slurm is not running the test fails with the reason when `CASX_REQUIRE_SLURM=1` (CI)
//! and is skipped with the reason printed otherwise.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

/// `None` when a Slurm cluster answers, or why not.
fn slurm_missing() -> Option<String> {
    let out = match Command::new("sinfo").args(["-h", "-o", "%T"]).output() {
        Ok(out) => out,
        Err(e) => {
            return Some(format!(
                "`sinfo` cannot run ({e}): Slurm is not installed (run scripts/slurm-local.sh)"
            ));
        }
    };
    let states = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Some(format!(
            "`sinfo` failed: {} (start the cluster with scripts/slurm-local.sh)",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    if !states
        .lines()
        .any(|s| matches!(s.trim(), "idle" | "mixed" | "allocated"))
    {
        return Some(format!(
            "no Slurm node is up (sinfo node states: {:?}; scripts/slurm-local.sh starts one)",
            states.trim()
        ));
    }
    None
}

fn require_slurm() -> bool {
    match slurm_missing() {
        None => true,
        Some(reason) => {
            assert!(
                std::env::var("CASX_REQUIRE_SLURM").as_deref() != Ok("1"),
                "CASX_REQUIRE_SLURM=1 but {reason}"
            );
            eprintln!("skipping the Slurm test: {reason}");
            false
        }
    }
}

fn run_with_deadline(args: &[&str], deadline: Duration) -> std::process::Output {
    let mut child = Command::new(CASX)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run casx");
    let started = Instant::now();
    while child.try_wait().expect("wait for casx").is_none() {
        if started.elapsed() > deadline {
            child.kill().ok();
            let out = child.wait_with_output().expect("casx output");
            panic!(
                "casx {args:?} did not finish within {deadline:?} (Slurm jobs pending?):\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    child.wait_with_output().expect("casx output")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn slurm_backend_solves_a_tiny_logic_bitwise_as_the_local_solve() {
    if !require_slurm() {
        return;
    }
    // Slurm's jobs read the work directory from another process tree: a real directory, not a
    // private tmpfs, and the test's own binary.
    let dir = tempfile::TempDir::new().unwrap();
    // The horizontal-tiny preset with fewer steps (the scheduler's latency per dependent job is
    // seconds): 2 warm-up iterations and 4 tau layers, 6 job arrays.
    let preset = include_str!("../../logics/src/presets/horizontal-tiny.toml");
    let text = preset
        .replace("tau_layers = 21", "tau_layers = 4")
        .replace("warm_start_iterations = 10", "warm_start_iterations = 2")
        .replace(
            "name = \"horizontal-tiny\"",
            "name = \"horizontal-tiny-slurm\"",
        );
    assert_ne!(text, preset);
    let logic = dir.path().join("logic.toml");
    std::fs::write(&logic, text).unwrap();
    let sbatch = dir.path().join("sbatch.toml");
    std::fs::write(&sbatch, "time = \"00:10:00\"\ncpus_per_task = 1\n").unwrap();

    let local = dir.path().join("local.casxq");
    let out = run_with_deadline(
        &["solve", "--logic", s(&logic), "--out", s(&local)],
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let work = dir.path().join("work");
    let table = dir.path().join("slurm.casxq");
    let out = run_with_deadline(
        &[
            "solve",
            "--logic",
            s(&logic),
            "--backend",
            "slurm",
            "--work",
            s(&work),
            "--shards",
            "3",
            "--sbatch-config",
            s(&sbatch),
            "--out",
            s(&table),
            "--wait",
        ],
        Duration::from_secs(600),
    );
    assert!(
        out.status.success(),
        "casx solve --backend slurm failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // The scripts are in the work directory for a person to read and resubmit.
    let step0 = std::fs::read_to_string(work.join("slurm/step-0000.sbatch")).unwrap();
    assert!(step0.contains("#SBATCH --array=0-2"), "{step0}");
    assert!(step0.contains("#SBATCH --time=00:10:00"), "{step0}");
    assert!(
        step0.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\" --layer 0"),
        "{step0}"
    );
    assert!(work.join("slurm/assemble.sbatch").is_file());
    let submit = std::fs::read_to_string(work.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok"), "{submit}");
    // Every task of every step ran as a Slurm job and logged its shard.
    for step in 0..6 {
        for task in 0..3 {
            let log = work.join(format!("slurm/logs/step-{step:04}-{task}.log"));
            let text =
                std::fs::read_to_string(&log).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
            assert!(
                text.contains(&format!("step {step} shard {task}/3")),
                "{}: {text}",
                log.display()
            );
        }
    }
    assert!(
        std::fs::read(&table).unwrap() == std::fs::read(&local).unwrap(),
        "the Slurm table differs from the local solve"
    );

    // A failing task stops the chain (the later jobs are cancelled, `--kill-on-invalid-dep`)
    // and the submitter reports the task's error: here a foreign file where step 0's markers go.
    let bad_work = dir.path().join("bad-work");
    std::fs::create_dir_all(bad_work.join("step-0000")).unwrap();
    std::fs::write(
        bad_work.join("step-0000/shard-0000-of-0003.done"),
        "garbage\n",
    )
    .unwrap();
    let bad_table = dir.path().join("bad.casxq");
    let out = run_with_deadline(
        &[
            "solve",
            "--logic",
            s(&logic),
            "--backend",
            "slurm",
            "--work",
            s(&bad_work),
            "--shards",
            "3",
            "--sbatch-config",
            s(&sbatch),
            "--out",
            s(&bad_table),
            "--wait",
        ],
        Duration::from_secs(300),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a failed chain must fail: {err}");
    assert!(
        err.contains("shard-0000-of-0003.done") && err.contains("not a shard marker"),
        "{err}"
    );
    assert!(!bad_table.exists());
}
