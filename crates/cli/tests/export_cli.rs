//! `casx bench --export-mdp`: the exported CSR rows and rewards, run through a plain backward
//! induction here (what `scripts/bench_numpy_solve.py` does with NumPy), give the table of
//! `casx solve` bit for bit, for shared rows (`horizontal-tiny`) and per-action rows
//! (`speed-tiny`).

use std::path::Path;
use std::process::Command;

fn ok(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_casx"))
        .args(args)
        .output()
        .expect("run casx");
    assert!(
        out.status.success(),
        "casx {args:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The data bytes of a `.npy` file with the expected type string.
fn npy(path: &Path, descr: &str) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "{}", path.display());
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.contains(&format!("'descr': '{descr}'")), "{header}");
    assert_eq!((10 + header_len) % 64, 0, "data 64-byte aligned");
    bytes[10 + header_len..].to_vec()
}

fn f64s(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn meta(dir: &Path, key: &str) -> String {
    let text = std::fs::read_to_string(dir.join("mdp.txt")).unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix(key)?.strip_prefix(" = "))
        .unwrap_or_else(|| panic!("no `{key}` in mdp.txt:\n{text}"))
        .to_string()
}

#[test]
fn exported_rows_and_rewards_reproduce_the_solved_table_bitwise() {
    let dir = tempfile::TempDir::new().unwrap();
    for logic in ["horizontal-tiny", "speed-tiny"] {
        let export = dir.path().join(format!("{logic}-export"));
        let table = dir.path().join(format!("{logic}.casxq"));
        ok(&[
            "bench",
            "--export-mdp",
            export.to_str().unwrap(),
            "--logic",
            logic,
        ]);
        ok(&["solve", "--logic", logic, "--out", table.to_str().unwrap()]);
        let n: usize = meta(&export, "n_states").parse().unwrap();
        let a: usize = meta(&export, "n_actions").parse().unwrap();
        let n_tau: usize = meta(&export, "n_tau").parse().unwrap();
        let warm: usize = meta(&export, "warm_start_iterations").parse().unwrap();
        let discount: f64 = meta(&export, "discount").parse().unwrap();
        let reward_layers: usize = meta(&export, "reward_layers").parse().unwrap();
        let rewards = f64s(&npy(&export.join("rewards.npy"), "<f8"));
        assert_eq!(rewards.len(), reward_layers * n * a);
        let rows: Vec<(Vec<i64>, Vec<u32>, Vec<f32>)> = (0..a)
            .map(|action| {
                let p = npy(&export.join(format!("indptr-{action}.npy")), "<i8");
                let i = npy(&export.join(format!("indices-{action}.npy")), "<u4");
                let d = npy(&export.join(format!("data-{action}.npy")), "<f4");
                let indptr: Vec<i64> = p
                    .chunks_exact(8)
                    .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                let indices = i
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                let data = d
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                assert_eq!(indptr.len(), n + 1);
                (indptr, indices, data)
            })
            .collect();
        // Backward induction as the solver documents it: U = 0, the warm-up, then the layers.
        let mut u = vec![0.0f64; n];
        let mut q_table = Vec::with_capacity(n_tau * n * a);
        for step in 0..warm + n_tau {
            let layer = step.saturating_sub(warm);
            let r = &rewards[layer.min(reward_layers - 1) * n * a..][..n * a];
            let mut next = vec![f64::NEG_INFINITY; n];
            let mut q_layer = vec![0.0f32; n * a];
            for s in 0..n {
                for (action, (indptr, indices, data)) in rows.iter().enumerate() {
                    let mut sum = 0.0f64;
                    for k in indptr[s] as usize..indptr[s + 1] as usize {
                        sum += f64::from(data[k]) * u[indices[k] as usize];
                    }
                    let q = r[s * a + action] + discount * sum;
                    next[s] = if q > next[s] { q } else { next[s] };
                    q_layer[s * a + action] = q as f32;
                }
            }
            u = next;
            if step >= warm {
                q_table.extend(q_layer);
            }
        }
        let file = std::fs::read(&table).unwrap();
        let payload = &file[file.len() - 4 * q_table.len()..];
        let expected: Vec<u8> = q_table.iter().flat_map(|q| q.to_le_bytes()).collect();
        assert!(payload == expected.as_slice(), "{logic}: the tables differ");
    }
}
