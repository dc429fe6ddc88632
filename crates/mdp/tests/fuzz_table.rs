//! Fuzz target that stays (issue 23): the Q-table file (`.casxq`) reader on mutated valid
//! tables (bits flipped, bytes set, truncated, deleted, inserted, spliced), raw and with the
//! header and payload CRC-32s made right again so that the header decoder meets the damage.
//! Each case must end in a table that is what it says, or an error, never a panic.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::table::{QTable, TableHeader};
use proptest::prelude::*;

use casx_testutil::fuzz::{apply, config, mutations};

/// A valid table, made once (writing it syncs the file, which would dominate a case's time).
fn valid_table() -> Vec<u8> {
    static VALID: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    VALID.get_or_init(make_valid_table).clone()
}

fn make_valid_table() -> Vec<u8> {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("r", vec![0.0, 500.0, 510.0, 2000.0]).unwrap(),
        Axis::continuous("theta", vec![-3.0, 0.0, 1.5, 2.0, 3.0]).unwrap(),
        Axis::discrete("prev", 3).unwrap(),
    ])
    .unwrap();
    let header = TableHeader {
        state_grid: grid,
        action_names: vec!["COC".into(), "WL".into(), "WR".into()],
        tau_values: vec![0.0, 1.0],
        logic_hash: 7,
        metadata: "kind = \"horizontal\"\n".into(),
    };
    let values = (0..2 * 60 * 3).map(|i| (i as f32 * 0.731).sin()).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.casxq");
    QTable::new(header, values).unwrap().write(&path).unwrap();
    std::fs::read(path).unwrap()
}

fn u64_at(bytes: &[u8], k: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(k..k + 8)?.try_into().ok()?))
}

/// Rewrites the header CRC (bytes 16 .. 48 + body_len) and the payload CRC (from the payload
/// offset to the end) of a mutated file, where its fields still allow it.
fn repair_checksums(bytes: &mut [u8]) {
    if bytes.len() < 48 {
        return;
    }
    if let Some(offset) = u64_at(bytes, 24).map(|v| v as usize)
        && offset <= bytes.len()
    {
        let crc = crc32fast::hash(&bytes[offset..]);
        bytes[40..44].copy_from_slice(&crc.to_le_bytes());
    }
    if let Some(body) = u64_at(bytes, 16).map(|v| v as usize)
        && body <= bytes.len() - 48
    {
        let crc = crc32fast::hash(&bytes[16..48 + body]);
        bytes[12..16].copy_from_slice(&crc.to_le_bytes());
    }
}

/// An accepted table is what its header says: its values are there and every lookup works.
fn check(bytes: &[u8]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.casxq");
    std::fs::write(&path, bytes).unwrap();
    for table in [QTable::open(&path, None), QTable::read_owned(&path, None)] {
        let Ok(table) = table else { continue };
        let n = table.n_tau() * table.n_states() * table.n_actions();
        assert_eq!(table.values().len(), n);
        for tau in 0..table.n_tau() {
            assert_eq!(table.layer(tau).len(), table.n_states() * table.n_actions());
        }
        if n > 0 {
            let _ = table.q(
                table.n_tau() - 1,
                table.n_states() - 1,
                table.n_actions() - 1,
            );
        }
        let _ = table.tau_grid();
        let _ = table.stats();
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_tables_are_read_or_refused(edits in mutations()) {
        let mut bytes = valid_table();
        for m in &edits {
            apply(&mut bytes, m);
        }
        check(&bytes);
    }

    #[test]
    fn damaged_tables_with_valid_checksums_are_read_or_refused(edits in mutations()) {
        let mut bytes = valid_table();
        for m in &edits {
            apply(&mut bytes, m);
        }
        repair_checksums(&mut bytes);
        check(&bytes);
    }
}

#[test]
fn the_valid_table_reads_back_and_repairing_changes_nothing() {
    let bytes = valid_table();
    let mut repaired = bytes.clone();
    repair_checksums(&mut repaired);
    assert_eq!(repaired, bytes);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.casxq");
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(QTable::open(&path, Some(7)).unwrap().n_states(), 60);
}
