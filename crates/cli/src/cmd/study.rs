//! `casx study`: the paper's whole study on built-in defaults (see `crate::study`).

use std::path::PathBuf;
use std::sync::Mutex;

use clap::Args;
use indicatif::ProgressBar;

use crate::study::{StudyObserver, StudyOptions};

/// Arguments of `casx study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Output directory (created; rerunning with the same options resumes it).
    #[arg(long, value_name = "DIR", default_value = "casx-study")]
    pub out: PathBuf,
    /// The quick variant: smaller tables and sets (about 1 minute on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// LLCEM encounters (importance-sampled `llcem-close`).
    #[arg(long, value_name = "N")]
    pub n_llcem: Option<u64>,
    /// OpSuit encounters.
    #[arg(long, value_name = "N")]
    pub n_opsuit: Option<u64>,
    /// Hovering encounters.
    #[arg(long, value_name = "N")]
    pub n_hovering: Option<u64>,
    /// Master seed of the sets, the simulations and the bootstrap.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Directory holding the MIT LL model files (else $CASX_MODEL_DIR, ../shared, the user cache,
    /// then a download).
    #[arg(long, value_name = "DIR")]
    pub model_dir: Option<PathBuf>,
    /// The logics' settings: default (the presets'), paper (for each logic, the point of the
    /// sweep shipped in the repository whose OpSuit alert rate is nearest the paper's) or the
    /// operating_points.json files of casx sweeps (comma-separated, one per logic).
    #[arg(
        long,
        value_name = "default|paper|FILE.json",
        default_value = "default"
    )]
    pub operating_point: String,
}

/// One progress bar per step on stderr (hidden when stderr is not a terminal), and a line per
/// step.
struct TerminalObserver {
    bar: Mutex<Option<ProgressBar>>,
    start: std::time::Instant,
}

impl TerminalObserver {
    fn finish_bar(&self) {
        if let Some(bar) = self.bar.lock().expect("progress lock").take() {
            bar.finish_and_clear();
        }
    }
}

impl StudyObserver for TerminalObserver {
    fn step(&self, what: &str) {
        self.finish_bar();
        eprintln!("[{:>6.1}s] {what}", self.start.elapsed().as_secs_f64());
    }
    fn reused(&self, what: &str) {
        self.finish_bar();
        eprintln!(
            "[{:>6.1}s] reusing {what}",
            self.start.elapsed().as_secs_f64()
        );
    }
    fn warning(&self, what: &str) {
        self.finish_bar();
        eprintln!(
            "[{:>6.1}s] WARNING: {what}",
            self.start.elapsed().as_secs_f64()
        );
    }
    fn progress(&self, done: u64, total: u64) {
        let mut guard = self.bar.lock().expect("progress lock");
        let bar = guard.get_or_insert_with(|| crate::progress::bar(total, ""));
        bar.set_length(total);
        bar.set_position(done);
    }
}

/// Run `casx study`.
pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let options = StudyOptions {
        out: args.out,
        quick: args.quick,
        n_llcem: args.n_llcem,
        n_opsuit: args.n_opsuit,
        n_hovering: args.n_hovering,
        seed: args.seed,
        threads: args.threads,
        model_dir: args.model_dir,
        operating_point: crate::study::OperatingPointChoice::parse(&args.operating_point),
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = options.threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    let observer = TerminalObserver {
        bar: Mutex::new(None),
        start: std::time::Instant::now(),
    };
    let outcome = pool.install(|| crate::study::run(&options, &observer))?;
    observer.finish_bar();
    println!(
        "study done in {:.0} s: {}",
        outcome.wall_s,
        outcome.report.display()
    );
    for row in outcome.rows.iter().filter(|r| r.logics != "none") {
        if row.set == "llcem" || row.set == "hovering" {
            println!(
                "  {:<9} {} {:<6} risk ratio {}  alert rate {:.3}",
                row.set,
                row.equipage,
                row.logics,
                row.risk_ratio
                    .map_or("-".to_string(), |v| format!("{v:.4}")),
                row.alert_rate
            );
        }
    }
    Ok(())
}
