//! A logic of your own in the study: the ACAS sXu-like vertical logic of
//! `examples/custom_variant.rs` (its MDP, solve and online logic are that file's, included as a
//! module) flown by `casx::study` next to the built-in vertical logic, alone and blended with the
//! built-in horizontal logic, on the tiny study's sets.
//!
//! The logic enters through [`casx::study::StudyLogic`]: its tag (`X`), its dimension, how its
//! table is made (solved with `casx::mdp::solver::solve` into the study's `tables/`, reused when
//! there) and the online logic the simulator flies from it. The spec is the built-in
//! `paper-tiny` with the logic named under [`LogicSource::Code`] and the combinations `V`, `X`,
//! `H`, `V+H` and `X+H`; its rows appear in `results.csv` and `report.html` like the built-ins'.
//!
//! Run it with `cargo run --release --example custom_study [OUT_DIR]`; `tests/custom_study.rs`
//! includes this file as a module and checks its rows.
#![forbid(unsafe_code)]

#[allow(dead_code)]
#[path = "custom_variant.rs"]
mod custom_variant;

use casx::mdp::solver::{NoObserver, solve};
use casx::mdp::table::QTable;
use casx::sim::Dimension;
use casx::study::{
    FlownLogic, LogicEntry, LogicSource, SpecChoice, StudyError, StudyLogic, StudyObserver,
    StudyOptions, StudyOutcome, StudySpec,
};
use custom_variant::{SuasVerticalLogic, SuasVerticalMdp};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The sXu-like vertical logic as a study logic.
pub struct SuasStudyLogic {
    mdp: SuasVerticalMdp,
}

impl SuasStudyLogic {
    /// The logic at the example's default costs.
    ///
    /// # Errors
    /// When the MDP's grid cannot be built.
    pub fn new() -> Result<Self, casx::mdp::MdpError> {
        Ok(Self {
            mdp: SuasVerticalMdp::new()?,
        })
    }

    fn error(&self, e: impl std::error::Error + Send + Sync + 'static) -> StudyError {
        StudyError::Logic {
            tag: self.tag().to_string(),
            source: Box::new(e),
        }
    }
}

/// FNV-1a: a digest that stays the same from build to build (unlike the std hasher).
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl StudyLogic for SuasStudyLogic {
    fn tag(&self) -> &str {
        "X"
    }
    fn dimension(&self) -> Dimension {
        Dimension::Vertical
    }
    fn source(&self) -> LogicSource {
        LogicSource::Code("sxu-vertical (examples/custom_study.rs)".into())
    }
    fn fingerprint(&self) -> String {
        // Everything its table depends on: costs, accelerations, altimetry altitude.
        let m = &self.mdp;
        format!(
            "{:016x}",
            fnv1a(&format!(
                "{:?} {} {} {} {:?}",
                m.costs,
                m.own_accel_sigma_fps2,
                m.intruder_accel_sigma_fps2,
                m.altimetry_altitude_ft,
                SuasVerticalMdp::solve_options().tau_values
            ))
        )
    }
    fn table_name(&self) -> String {
        "sxu".into()
    }
    fn table_path(&self, tables: &Path) -> PathBuf {
        tables.join(format!("sxu-{}.casxq", self.fingerprint()))
    }
    fn ensure_table(
        &self,
        tables: &Path,
        observer: &dyn StudyObserver,
    ) -> casx::study::Result<PathBuf> {
        let path = self.table_path(tables);
        if path.exists() && QTable::open(&path, None).is_ok() {
            observer.reused(&format!("table sxu ({})", path.display()));
            return Ok(path);
        }
        observer.step("solving table sxu (examples/custom_study.rs)");
        let solution = solve(
            &self.mdp,
            &SuasVerticalMdp::solve_options(),
            &mut NoObserver,
        )
        .map_err(|e| self.error(e))?;
        // QTable::write goes through a temporary name: an interrupted solve leaves no file.
        solution.table.write(&path).map_err(|e| self.error(e))?;
        Ok(path)
    }
    fn online(&self, table: &Path) -> casx::study::Result<FlownLogic> {
        let table = QTable::open(table, None).map_err(|e| self.error(e))?;
        let logic = SuasVerticalLogic::new(table).map_err(|e| StudyError::Logic {
            tag: self.tag().to_string(),
            source: e.to_string().into(),
        })?;
        Ok(FlownLogic::Code(Box::new(logic)))
    }
}

/// The study's spec: `paper-tiny` without the speed logic, with `X` beside `V`.
///
/// # Errors
/// Never for the built-in spec (it is checked like a file's).
pub fn spec() -> Result<StudySpec, Box<dyn std::error::Error>> {
    let mut spec = StudySpec::builtin("paper-tiny")?;
    spec.name = "custom-study (paper-tiny with the sXu-like vertical logic X)".into();
    spec.logics.retain(|l| l.tag != "S");
    spec.logics.push(LogicEntry {
        tag: "X".into(),
        dimension: Dimension::Vertical,
        source: SuasStudyLogic::new()?.source(),
    });
    spec.combinations = ["none", "V", "X", "H", "V+H", "X+H"]
        .map(String::from)
        .to_vec();
    // One logic per dimension: the custom vertical logic's alerting region beside H's.
    spec.profile = vec!["H".into(), "X".into()];
    Ok(spec)
}

/// Runs the study into `out`.
///
/// # Errors
/// When a step of the study fails.
pub fn run(
    out: &Path,
    observer: &dyn StudyObserver,
) -> Result<StudyOutcome, Box<dyn std::error::Error>> {
    let options = StudyOptions {
        spec: Some(SpecChoice::Given(Box::new(spec()?))),
        ..StudyOptions::new(out)
    };
    let sxu: Arc<dyn StudyLogic> = Arc::new(SuasStudyLogic::new()?);
    Ok(casx::study::run_with(&options, &[sxu], observer)?)
}

/// Prints the steps.
struct Lines;

impl StudyObserver for Lines {
    fn step(&self, what: &str) {
        println!("{what}");
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("casx-custom-study"), PathBuf::from);
    let outcome = run(&out, &Lines)?;
    println!("report: {}", outcome.report.display());
    for row in outcome.rows.iter().filter(|r| r.set == "llcem") {
        println!(
            "  {} {:<5} risk ratio {}  alert rate {:.3}",
            row.equipage,
            row.logics,
            row.risk_ratio
                .map_or("-".to_string(), |v| format!("{v:.4}")),
            row.alert_rate
        );
    }
    Ok(())
}
