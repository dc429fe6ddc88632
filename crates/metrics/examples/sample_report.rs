//! Writes a report of synthetic results (every figure, as `casx study` assembles them) to see the
//! renderer without running the study: `cargo run -p casx-metrics --example sample_report -- DIR`.

#[path = "../tests/common/mod.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: sample_report DIR (the directory to write report.html into)")?,
    );
    std::fs::create_dir_all(&dir)?;
    let html = casx_metrics::report::render_html(&common::report())?;
    let path = dir.join("report.html");
    std::fs::write(&path, html)?;
    println!("wrote {}", path.display());
    Ok(())
}
