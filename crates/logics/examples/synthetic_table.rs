//! Write a logic table of about a given size with placeholder values, without solving it: the
//! grid of a preset with its range axis refined until the file reaches the size. For measuring
//! what opening and querying a large table costs (docs/decisions/python.md); the values are not
//! a policy.
//!
//! `cargo run --release -p casx-logics --example synthetic_table -- horizontal 3e9 big.casxq`
use casx_logics::{LogicConfig, LogicMdp};
use casx_mdp::model::StateSpace;
use casx_mdp::table::{QTable, TableHeader};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, preset, bytes, out] = args.as_slice() else {
        eprintln!("usage: synthetic_table PRESET BYTES OUT.casxq");
        std::process::exit(2);
    };
    let target: f64 = bytes.parse().expect("BYTES is a number");
    let base = casx_logics::presets::preset_config(preset).expect("preset");
    let mdp = LogicMdp::new(&base).expect("preset MDP");
    let grid = mdp.state_grid();
    let first = grid.axes()[0].clone();
    let per_cut =
        4 * base.action_names().len() * base.solve().tau_layers * (grid.len() / first.len());
    let cuts = (target / per_cut as f64).ceil().max(2.0) as usize;
    let last = first.cuts().and_then(|c| c.last().copied()).unwrap_or(1.0);
    // The first axis (range, or relative altitude) with `cuts` even cut points over its span.
    let mut table: toml::Table = toml::from_str(&base.canonical_toml()).expect("canonical TOML");
    let grid_table = table
        .get_mut("grid")
        .and_then(|g| g.as_table_mut())
        .expect("[grid]");
    // The grid keys are the axis names (`r_ft`, `h_ft`).
    let key = first.name().to_string();
    assert!(grid_table.contains_key(&key), "[grid] has no `{key}`");
    let lo = first.cuts().map_or(0.0, |c| c[0]);
    let mut axis = toml::Table::new();
    axis.insert(
        "linrange".into(),
        toml::Value::Array(vec![toml::Value::Array(vec![
            toml::Value::Float(lo),
            toml::Value::Float(last),
            toml::Value::Integer(cuts as i64),
        ])]),
    );
    grid_table.insert(key, toml::Value::Table(axis));
    table.insert(
        "name".into(),
        toml::Value::String(format!("{preset}-synthetic")),
    );
    let text = toml::to_string(&table).expect("TOML");
    let config = LogicConfig::from_toml_str(&text, "synthetic").expect("synthetic config");
    let mdp = LogicMdp::new(&config).expect("synthetic MDP");
    let header = TableHeader {
        state_grid: mdp.state_grid().clone(),
        action_names: config.action_names(),
        tau_values: config.solve().tau_values(),
        logic_hash: config.config_hash(),
        metadata: config.table_metadata(),
    };
    let count = header.value_count().expect("size");
    let values: Vec<f32> = (0..count).map(|i| -((i % 997) as f32) * 1e-3).collect();
    let table = QTable::new(header, values).expect("table");
    table.write(std::path::Path::new(out)).expect("write");
    println!(
        "{out}: {} states x {} actions x {} layers = {:.3} GB ({cuts} cut points on `{}`)",
        table.n_states(),
        table.n_actions(),
        table.n_tau(),
        (4 * count) as f64 / 1e9,
        first.name()
    );
}
