//! What the simulator needs from a collision avoidance logic, independent of how it is stored:
//! its dimension, each advisory's physical meaning and sense, and a QMDP query over a weighted
//! belief with an action mask. The logics crate's online tables implement it through the adapter
//! in [`crate::tables`]; tests may implement it directly.

use crate::error::SimError;
use crate::relative::RelativeState;
use casx_dynamics::{SpeedAdvisory, TurnAdvisory, VerticalAdvisory};
use std::fmt;
use std::str::FromStr;

/// An advisory dimension.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Dimension {
    /// Speed changes along the flight path.
    Speed,
    /// Turns.
    Horizontal,
    /// Vertical-rate advisories.
    Vertical,
}

impl Dimension {
    /// All dimensions in slot order (S, H, V).
    pub const ALL: [Dimension; 3] = [Dimension::Speed, Dimension::Horizontal, Dimension::Vertical];

    /// The slot of the dimension in per-dimension arrays (S 0, H 1, V 2).
    pub fn slot(self) -> usize {
        self as usize
    }

    /// The one-letter code used on the command line (`S`, `H`, `V`).
    pub fn letter(self) -> char {
        match self {
            Dimension::Speed => 'S',
            Dimension::Horizontal => 'H',
            Dimension::Vertical => 'V',
        }
    }

    /// Lower-case name (`speed`, `horizontal`, `vertical`), used in CSV column names.
    pub fn name(self) -> &'static str {
        match self {
            Dimension::Speed => "speed",
            Dimension::Horizontal => "horizontal",
            Dimension::Vertical => "vertical",
        }
    }
}

/// The sense of an advisory, for reversals and coordination (the logics crate's).
pub use casx_logics::Sense;

/// What following an advisory means physically (the dynamics crate's advisory types, which the
/// pilot model flies).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Maneuver {
    /// Clear of conflict: fly the nominal command.
    None,
    /// A speed advisory (accelerate, decelerate, maintain).
    Speed(SpeedAdvisory),
    /// A turn at a fixed rate.
    Turn(TurnAdvisory),
    /// A compliant vertical-rate interval.
    Vertical(VerticalAdvisory),
}

/// One advisory of a logic.
#[derive(Debug, Clone, PartialEq)]
pub struct AdvisoryInfo {
    /// Its name (`COC`, `SL`, `CL1500`, ...).
    pub name: String,
    /// Its sense.
    pub sense: Sense,
    /// Strength within its sense (0 for COC); a change to a larger strength of the same sense is
    /// a strengthening. See [`strength_of`].
    pub strength: f64,
    /// Its physical meaning.
    pub maneuver: Maneuver,
}

/// A set of allowed action indices (bit `i` = action `i` is allowed).
pub type ActionMask = u64;

/// Every action allowed.
pub const ALL_ACTIONS: ActionMask = u64::MAX;

/// A logic the simulator can fly: one dimension's table queried online with QMDP.
pub trait AdvisoryLogic: Sync {
    /// The logic's dimension.
    fn dimension(&self) -> Dimension;

    /// The advisories, in action-index order; index 0 must be clear of conflict.
    fn advisories(&self) -> &[AdvisoryInfo];

    /// The best advisory for the weighted belief `(weight, state)` given the previous advisory,
    /// among the actions allowed by `mask` (QMDP: argmax over actions of the weighted Q values).
    ///
    /// # Errors
    /// [`SimError::Query`] when the logic rejects the query.
    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: ActionMask,
    ) -> Result<usize, SimError>;

    /// [`Self::advise`] knowing that the previous advisory (not COC) has been in force for
    /// `alerting_s` seconds since the alert began: a logic that plans around the pilot's
    /// response delay uses it (`online.first_alert_lead_s`). The default ignores it.
    ///
    /// # Errors
    /// As [`Self::advise`].
    fn advise_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        alerting_s: f64,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        let _ = alerting_s;
        self.advise(belief, previous, mask)
    }

    /// How long an issued advisory is held before the logic is asked to change it (s): the
    /// table's time step (10 s for the speed logic, 1 s for the others).
    fn hold_s(&self) -> f64 {
        1.0
    }

    /// Clear-of-conflict hysteresis (s): an advisory in force ends only once the logic has
    /// chosen COC at every decision for this long (`online.clear_hold_s`). The default, 0,
    /// ends it at the first COC.
    fn clear_hold_s(&self) -> f64 {
        0.0
    }

    /// Whether some belief within `bounds` may be a threat (see
    /// [`casx_logics::OnlineLogic::may_threaten`]). `false` lets the simulator skip drawing the
    /// belief and querying while nothing is in force; the default, `true`, never skips.
    fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        let _ = bounds;
        true
    }
}

/// A shared logic is a logic (so that both aircraft, or many runs, can share one loaded table).
impl<L: AdvisoryLogic + ?Sized> AdvisoryLogic for &L {
    fn dimension(&self) -> Dimension {
        (**self).dimension()
    }

    fn advisories(&self) -> &[AdvisoryInfo] {
        (**self).advisories()
    }

    fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        (**self).may_threaten(bounds)
    }

    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        (**self).advise(belief, previous, mask)
    }

    fn advise_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        alerting_s: f64,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        (**self).advise_alerting(belief, previous, alerting_s, mask)
    }

    fn hold_s(&self) -> f64 {
        (**self).hold_s()
    }

    fn clear_hold_s(&self) -> f64 {
        (**self).clear_hold_s()
    }
}

/// Which dimensions an aircraft runs (`none`, `S`, `H`, `V`, `V+H`, `S+V+H`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct LogicSelection {
    /// Per dimension slot (S, H, V): whether that logic runs.
    pub active: [bool; 3],
}

impl LogicSelection {
    /// No logic (an unequipped aircraft).
    pub const NONE: LogicSelection = LogicSelection { active: [false; 3] };

    /// Whether any logic runs.
    pub fn any(&self) -> bool {
        self.active.iter().any(|&a| a)
    }

    /// Whether `dimension` runs.
    pub fn has(&self, dimension: Dimension) -> bool {
        self.active[dimension.slot()]
    }

    /// The active dimensions in slot order.
    pub fn dimensions(&self) -> impl Iterator<Item = Dimension> + '_ {
        Dimension::ALL.into_iter().filter(|d| self.has(*d))
    }
}

impl FromStr for LogicSelection {
    type Err = SimError;

    /// Parse `none` or letters `S`, `H`, `V` joined by `+` in any order (case-insensitive).
    fn from_str(text: &str) -> Result<Self, SimError> {
        let bad = |reason: String| SimError::InvalidLogicSet {
            text: text.to_string(),
            reason,
        };
        let trimmed = text.trim();
        if trimmed.eq_ignore_ascii_case("none") {
            return Ok(Self::NONE);
        }
        if trimmed.is_empty() {
            return Err(bad(
                "empty; expected `none` or letters S, H, V joined by `+`".into(),
            ));
        }
        let mut sel = Self::NONE;
        for part in trimmed.split('+') {
            let d = match part.trim().to_ascii_uppercase().as_str() {
                "S" => Dimension::Speed,
                "H" => Dimension::Horizontal,
                "V" => Dimension::Vertical,
                other => {
                    return Err(bad(format!(
                        "unknown dimension `{other}`; expected S, H or V"
                    )));
                }
            };
            if sel.active[d.slot()] {
                return Err(bad(format!("dimension {} given twice", d.letter())));
            }
            sel.active[d.slot()] = true;
        }
        Ok(sel)
    }
}

impl fmt::Display for LogicSelection {
    /// Canonical form: `none`, or the letters in the paper's order V, H, S (`V+H`, `S+V+H` is
    /// printed `S+V+H`): speed first, then vertical, then horizontal, as the paper names sets.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.any() {
            return f.write_str("none");
        }
        let order = [Dimension::Speed, Dimension::Vertical, Dimension::Horizontal];
        let letters: Vec<String> = order
            .iter()
            .filter(|d| self.has(**d))
            .map(|d| d.letter().to_string())
            .collect();
        f.write_str(&letters.join("+"))
    }
}

/// One aircraft's logics: one optional logic per dimension slot (S, H, V).
#[derive(Debug)]
pub struct LogicSet<L> {
    slots: [Option<L>; 3],
}

impl<L> Default for LogicSet<L> {
    fn default() -> Self {
        Self {
            slots: [None, None, None],
        }
    }
}

impl<L: AdvisoryLogic> LogicSet<L> {
    /// A set from logics, at most one per dimension.
    ///
    /// # Errors
    /// [`SimError::DuplicateDimension`] when two logics share a dimension;
    /// [`SimError::BadAdvisories`] when a logic's first advisory is not clear of conflict or it
    /// has more actions than a mask holds.
    pub fn new(logics: impl IntoIterator<Item = L>) -> Result<Self, SimError> {
        let mut set = Self::default();
        for logic in logics {
            let d = logic.dimension();
            let adv = logic.advisories();
            if adv.is_empty() || adv.len() > 64 || adv[0].maneuver != Maneuver::None {
                return Err(SimError::BadAdvisories {
                    dimension: d.name(),
                    reason: "expected 1..=64 advisories with index 0 clear of conflict".into(),
                });
            }
            if set.slots[d.slot()].is_some() {
                return Err(SimError::DuplicateDimension {
                    dimension: d.name(),
                });
            }
            set.slots[d.slot()] = Some(logic);
        }
        Ok(set)
    }

    /// The logic of a dimension, if present.
    pub fn get(&self, dimension: Dimension) -> Option<&L> {
        self.slots[dimension.slot()].as_ref()
    }

    /// Whether some logic of the set may find a threat in a belief within `bounds`.
    pub fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        self.slots.iter().flatten().any(|l| l.may_threaten(bounds))
    }

    /// Which dimensions the set has.
    pub fn selection(&self) -> LogicSelection {
        LogicSelection {
            active: [0, 1, 2].map(|i| self.slots[i].is_some()),
        }
    }
}

/// The strength of a manoeuvre within its sense: the turn rate or acceleration magnitude, or
/// for a vertical advisory the compliant-rate bound it requires (larger = stronger: DND 0,
/// CL1500 25 ft/s, CL2500 41.7 ft/s), plus 0.5 for a strong variant (SCL1500 over CL1500).
pub fn strength_of(maneuver: &Maneuver, strong: bool) -> f64 {
    let base = match maneuver {
        Maneuver::None => return 0.0,
        Maneuver::Speed(a) => a.accel_fps2().abs(),
        Maneuver::Turn(a) => a.rate_radps.abs(),
        Maneuver::Vertical(a) => {
            if a.min_rate_fps.is_finite() && !a.max_rate_fps.is_finite() {
                a.min_rate_fps
            } else if a.max_rate_fps.is_finite() && !a.min_rate_fps.is_finite() {
                -a.max_rate_fps
            } else {
                0.0
            }
        }
    };
    base + if strong { 0.5 } else { 0.0 }
}

/// Whether an advisory of sense `follower` is compatible with the leader's sense `leader` in a
/// coordinated encounter (FORMULATION section 6): vertical, one climbs and one descends; speed,
/// one accelerates and one decelerates; horizontal, the turns must increase separation: with the
/// aircraft on opposing headings (`cos psi < 0`, head-on-like) both turning the same way (both
/// left or both right in their own frames) increases separation, with them on similar headings
/// the opposite senses do. Advisories without sense are always compatible.
pub fn compatible(leader: Sense, follower: Sense, psi_rad: f64) -> bool {
    use Sense::*;
    match (leader, follower) {
        (None, _) | (_, None) => true,
        (Up, f) => f != Up,
        (Down, f) => f != Down,
        (Accelerate, f) => f != Accelerate,
        (Decelerate, f) => f != Decelerate,
        (Left | Right, f) => {
            let opposing = psi_rad.cos() < 0.0;
            if opposing { f == leader } else { f != leader }
        }
    }
}

/// The mask of `advisories` compatible with the leader's sense.
pub fn coordination_mask(advisories: &[AdvisoryInfo], leader: Sense, psi_rad: f64) -> ActionMask {
    let mut mask = 0;
    for (i, a) in advisories.iter().enumerate() {
        if compatible(leader, a.sense, psi_rad) {
            mask |= 1 << i;
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_print_selections() {
        let s: LogicSelection = "h+S".parse().unwrap();
        assert!(
            s.has(Dimension::Speed) && s.has(Dimension::Horizontal) && !s.has(Dimension::Vertical)
        );
        assert_eq!(s.to_string(), "S+H");
        assert_eq!(
            "V+H+S".parse::<LogicSelection>().unwrap().to_string(),
            "S+V+H"
        );
        assert_eq!(
            "none".parse::<LogicSelection>().unwrap(),
            LogicSelection::NONE
        );
        assert!("H+H".parse::<LogicSelection>().is_err());
        assert!("X".parse::<LogicSelection>().is_err());
        assert!("".parse::<LogicSelection>().is_err());
    }

    #[test]
    fn coordination_senses() {
        use std::f64::consts::PI;
        assert!(!compatible(Sense::Up, Sense::Up, 0.0));
        assert!(compatible(Sense::Up, Sense::Down, 0.0));
        assert!(compatible(Sense::Accelerate, Sense::Decelerate, 0.0));
        assert!(!compatible(Sense::Decelerate, Sense::Decelerate, 0.0));
        // Head-on: both turning left diverges.
        assert!(compatible(Sense::Left, Sense::Left, PI));
        assert!(!compatible(Sense::Left, Sense::Right, PI));
        // Overtake: opposite turns diverge.
        assert!(compatible(Sense::Left, Sense::Right, 0.1));
        assert!(!compatible(Sense::Left, Sense::Left, 0.1));
        assert!(
            compatible(Sense::None, Sense::Left, 0.0) && compatible(Sense::Up, Sense::None, 0.0)
        );
    }
}
