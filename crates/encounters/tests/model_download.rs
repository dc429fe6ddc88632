//! The model-file download path against a local HTTP server on 127.0.0.1 serving the files from
//! `../shared`, including a corrupted file that must be rejected.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::PathBuf;

use casx_encounters::{EncounterError, MODEL_FILES, ModelLocator, ModelSource, file_sha256};

/// Serves `GET /good/<file>` from `dir` and `GET /bad/<file>` with one byte flipped; anything else
/// is a 404. Returns the base URL.
fn serve(dir: PathBuf) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut request = String::new();
            if reader.read_line(&mut request).is_err() {
                continue;
            }
            loop {
                let mut line = String::new();
                if reader.read_line(&mut line).is_err() || line.trim().is_empty() {
                    break;
                }
            }
            let path = request.split_whitespace().nth(1).unwrap_or("").to_string();
            let body = match path.split_once('/').map(|(_, rest)| rest.split_once('/')) {
                Some(Some(("good", file))) => std::fs::read(dir.join(file)).ok(),
                Some(Some(("bad", file))) => std::fs::read(dir.join(file)).ok().map(|mut b| {
                    b[100] ^= 1;
                    b
                }),
                _ => None,
            };
            let response = match body {
                Some(b) => {
                    let mut r = format!(
                        "HTTP/1.1 200 OK\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                        b.len()
                    )
                    .into_bytes();
                    r.extend(b);
                    r
                }
                None => b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
                    .to_vec(),
            };
            let _ = stream.write_all(&response);
        }
    });
    format!("http://127.0.0.1:{port}")
}

fn locator(cache: PathBuf, base_url: String) -> ModelLocator {
    ModelLocator {
        search_dirs: Vec::new(),
        cache_dir: cache,
        base_url,
        allow_download: true,
    }
}

#[test]
fn downloads_verifies_caches_and_rejects_corruption() {
    let Some(models) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let base = serve(models);
    let cache = tempfile::tempdir().unwrap();
    let cache_dir = cache.path().join("casx").join("models");

    // A corrupted file is rejected and not stored.
    let err = locator(cache_dir.clone(), format!("{base}/bad"))
        .locate("cor_v1.txt")
        .unwrap_err();
    assert!(matches!(err, EncounterError::Checksum { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("does not match the pinned 6a91bdf2"),
        "{err}"
    );
    assert!(!cache_dir.join("cor_v1.txt").exists());

    // A good file is downloaded, verified and stored in the cache ...
    let source = locator(cache_dir.clone(), format!("{base}/good"))
        .locate("cor_v1.txt")
        .unwrap();
    let ModelSource::Downloaded { path, url } = &source else {
        panic!("{source:?}")
    };
    assert_eq!(path, &cache_dir.join("cor_v1.txt"));
    assert!(url.ends_with("/good/cor_v1.txt"));
    assert_eq!(file_sha256(path).unwrap(), MODEL_FILES[0].sha256);
    // ... and found there next time, even with the server gone from the URL.
    let again = locator(cache_dir.clone(), "http://127.0.0.1:9/none".into())
        .locate("cor_v1.txt")
        .unwrap();
    assert_eq!(again, ModelSource::Found(cache_dir.join("cor_v1.txt")));

    // A 404 / unreachable server: the error says which file to put where.
    let err = locator(cache_dir.clone(), format!("{base}/missing"))
        .locate("uncor_1200code_v1.txt")
        .unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("`uncor_1200code_v1.txt` not found") && text.contains("the download failed"),
        "{text}"
    );
    assert!(
        text.contains(
            &cache_dir
                .join("uncor_1200code_v1.txt")
                .display()
                .to_string()
        ),
        "{text}"
    );
}

#[test]
fn offline_error_names_the_file_and_the_place() {
    let cache = tempfile::tempdir().unwrap();
    let mut l = locator(cache.path().to_path_buf(), "http://127.0.0.1:9".into());
    l.allow_download = false;
    l.search_dirs = vec![cache.path().join("explicit")];
    let text = l.locate("cor_v1.txt").unwrap_err().to_string();
    assert!(text.contains("`cor_v1.txt` not found"), "{text}");
    assert!(text.contains("downloads are disabled"), "{text}");
    assert!(
        text.contains(&cache.path().join("cor_v1.txt").display().to_string()),
        "{text}"
    );
    assert!(text.contains("--model-dir"), "{text}");
}

#[test]
fn explicit_directory_wins_and_accepts_the_shared_layout() {
    let Some(models) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let cache = tempfile::tempdir().unwrap();
    let mut l = locator(cache.path().to_path_buf(), "http://127.0.0.1:9".into());
    l.search_dirs = vec![models.parent().unwrap().to_path_buf()];
    assert_eq!(
        l.locate("cor_v1.txt").unwrap(),
        ModelSource::Found(models.join("cor_v1.txt"))
    );
}
