//! The flight flags of `casx simulate`, `casx trace` and `casx stress` (the logics flown, the
//! simulation settings, the tables), flattened into each, and the library's flight
//! configuration built from them in one place.

use anyhow::{Context, bail};
use casx_sim::{AltimetryMode, LogicSelection, SimConfig, TableLogic, load_tables};
use clap::{Arg, Args, ValueEnum};
use std::path::Path;

/// Which logics fly and how: the flags the three flight commands share.
#[derive(Debug, Args)]
pub struct FlightArgs {
    /// The ownship's logics: `none`, or letters S, H, V joined by `+` (for example `S+H`).
    #[arg(long, value_name = "LOGICS")]
    pub own: String,
    /// The intruder: `unequipped`, or its logics (coordinated with the ownship's).
    #[arg(long, value_name = "unequipped|LOGICS", default_value = "unequipped")]
    pub intruder: String,
    /// Belief samples per QMDP query.
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub belief_samples: usize,
    /// Altimetry error: `analytic` (exact P(NMAC), DEGAS post mode), `sampled` (a bias drawn per
    /// aircraft), `none`.
    #[arg(long, value_enum, default_value_t = AltimetryArg::Analytic)]
    pub altimetry: AltimetryArg,
    /// The pilot's response delays: `FIRST,SUBSEQUENT` in seconds (fixed; the default is the
    /// classic ACAS X pilot, `5,3`), or `markov` (VerticalCAS's geometric delays, means 5 s and
    /// 3 s). For sensitivity studies: the logics' tables are solved for their own response model.
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
}

/// The closed loop's settings `casx simulate` and `casx trace` also take (`casx stress` flies
/// the defaults).
#[derive(Debug, Args)]
pub struct LoopArgs {
    /// Do not coordinate senses between two equipped aircraft.
    #[arg(long)]
    pub no_coordination: bool,
    /// Surveillance reports (one a second) before a track is established and the logics are
    /// queried; 1 queries on the first report.
    #[arg(long, value_name = "N", default_value_t = SimConfig::default().track_initiation_reports)]
    pub track_initiation: u32,
    /// Change one online setting of a dimension's table for this run: `DIM.KEY=VALUE`, with DIM
    /// `speed`, `horizontal` or `vertical` and KEY a setting of its `[online]` section (for
    /// example `horizontal.alert_threshold=0.02`). Repeat for several. The table is not changed.
    #[arg(long = "online", value_name = "DIM.KEY=VALUE")]
    pub online: Vec<String>,
}

/// `--altimetry` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AltimetryArg {
    /// Exact P(NMAC) over the Laplace biases.
    Analytic,
    /// A sampled bias per aircraft.
    Sampled,
    /// No altimetry error.
    None,
}

/// The briefer help `casx trace` gives the shared flags (it points to `casx simulate`).
pub(crate) const TRACE_HELP: &[(&str, &str)] = &[
    (
        "own",
        "The ownship's logics: `none`, or letters S, H, V joined by `+`",
    ),
    ("altimetry", ALTIMETRY_AS_SIMULATE),
    ("pilot_delay", PILOT_DELAY_BRIEF),
    (
        "track_initiation",
        "Surveillance reports before a track is established and the logics are queried",
    ),
    (
        "online",
        "Change one online setting of a dimension's table: `DIM.KEY=VALUE` (as for `casx simulate`)",
    ),
];

/// The briefer help `casx stress` gives the shared flags.
pub(crate) const STRESS_HELP: &[(&str, &str)] = &[
    ("own", "The ownship's logics: letters S, H, V joined by `+`"),
    ("intruder", "The intruder: `unequipped`, or its logics"),
    ("altimetry", ALTIMETRY_AS_SIMULATE),
    ("pilot_delay", PILOT_DELAY_BRIEF),
];

const ALTIMETRY_AS_SIMULATE: &str =
    "Altimetry error: `analytic`, `sampled`, `none` (as for `casx simulate`)";
const PILOT_DELAY_BRIEF: &str =
    "The pilot's response delays: `FIRST,SUBSEQUENT` in seconds, or `markov`";

/// Sets the help of the flags `texts` names (`#[command(mut_args(...))]`).
pub(crate) fn help_from(texts: &'static [(&str, &str)]) -> impl FnMut(Arg) -> Arg {
    move |arg| match texts.iter().find(|(id, _)| arg.get_id() == *id) {
        Some((_, help)) => arg.help(*help),
        None => arg,
    }
}

/// Parse `--pilot-delay`.
pub(crate) fn parse_pilot_delay(text: &str) -> anyhow::Result<casx_dynamics::DelayModel> {
    casx_dynamics::DelayModel::parse(text).context("--pilot-delay")
}

impl FlightArgs {
    /// The ownship's and the intruder's logics.
    pub fn logics(&self) -> anyhow::Result<(LogicSelection, LogicSelection)> {
        let own = self.own.parse().context("--own")?;
        if self.intruder.trim().eq_ignore_ascii_case("unequipped") {
            return Ok((own, LogicSelection::NONE));
        }
        Ok((own, self.intruder.parse().context("--intruder")?))
    }

    /// The simulation settings, validated; `tuning` `None` flies the closed loop's defaults.
    pub fn config(&self, tuning: Option<&LoopArgs>) -> anyhow::Result<SimConfig> {
        let defaults = SimConfig::default();
        let config = SimConfig {
            belief_samples: self.belief_samples,
            altimetry: match self.altimetry {
                AltimetryArg::Analytic => AltimetryMode::Analytic,
                AltimetryArg::Sampled => AltimetryMode::Sampled,
                AltimetryArg::None => AltimetryMode::None,
            },
            coordination: tuning.is_none_or(|t| !t.no_coordination),
            track_initiation_reports: tuning
                .map_or(defaults.track_initiation_reports, |t| t.track_initiation),
            pilot: casx_dynamics::PilotConfig {
                delay: parse_pilot_delay(&self.pilot_delay)?,
                ..casx_dynamics::PilotConfig::classic()
            },
            ..defaults
        };
        config.validate()?;
        Ok(config)
    }

    /// The tables of both aircraft's logics from `dir`, with the `--online` settings `online`
    /// applied for this run (none when no logic flies).
    pub fn tables(
        &self,
        (own, intruder): (LogicSelection, LogicSelection),
        dir: Option<&Path>,
        online: &[String],
    ) -> anyhow::Result<[Option<TableLogic>; 3]> {
        let mut wanted = own;
        for d in intruder.dimensions() {
            wanted.active[d.slot()] = true;
        }
        if !wanted.any() {
            if let Some(text) = online.first() {
                bail!("--online `{text}`: no logic is flown in this run");
            }
            return Ok([None, None, None]);
        }
        let Some(dir) = dir else {
            bail!(
                "--tables DIR is needed for logics {own} (own) / {} (intruder)",
                self.intruder
            );
        };
        let mut tables = load_tables(dir, wanted)
            .context("--tables (solve a missing table with `casx solve`)")?;
        for text in online {
            casx_sweep::simulation::apply_online_setting(&mut tables, text)
                .map_err(|e| anyhow::anyhow!("--online {e}"))?;
        }
        Ok(tables)
    }
}
