//! Q-table files: round trip (memory-mapped and owned), each corruption's own error, `.npy` export.

use std::path::Path;

use casx_mdp::MdpError;
use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::table::{FORMAT_VERSION, MAGIC, QTable, TableHeader};

const HASH: u64 = 0x0123_4567_89ab_cdef;

fn sample_table() -> QTable {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("r", vec![0.0, 500.0, 510.0, 2000.0]).unwrap(),
        Axis::linspace("theta", -std::f64::consts::PI, std::f64::consts::PI, 5).unwrap(),
        Axis::continuous("v_own", vec![200.0]).unwrap(),
        Axis::discrete("prev", 3).unwrap(),
    ])
    .unwrap();
    let header = TableHeader {
        state_grid: grid,
        action_names: vec!["COC".into(), "WL".into(), "WR".into()],
        tau_values: vec![0.0, 1.0, 5.0],
        logic_hash: HASH,
        metadata: "kind = \"horizontal\"\nname = \"test\"\n[grid]\nr = [0, 500, 510, 2000]\n"
            .into(),
    };
    let n = 3 * 4 * 5 * 3 * 3;
    let values = (0..n).map(|i| (i as f32 * 0.731).sin() - 0.25).collect();
    QTable::new(header, values).unwrap()
}

fn write_sample(dir: &Path) -> (QTable, std::path::PathBuf) {
    let table = sample_table();
    let path = dir.join("t.casxq");
    table.write(&path).unwrap();
    (table, path)
}

#[test]
fn round_trip_mapped_and_owned() {
    let dir = tempfile::tempdir().unwrap();
    let (table, path) = write_sample(dir.path());
    // Only the final file remains (the temporary was renamed).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    for (mapped, read) in [
        (true, QTable::open(&path, Some(HASH)).unwrap()),
        (false, QTable::read_owned(&path, None).unwrap()),
    ] {
        assert_eq!(
            read.is_memory_mapped(),
            mapped && cfg!(target_endian = "little")
        );
        assert_eq!(read.header(), table.header());
        let a: Vec<u32> = read.values().iter().map(|v| v.to_bits()).collect();
        let b: Vec<u32> = table.values().iter().map(|v| v.to_bits()).collect();
        assert_eq!(a, b);
        assert_eq!(read.q(2, 17, 1), table.q(2, 17, 1));
        assert_eq!(read.value_index(2, 17, 1), (2 * 60 + 17) * 3 + 1);
    }
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], MAGIC);
    let payload_offset = u64::from_le_bytes(bytes[24..32].try_into().unwrap()) as usize;
    assert_eq!(payload_offset % 64, 0);
    assert_eq!(bytes.len(), payload_offset + 4 * table.values().len());
    // Payload is little-endian f32 in the documented layout.
    let i = table.value_index(1, 42, 2);
    let at = payload_offset + 4 * i;
    assert_eq!(
        f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()),
        table.q(1, 42, 2)
    );
}

#[test]
fn truncated_file() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let bytes = std::fs::read(&path).unwrap();
    for keep in [bytes.len() - 1, bytes.len() - 100, 200, 40, 10, 3] {
        std::fs::write(&path, &bytes[..keep]).unwrap();
        let err = QTable::open(&path, Some(HASH)).unwrap_err();
        assert!(
            matches!(err, MdpError::Truncated { .. }),
            "keep {keep}: {err}"
        );
        assert!(err.to_string().contains("truncated"), "{err}");
    }
}

#[test]
fn flipped_payload_byte() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 7] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    let err = QTable::open(&path, Some(HASH)).unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::ChecksumMismatch {
                part: "payload",
                ..
            }
        ),
        "{err}"
    );
    let err = QTable::read_owned(&path, None).unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::ChecksumMismatch {
                part: "payload",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn deferred_payload_check() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let good = QTable::open_deferred(&path, Some(HASH)).unwrap();
    assert!(good.payload_deferred());
    good.verify_payload().unwrap();
    assert!(!QTable::open(&path, Some(HASH)).unwrap().payload_deferred());
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 7] ^= 0x10;
    std::fs::write(&path, &bytes).unwrap();
    // The header is still checked at open; the payload only when asked.
    let table = QTable::open_deferred(&path, Some(HASH)).unwrap();
    let err = table.verify_payload().unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::ChecksumMismatch {
                part: "payload",
                ..
            }
        ),
        "{err}"
    );
    bytes[60] ^= 0x01;
    std::fs::write(&path, &bytes).unwrap();
    let err = QTable::open_deferred(&path, None).unwrap_err();
    assert!(
        matches!(err, MdpError::ChecksumMismatch { part: "header", .. }),
        "{err}"
    );
}

#[test]
fn flipped_header_byte() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[60] ^= 0x01; // inside the header body (the first axis name length)
    std::fs::write(&path, &bytes).unwrap();
    let err = QTable::open(&path, None).unwrap_err();
    assert!(
        matches!(err, MdpError::ChecksumMismatch { part: "header", .. }),
        "{err}"
    );
}

#[test]
fn wrong_magic() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[..8].copy_from_slice(b"\x93NUMPY\x01\x00");
    std::fs::write(&path, &bytes).unwrap();
    let err = QTable::open(&path, None).unwrap_err();
    assert!(matches!(err, MdpError::WrongMagic { .. }), "{err}");
    assert!(err.to_string().contains("not a casx Q table"), "{err}");
}

#[test]
fn unsupported_version() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let err = QTable::open(&path, None).unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::UnsupportedVersion {
                found: 2,
                supported: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn logic_hash_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = write_sample(dir.path());
    let err = QTable::open(&path, Some(HASH ^ 1)).unwrap_err();
    match &err {
        MdpError::LogicMismatch {
            found, expected, ..
        } => {
            assert_eq!(*found, HASH);
            assert_eq!(*expected, HASH ^ 1);
        }
        other => panic!("expected LogicMismatch, got {other}"),
    }
    assert!(err.to_string().contains("re-solve"), "{err}");
    // Without an expectation the same file opens.
    assert!(QTable::open(&path, None).is_ok());
}

#[test]
fn inconsistent_tables_are_refused() {
    let t = sample_table();
    let mut header = t.header().clone();
    let err = QTable::new(header.clone(), vec![0.0; 3]).unwrap_err();
    assert!(matches!(err, MdpError::InvalidTable { .. }), "{err}");
    header.tau_values = vec![1.0, 1.0, 2.0];
    let n = header.value_count().unwrap();
    assert!(matches!(
        QTable::new(header, vec![0.0; n]),
        Err(MdpError::InvalidTable { .. })
    ));
}

/// Parse the `.npy` header by hand (as numpy would) and compare the data with the table layout.
#[test]
fn npy_export_matches_the_layout() {
    let dir = tempfile::tempdir().unwrap();
    let table = sample_table();
    let path = dir.path().join("q.npy");
    table.export_npy(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let dict = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    // (n_tau, prev, v_own, theta, r, n_actions): the state axes reversed, C order.
    assert!(dict.contains("'shape': (3, 3, 1, 5, 4, 3)"), "{dict}");
    assert!(
        dict.contains("'descr': '<f4'") && dict.contains("'fortran_order': False"),
        "{dict}"
    );
    let data = &bytes[10 + header_len..];
    assert_eq!((10 + header_len) % 64, 0);
    assert_eq!(data.len(), 4 * table.values().len());
    // Element [tau=2, prev=1, v=0, theta=3, r=2, a=1] in C order equals q(2, state, 1) with
    // state = r + 4 theta + 20 v + 20 prev (v_own has one point, so prev's stride is 20).
    // Shape (3, 3, 1, 5, 4, 3); the v_own index is 0 and its length 1.
    let c_index = ((((2 * 3 + 1) * 5 + 3) * 4 + 2) * 3) + 1;
    let state = 2 + 4 * 3 + 20;
    let got = f32::from_le_bytes(data[4 * c_index..4 * c_index + 4].try_into().unwrap());
    assert_eq!(got, table.q(2, state, 1));
}

#[test]
fn stats_and_tau_grid() {
    let grid = RectilinearGrid::new(vec![Axis::discrete("s", 2).unwrap()]).unwrap();
    let header = TableHeader {
        state_grid: grid,
        action_names: vec!["a".into(), "b".into()],
        tau_values: vec![0.0, 10.0],
        logic_hash: 0,
        metadata: String::new(),
    };
    let t = QTable::new(header, vec![-1.0, 2.0, 0.5, f32::NAN, 3.0, -4.0, 0.0, 1.0]).unwrap();
    let s = t.stats();
    assert_eq!((s.min, s.max, s.count, s.nan_count), (-4.0, 3.0, 8, 1));
    assert!((s.mean - 1.5 / 7.0).abs() < 1e-12);
    let g = t.tau_grid().unwrap();
    assert_eq!(g.dims(), 2);
    assert_eq!(g.axis(1).cuts().unwrap(), &[0.0, 10.0]);
    assert_eq!(g.len() * t.n_actions(), t.values().len());
}
