//! The adapter from the logics crate's solved tables ([`casx_logics::OnlineLogic`]) to the
//! simulator's [`AdvisoryLogic`], and the selection of each dimension's table from a directory.

use crate::error::SimError;
use crate::logic::{
    ALL_ACTIONS, ActionMask, AdvisoryInfo, AdvisoryLogic, Dimension, LogicSelection, Maneuver,
    strength_of,
};
use crate::relative::RelativeState;
use casx_dynamics::{SpeedAdvisory, TurnAdvisory, VerticalAdvisory};
use casx_logics::AdvisoryCommand;
use std::io::Read;
use std::path::{Path, PathBuf};

/// The first bytes of a casx Q-table file.
const TABLE_MAGIC: &[u8; 8] = casx_mdp::table::MAGIC;

/// A solved table flown as a logic.
///
/// The physical meaning of each advisory comes from the logic configuration recorded in the
/// table. The dynamics crate's performance model decides how a turn is flown at low speed (the
/// configuration's rotorcraft turn speed is not used), and the pilot model decides the vertical
/// acceleration (g/4 first, g/3 subsequent), not the configuration's `strong` flag.
#[derive(Debug)]
pub struct TableLogic {
    inner: casx_logics::OnlineLogic,
    dimension: Dimension,
    infos: Vec<AdvisoryInfo>,
    hold_s: f64,
}

impl From<casx_logics::Dimension> for Dimension {
    fn from(d: casx_logics::Dimension) -> Self {
        match d {
            casx_logics::Dimension::Speed => Dimension::Speed,
            casx_logics::Dimension::Horizontal => Dimension::Horizontal,
            casx_logics::Dimension::Vertical => Dimension::Vertical,
        }
    }
}

impl TableLogic {
    /// Wrap a loaded logic.
    pub fn new(inner: casx_logics::OnlineLogic) -> Self {
        let infos = inner
            .advisories()
            .iter()
            .map(|a| {
                let (maneuver, strong) = match a.command {
                    AdvisoryCommand::ClearOfConflict => (Maneuver::None, false),
                    AdvisoryCommand::MaintainSpeed => {
                        (Maneuver::Speed(SpeedAdvisory::Maintain), false)
                    }
                    AdvisoryCommand::Acceleration { accel_fps2 } => (
                        Maneuver::Speed(if accel_fps2 > 0.0 {
                            SpeedAdvisory::Accelerate(accel_fps2)
                        } else if accel_fps2 < 0.0 {
                            SpeedAdvisory::Decelerate(-accel_fps2)
                        } else {
                            SpeedAdvisory::Maintain
                        }),
                        false,
                    ),
                    AdvisoryCommand::TurnRate { rate_rad_s, .. } => (
                        Maneuver::Turn(TurnAdvisory {
                            rate_radps: rate_rad_s,
                        }),
                        false,
                    ),
                    AdvisoryCommand::VerticalRate {
                        min_fps,
                        max_fps,
                        strong,
                        ..
                    } => (
                        Maneuver::Vertical(VerticalAdvisory {
                            min_rate_fps: min_fps,
                            max_rate_fps: max_fps,
                        }),
                        strong,
                    ),
                };
                AdvisoryInfo {
                    name: a.name.clone(),
                    sense: a.sense,
                    strength: strength_of(&maneuver, strong),
                    maneuver,
                }
            })
            .collect();
        let taus = inner.config().solve().tau_values();
        // The advisory is held for one table time step (10 s for the speed logic), or for the
        // online minimum advisory duration when that is longer.
        let step_s = if taus.len() >= 2 {
            (taus[1] - taus[0]).max(1.0)
        } else {
            1.0
        };
        let hold_s = step_s.max(inner.online().min_advisory_s);
        let dimension = inner.dimension().into();
        Self {
            inner,
            dimension,
            infos,
            hold_s,
        }
    }

    /// Open a table file written by `casx solve`.
    ///
    /// # Errors
    /// [`SimError::TableLoad`] when the file is not a readable logic table.
    pub fn open(path: &Path) -> Result<Self, SimError> {
        casx_logics::OnlineLogic::open(path)
            .map(Self::new)
            .map_err(|e| SimError::TableLoad {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    }

    /// The wrapped logic.
    pub fn inner(&self) -> &casx_logics::OnlineLogic {
        &self.inner
    }

    /// Unwrap the logic (to change its online settings and wrap it again).
    pub fn into_inner(self) -> casx_logics::OnlineLogic {
        self.inner
    }
}

impl AdvisoryLogic for TableLogic {
    fn dimension(&self) -> Dimension {
        self.dimension
    }

    fn advisories(&self) -> &[AdvisoryInfo] {
        &self.infos
    }

    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        self.advise_alerting(belief, previous, f64::INFINITY, mask)
    }

    fn advise_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        alerting_s: f64,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        let n = self.infos.len();
        let full = if n >= 64 {
            ALL_ACTIONS
        } else {
            (1u64 << n) - 1
        };
        let result = if mask & full == full {
            self.inner
                .advise_alerting(belief, previous, alerting_s, None)
        } else {
            let mut allowed = [false; 64];
            for (i, a) in allowed.iter_mut().enumerate().take(n) {
                *a = mask & (1 << i) != 0;
            }
            self.inner
                .advise_alerting(belief, previous, alerting_s, Some(&allowed[..n]))
        };
        result.map_err(|e| SimError::Query {
            dimension: self.dimension.name(),
            message: e.to_string(),
        })
    }

    fn hold_s(&self) -> f64 {
        self.hold_s
    }

    fn clear_hold_s(&self) -> f64 {
        self.inner.online().clear_hold_s
    }

    fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        self.inner.may_threaten(bounds)
    }
}

/// Whether `path` starts with the Q-table magic bytes.
fn is_table_file(path: &Path) -> Result<bool, SimError> {
    let mut file = std::fs::File::open(path).map_err(|source| SimError::Io {
        path: path.into(),
        source,
    })?;
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match file.read(&mut magic[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(source) => {
                return Err(SimError::Io {
                    path: path.into(),
                    source,
                });
            }
        }
    }
    Ok(got == magic.len() && &magic == TABLE_MAGIC)
}

/// Load the tables of the `wanted` dimensions from the Q-table files in `dir` (other files are
/// ignored; file names do not matter: each table's dimension is the logic recorded in its
/// header). Returns one table per dimension slot (S, H, V), `None` for the unwanted ones.
///
/// # Errors
/// [`SimError::Tables`] when a wanted dimension has no table or two, [`SimError::TableLoad`]
/// when a Q-table file is not a logic table, [`SimError::Io`] when the directory cannot be read.
pub fn load_tables(
    dir: &Path,
    wanted: LogicSelection,
) -> Result<[Option<TableLogic>; 3], SimError> {
    let entries = std::fs::read_dir(dir).map_err(|source| SimError::Io {
        path: dir.into(),
        source,
    })?;
    let mut paths: Vec<PathBuf> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| SimError::Io {
            path: dir.into(),
            source,
        })?;
        let path = entry.path();
        if path.is_file() && is_table_file(&path)? {
            paths.push(path);
        }
    }
    paths.sort();
    let mut found: [Option<(PathBuf, TableLogic)>; 3] = [None, None, None];
    for path in paths {
        let logic = TableLogic::open(&path)?;
        let d = logic.dimension();
        if !wanted.has(d) {
            continue;
        }
        if let Some((first, _)) = &found[d.slot()] {
            return Err(SimError::Tables {
                dir: dir.into(),
                reason: format!(
                    "two {} tables: {} and {}; keep one per dimension",
                    d.name(),
                    first.display(),
                    path.display()
                ),
            });
        }
        found[d.slot()] = Some((path, logic));
    }
    for d in wanted.dimensions() {
        if found[d.slot()].is_none() {
            return Err(SimError::Tables {
                dir: dir.into(),
                reason: format!(
                    "no {} table (needed for logic {}); solve one first",
                    d.name(),
                    d.letter()
                ),
            });
        }
    }
    Ok(found.map(|slot| slot.map(|(_, logic)| logic)))
}
