//! `casx bench step` through the real binary: each mode flies the set it is given (the agent's
//! seat answering the logic's own choices flies `casx simulate`'s flights exactly), and bad
//! input is refused by name.

mod common;

use common::{run_err, run_ok, tables_and_set};

fn bench(api: &str, extra: &[&str], tables: &str, set: &str) -> serde_json::Value {
    let mut args = vec![
        "bench",
        "step",
        "--encounters",
        set,
        "--own",
        "H",
        "--tables",
        tables,
        "--api",
        api,
        "--seed",
        "7",
        "--json",
    ];
    args.extend_from_slice(extra);
    serde_json::from_str(&run_ok(&args)).expect("bench step --json prints one JSON object")
}

#[test]
fn each_mode_flies_the_set_and_the_agent_flies_simulates_flights() {
    let (dir, tables, set) = tables_and_set(
        &[("horizontal-tiny", "h.casxq")],
        // Head-on at 16 s from TCA: the tiny horizontal logic resolves most, not all.
        &[
            "--model", "headon", "--n", "30", "--seed", "3", "--param", "tca_s=16",
        ],
    );
    let (t, s) = (tables.to_str().unwrap(), set.to_str().unwrap());
    let simulate = bench("simulate", &[], t, s);
    let agent = bench("agent", &[], t, s);
    let stepper = bench("stepper", &["--commands", "as-given"], t, s);
    for v in [&simulate, &agent, &stepper] {
        assert_eq!(v["encounters"], 30, "{v}");
        assert!(v["seconds"].as_u64().unwrap() > 30 * 10, "{v}");
    }
    assert_eq!(agent["nmacs"], simulate["nmacs"]);
    assert_eq!(agent["min_hsep_sum_ft"], simulate["min_hsep_sum_ft"]);
    assert_eq!(agent["seconds"], simulate["seconds"]);
    // The stepper scores its draws: a finite, negative log-likelihood.
    let ll = stepper["log_likelihood_sum"].as_f64().unwrap();
    assert!(ll.is_finite() && ll < 0.0, "{stepper}");
    assert_eq!(simulate["log_likelihood_sum"], 0.0);
    // The simulate mode is `casx simulate`'s flight: the same NMAC count as its CSV.
    let csv = dir.path().join("sim.csv");
    run_ok(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "H",
        "--tables",
        t,
        "--seed",
        "7",
        "--threads",
        "1",
        "--out",
        csv.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|c| *c == "nmac")
        .expect("an nmac column");
    let nmacs = lines
        .filter(|l| l.split(',').nth(col) == Some("true"))
        .count();
    assert!(
        nmacs > 0,
        "the set must hold NMACs for the count to say anything"
    );
    assert_eq!(simulate["nmacs"].as_u64().unwrap() as usize, nmacs);
    // Bad input, by name.
    let err = run_err(&[
        "bench",
        "step",
        "--encounters",
        s,
        "--own",
        "none",
        "--tables",
        t,
        "--api",
        "stepper",
    ]);
    assert!(err.contains("--own"), "{err}");
    let err = run_err(&[
        "bench",
        "step",
        "--encounters",
        s,
        "--own",
        "V",
        "--tables",
        t,
        "--api",
        "stepper",
    ]);
    assert!(err.contains("--tables"), "{err}");
}
