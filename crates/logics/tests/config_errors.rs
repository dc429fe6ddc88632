//! Configuration errors name the file, the key and the reason.

use casx_logics::LogicConfig;
use casx_logics::presets::preset;

fn edited(preset_name: &str, from: &str, to: &str) -> String {
    let text = preset(preset_name).unwrap().toml;
    assert!(text.contains(from), "`{from}` not in {preset_name}");
    text.replacen(from, to, 1)
}

fn error_of(text: &str) -> String {
    LogicConfig::from_toml_str(text, "my.toml")
        .unwrap_err()
        .to_string()
}

#[test]
fn unknown_keys_are_rejected_with_their_name_and_line() {
    let e = error_of(&edited(
        "hcas-v6",
        "discount = 1.0",
        "discount = 1.0\ndiscont = 0.9",
    ));
    assert!(
        e.starts_with("my.toml: ") && e.contains("discont") && e.contains("line"),
        "{e}"
    );
    let e = error_of(&edited(
        "vertical-tiny",
        "coc_bonus = 1e-9",
        "coc_bonus = 1e-9\nbonus = 2",
    ));
    assert!(e.contains("unknown field `bonus`"), "{e}");
}

#[test]
fn wrong_types_are_rejected() {
    let e = error_of(&edited(
        "speed-tiny",
        "tau_layers = 10",
        "tau_layers = \"ten\"",
    ));
    assert!(
        e.starts_with("my.toml: ") && e.contains("tau_layers"),
        "{e}"
    );
    let e = error_of(&edited(
        "hcas-v6",
        "response = \"previous-advisory\"",
        "response = \"later\"",
    ));
    assert!(e.contains("later"), "{e}");
}

#[test]
fn inconsistent_values_name_the_key_path() {
    let e = error_of(&edited(
        "hcas-v6",
        "0.0, 25.0, 50.0, 75.0",
        "0.0, 25.0, 75.0, 50.0",
    ));
    assert_eq!(
        e,
        "my.toml: key `grid.r_ft.values[3]`: cut points must be strictly increasing, but 50 follows 75"
    );
    let e = error_of(&edited(
        "hcas-v6",
        "own_turn_rates_deg_s = [1.5, 2.0, 1.25]\nprobabilities = [0.5, 0.25, 0.25]",
        "own_turn_rates_deg_s = [1.5, 2.0, 1.25]\nprobabilities = [0.5, 0.25, 0.3]",
    ));
    assert!(
        e.contains("key `actions[1].probabilities`") && e.contains("sum to 1"),
        "{e}"
    );
    let e = error_of(&edited(
        "hcas-v6",
        "turn_rates_deg_s = [0.0, 1.5, -1.5]\nprobabilities = [0.34, 0.33, 0.33]",
        "turn_rates_deg_s = [0.0, 1.5]\nprobabilities = [0.34, 0.33, 0.33]",
    ));
    assert!(
        e.contains("key `intruder.probabilities`") && e.contains("pair up"),
        "{e}"
    );
    let e = error_of(&edited(
        "vcas-dasc",
        "allowed_next = [\"COC\", \"DNC\", \"DND\", \"DES1500\", \"CL1500\"]",
        "allowed_next = [\"COC\", \"DNX\"]",
    ));
    assert!(
        e.contains("key `actions[0].allowed_next[1]`") && e.contains("DNX"),
        "{e}"
    );
    let e = error_of(&edited(
        "speed-tiny",
        "accel_g = -0.0625",
        "accel_g = 0.0625",
    ));
    assert!(e.contains("key `actions[1].sense`"), "{e}");
    let e = error_of(&edited("speed-tiny", "discount = 1.0", "discount = 1.5"));
    assert!(e.contains("key `solve.discount`"), "{e}");
    let e = error_of(&edited("vertical-tiny", "name = \"DNC\"", "name = \"COC\""));
    assert!(e.contains("duplicate action name `COC`"), "{e}");
    let e = error_of(&edited(
        "horizontal-tiny",
        "theta_rad = { linrange = [[-3.141592653589793, 3.141592653589793, 13]] }",
        "theta_rad = { linrange = [[-3.141592653589793, 3.141592653589793, 13]], values = [0.0] }",
    ));
    assert!(
        e.contains("key `grid.theta_rad`") && e.contains("not both"),
        "{e}"
    );
}

#[test]
fn a_missing_file_names_its_path() {
    let e = LogicConfig::from_file(std::path::Path::new("/nonexistent/logic.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/logic.toml"), "{e}");
}
