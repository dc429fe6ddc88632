//! `casx encounters`: generate, inspect and export encounter sets.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use casx_encounters::{
    EncounterError, GenerationObserver, MAX_SET_ENCOUNTERS, ModelLocator, ModelSource, export_set,
    generator_for, set_header, set_info_text, summarize_set, write_set,
};
use clap::{Args, Subcommand};

use crate::progress;

/// Subcommands of `casx encounters`.
#[derive(Debug, Subcommand)]
pub enum EncountersCommand {
    /// Generate an encounter set file (.casxe).
    Generate(GenerateArgs),
    /// Count, weight sum and HMD/VMD/relative-heading histograms of a set.
    Info(InfoArgs),
    /// Export a set to CSV (one row per encounter) and optionally its 1 Hz tracks.
    Export(ExportArgs),
}

/// Arguments of `casx encounters generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The set: llcem, llcem-close, opsuit, hovering, uncor (two fixed-wing tracks of the
    /// uncorrelated model paired by MIT LL's importance sampling), uncor-rotorcraft, headon,
    /// overtake, crossing, or daa:FILE (one encounter per traffic aircraft of a DAIDALUS
    /// scenario; --n caps the count).
    #[arg(long)]
    pub model: String,
    /// Number of encounters (1 to 10^9; the set's estimated size must fit in the free disk
    /// space where it is written).
    #[arg(long)]
    pub n: u64,
    /// Master seed (encounter i depends only on the seed and i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Global index of the first encounter (to write one shard of a larger set).
    #[arg(long, default_value_t = 0)]
    pub first: u64,
    /// Output file.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Directory holding the MIT LL model files (else $CASX_MODEL_DIR, ../shared, the user cache,
    /// then a download).
    #[arg(long)]
    pub model_dir: Option<PathBuf>,
    /// Generator parameter `name=value`, repeatable. Every set takes `tca_s` (the time from the
    /// start to TCA, s); LLCEM and OpSuit also `extension=straight|dbn` (how the aircraft fly
    /// before the model's 50 s window); the geometry sets their geometry (a value may be a
    /// range `lo..hi`). An unknown name is refused with the model's list.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
}

/// Arguments of `casx encounters info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The set file.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `casx encounters export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The set file.
    pub file: PathBuf,
    /// Per-encounter CSV output (`id,weight,hmd_ft,vmd_ft,rel_heading_deg,tca_s` and the model's
    /// variables).
    #[arg(long)]
    pub csv: PathBuf,
    /// 1 Hz tracks CSV output.
    #[arg(long)]
    pub tracks: Option<PathBuf>,
}

/// Run `casx encounters`.
pub fn run(cmd: EncountersCommand) -> anyhow::Result<()> {
    match cmd {
        EncountersCommand::Generate(args) => generate(args),
        EncountersCommand::Info(args) => info(args),
        EncountersCommand::Export(args) => export(args),
    }
}

struct BarObserver(indicatif::ProgressBar);

impl GenerationObserver for BarObserver {
    fn progress(&self, done: u64, _total: u64) {
        self.0.set_position(done);
    }
}

pub(crate) fn report_source(source: &ModelSource) {
    if let ModelSource::Downloaded { path, url } = source {
        crate::note!(
            "downloaded {url}, verified its SHA-256 and stored it at {}",
            path.display()
        );
    }
}

fn parse_params(params: &[String]) -> anyhow::Result<Vec<(String, String)>> {
    params
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .with_context(|| format!("--param `{p}`: expected NAME=VALUE"))
        })
        .collect()
}

/// Refuses an output path that exists and is not a regular file (a directory, a device, a
/// FIFO: the rename that completes the write would replace it), and one whose directory does
/// not exist.
pub(crate) fn check_output_path(path: &Path, flag: &str) -> anyhow::Result<()> {
    casx_mdp::atomic::check_destination(path).map_err(|e| anyhow::anyhow!("{flag} {e}"))
}

/// `casx encounters generate`: the flags checked, then the set written (`write_set`).
fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    if args.n == 0 || args.n > MAX_SET_ENCOUNTERS {
        bail!(
            "--n {}: expected a number of encounters from 1 to {MAX_SET_ENCOUNTERS}",
            args.n
        );
    }
    let pool = super::solve::pool(args.threads)?;
    check_output_path(&args.out, "--out")?;
    let params = parse_params(&args.params)?;
    let locator = ModelLocator::standard(args.model_dir.as_deref());
    let (generator, sources) = generator_for(&args.model, &params, &locator)?;
    sources.iter().for_each(report_source);
    // The library names the value (`first 7: ...`), the flag is `--first`.
    let header =
        set_header(generator.as_ref(), args.seed, args.first, args.n).map_err(|e| match e {
            EncounterError::SetRange { .. } => anyhow::anyhow!("--{e}"),
            e => e.into(),
        })?;
    let count = header.count;
    let bar = progress::bar(count, "encounters");
    let observer = BarObserver(bar.clone());
    let (path, stats) =
        pool.install(|| write_set(generator.as_ref(), &header, &args.out, &observer))?;
    bar.finish_and_clear();
    crate::note!(
        "wrote {count} {} encounters to {} ({stats})",
        header.model,
        path.display()
    );
    Ok(())
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    let (header, summary) = summarize_set(&args.file)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.json {
        let value = serde_json::json!({ "header": header, "summary": summary });
        serde_json::to_writer_pretty(&mut out, &value)?;
        writeln!(out)?;
        return Ok(());
    }
    write!(out, "{}", set_info_text(&args.file, &header, &summary))?;
    Ok(())
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    check_output_path(&args.csv, "--csv")?;
    if let Some(path) = &args.tracks {
        check_output_path(path, "--tracks")?;
    }
    export_set(&args.file, &args.csv, args.tracks.as_deref())?;
    Ok(())
}
