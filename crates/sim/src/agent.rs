//! An external agent in the ownship's seat: one of the ownship's logics answers with an
//! advisory chosen outside the simulator (a reinforcement-learning agent, a script) instead of
//! its table's, and the agent sees the belief the table would have been queried at.
//!
//! The agent is asked exactly where the closed loop asks that logic (after track initiation,
//! outside an advisory's hold, when the logic may find a threat); its answer takes the place of
//! the logic's answer, and the system's rules that follow a logic's answer (the clear-of-conflict
//! hysteresis, the pilot's response) apply to it unchanged. So an agent that answers what the
//! table would ([`Decision::logic_choice`]) flies `casx simulate`'s run of the encounter, bit for
//! bit (tested).
//!
//! [`AgentStepper`] runs the flight on the stepping simulator with the nominal disturbance (the
//! closed loop's own random draws). To show the agent the state a decision sees before it
//! answers, it flies each coming second on a copy of the flight first: when the copy's logic was
//! not asked, the copy is the flight (nothing was chosen); when it was, the query is the pending
//! [`Decision`], the copy is kept, and the answer decides: the logic's own choice is what the
//! copy flew (the copy becomes the flight), any other answer flies the second again.

use crate::closed_loop::{EncounterRun, Equipage, SimConfig, System};
use crate::disturbance::Disturbance;
use crate::error::SimError;
use crate::logic::{ActionMask, AdvisoryInfo, AdvisoryLogic, Dimension};
use crate::relative::RelativeState;
use crate::stepping::{EncounterStepper, StepOutcome};
use casx_encounters::Encounter;
use std::sync::{Mutex, MutexGuard};

/// One query of the agent's logic: what the closed loop would have asked the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The time of the decision (s since the encounter's start); the advisory chosen is in force
    /// for the second from here.
    pub t_s: f64,
    /// The weighted belief samples (QMDP) the table is queried at; with
    /// [`SimConfig::belief_samples`] = 1, the tracker's mean alone.
    pub belief: Vec<(f64, RelativeState)>,
    /// The advisory in force (the query's previous advisory).
    pub previous: usize,
    /// Seconds since the alert in force began (infinite when none is: see
    /// [`AdvisoryLogic::advise_alerting`]).
    pub alerting_s: f64,
    /// The actions coordination allows (every action without an equipped leader).
    pub mask: ActionMask,
    /// The advisory the logic itself answers to this query.
    pub logic_choice: usize,
}

#[derive(Debug, Default)]
struct Slot {
    /// The agent's answer to the next query; `None` answers the logic's own choice.
    answer: Option<usize>,
    /// The last query since [`AgentLogic::begin`].
    query: Option<Decision>,
}

/// A logic whose answers may come from outside: `agent` logics record each query and answer
/// what [`AgentStepper`] sets for it; the others are their inner logic.
#[derive(Debug)]
pub struct AgentLogic<L> {
    inner: L,
    agent: bool,
    slot: Mutex<Slot>,
}

impl<L: AdvisoryLogic> AgentLogic<L> {
    /// The seat of an external agent with `inner`'s advisories, hold and threat test.
    pub fn agent(inner: L) -> Self {
        Self {
            inner,
            agent: true,
            slot: Mutex::default(),
        }
    }

    /// `inner` itself (the other logics of the ownship, and the intruder's).
    pub fn logic(inner: L) -> Self {
        Self {
            inner,
            agent: false,
            slot: Mutex::default(),
        }
    }

    /// The wrapped logic.
    pub fn inner(&self) -> &L {
        &self.inner
    }

    /// Whether this logic's answers come from outside.
    pub fn is_agent(&self) -> bool {
        self.agent
    }

    fn slot(&self) -> MutexGuard<'_, Slot> {
        // A panic while the slot was held leaves nothing half-written (two plain fields).
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Forget the last query and answer `answer` (the logic's own choice for `None`) from now on.
    fn begin(&self, answer: Option<usize>) {
        let mut slot = self.slot();
        slot.answer = answer;
        slot.query = None;
    }

    fn take_query(&self) -> Option<Decision> {
        self.slot().query.take()
    }
}

impl<L: AdvisoryLogic> AdvisoryLogic for AgentLogic<L> {
    fn dimension(&self) -> Dimension {
        self.inner.dimension()
    }

    fn advisories(&self) -> &[AdvisoryInfo] {
        self.inner.advisories()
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
        let logic_choice = self
            .inner
            .advise_alerting(belief, previous, alerting_s, mask)?;
        if !self.agent {
            return Ok(logic_choice);
        }
        let mut slot = self.slot();
        slot.query = Some(Decision {
            t_s: f64::NAN,
            belief: belief.to_vec(),
            previous,
            alerting_s,
            mask,
            logic_choice,
        });
        Ok(slot.answer.unwrap_or(logic_choice))
    }

    fn hold_s(&self) -> f64 {
        self.inner.hold_s()
    }

    fn clear_hold_s(&self) -> f64 {
        self.inner.clear_hold_s()
    }

    fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        self.inner.may_threaten(bounds)
    }
}

/// A copy of an aircraft's system with its random streams (for [`EncounterStepper`]'s copy).
impl<L> Clone for System<'_, L> {
    fn clone(&self) -> Self {
        Self {
            logics: self.logics,
            self_nacp: self.self_nacp,
            other_nacp: self.other_nacp,
            self_bias_ft: self.self_bias_ft,
            other_bias_ft: self.other_bias_ft,
            tracks: self.tracks,
            reports: self.reports,
            dims: self.dims,
            pilot: self.pilot.clone(),
            surveillance_rng: self.surveillance_rng.clone(),
            belief_rng: self.belief_rng.clone(),
            pilot_rng: self.pilot_rng.clone(),
            stats: self.stats,
            belief: self.belief.clone(),
        }
    }

    /// In place (the agent's copy a second): no temporary, the belief buffer kept.
    fn clone_from(&mut self, source: &Self) {
        // Every field by name: a field added to the struct and not copied here fails to compile.
        let Self {
            logics,
            self_nacp,
            other_nacp,
            self_bias_ft,
            other_bias_ft,
            tracks,
            reports,
            dims,
            pilot,
            surveillance_rng,
            belief_rng,
            pilot_rng,
            stats,
            belief,
        } = source;
        self.logics = *logics;
        self.self_nacp = *self_nacp;
        self.other_nacp = *other_nacp;
        self.self_bias_ft = *self_bias_ft;
        self.other_bias_ft = *other_bias_ft;
        self.tracks = *tracks;
        self.reports = *reports;
        self.dims = *dims;
        self.pilot.clone_from(pilot);
        self.surveillance_rng.clone_from(surveillance_rng);
        self.belief_rng.clone_from(belief_rng);
        self.pilot_rng.clone_from(pilot_rng);
        self.stats = *stats;
        self.belief.clone_from(belief);
    }
}

/// What one answer of the agent flew.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentStep {
    /// The decision answered.
    pub decision: Decision,
    /// The advisory answered.
    pub answer: usize,
    /// Every second flown: the decision's, then those up to the next decision (where the logic
    /// is not asked) or to the end.
    pub outcomes: Vec<StepOutcome>,
}

/// One encounter flown with an external agent answering for one of the ownship's logics.
// The flights are boxed: a copy is made every second, and trading a copy for the flight is then
// a pointer swap, not a copy of the whole state (its random streams are some kilobytes).
pub struct AgentStepper<'a, L> {
    stepper: Box<EncounterStepper<'a, AgentLogic<L>>>,
    agent: &'a AgentLogic<L>,
    pending: Option<Decision>,
    /// The pending decision's second as the copy flew it, with the logic's own choice.
    ahead: Option<(Box<EncounterStepper<'a, AgentLogic<L>>>, StepOutcome)>,
    /// A flight's box to copy the next second's flight into (no allocation a second).
    spare: Option<Box<EncounterStepper<'a, AgentLogic<L>>>>,
    /// The seconds flown before the first decision.
    lead_in: Vec<StepOutcome>,
}

impl<'a, L: AdvisoryLogic> AgentStepper<'a, L> {
    /// The encounter at its start under master seed `seed` (as [`EncounterStepper::reset`]),
    /// flown to the agent's first decision (or to the end when there is none). The ownship's
    /// logic of `dimension` must be an [`AgentLogic::agent`] and the only one.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] when the ownship has no agent logic of `dimension` or an
    /// intruder logic is an agent; those of [`EncounterStepper::reset`] and of the logics'
    /// queries.
    pub fn reset(
        encounter: &'a Encounter,
        index: u64,
        equipage: Equipage<'a, AgentLogic<L>>,
        config: &'a SimConfig,
        seed: u64,
        dimension: Dimension,
    ) -> Result<Self, SimError> {
        let agent = equipage
            .own
            .get(dimension)
            .filter(|l| l.is_agent())
            .ok_or_else(|| SimError::InvalidConfig {
                field: "own",
                value: format!("{} logics", equipage.own.selection()),
                expected: "an agent logic for the agent's dimension",
            })?;
        let other_agent = Dimension::ALL.into_iter().any(|d| {
            (d != dimension && equipage.own.get(d).is_some_and(AgentLogic::is_agent))
                || equipage.intruder.get(d).is_some_and(AgentLogic::is_agent)
        });
        if other_agent {
            return Err(SimError::InvalidConfig {
                field: "intruder",
                value: "an agent logic".into(),
                expected: "one agent logic, the ownship's (wrap the others with AgentLogic::logic)",
            });
        }
        let stepper = EncounterStepper::reset(encounter, index, equipage, config, seed)?;
        let mut this = Self {
            stepper: Box::new(stepper),
            agent,
            pending: None,
            ahead: None,
            spare: None,
            lead_in: Vec::new(),
        };
        this.lead_in = this.advance()?;
        Ok(this)
    }

    /// Fly the seconds where the agent's logic is not asked, up to the next decision (left
    /// pending) or the end.
    fn advance(&mut self) -> Result<Vec<StepOutcome>, SimError> {
        let mut flown = Vec::new();
        while !self.stepper.is_done() {
            let t_s = self.stepper.seconds_flown() as f64;
            let mut ahead = match self.spare.take() {
                Some(mut spare) => {
                    spare.clone_from(&self.stepper);
                    spare
                }
                None => self.stepper.clone(),
            };
            self.agent.begin(None);
            let outcome = ahead.step(&Disturbance::Nominal)?;
            if let Some(mut decision) = self.agent.take_query() {
                decision.t_s = t_s;
                self.pending = Some(decision);
                self.ahead = Some((ahead, outcome));
                break;
            }
            self.spare = Some(std::mem::replace(&mut self.stepper, ahead));
            flown.push(outcome);
        }
        Ok(flown)
    }

    /// The decision the agent is asked next; `None` once the encounter has ended.
    pub fn decision(&self) -> Option<&Decision> {
        self.pending.as_ref()
    }

    /// The seconds flown before the first decision.
    pub fn lead_in(&self) -> &[StepOutcome] {
        &self.lead_in
    }

    /// The agent's logic's advisories.
    pub fn advisories(&self) -> &[AdvisoryInfo] {
        self.agent.advisories()
    }

    /// The flight (states, separation, log-likelihood so far).
    pub fn stepper(&self) -> &EncounterStepper<'a, AgentLogic<L>> {
        &self.stepper
    }

    /// Answer the pending decision with `advisory` and fly on to the next decision or the end.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] when no decision is pending (the encounter has ended) or
    /// `advisory` is not one of the logic's; a logic's query error.
    pub fn act(&mut self, advisory: usize) -> Result<AgentStep, SimError> {
        let n = self.agent.advisories().len();
        if advisory >= n {
            return Err(SimError::InvalidConfig {
                field: "advisory",
                value: advisory.to_string(),
                expected: "an action index of the agent's logic",
            });
        }
        let Some(decision) = self.pending.take() else {
            return Err(SimError::InvalidConfig {
                field: "act",
                value: format!("second {}", self.stepper.seconds_flown()),
                expected: "a pending decision (the encounter has ended)",
            });
        };
        let ahead = self.ahead.take();
        let outcome = match ahead {
            // The copy answered the logic's own choice: it flew this very second.
            Some((flown, outcome)) if advisory == decision.logic_choice => {
                self.spare = Some(std::mem::replace(&mut self.stepper, flown));
                outcome
            }
            ahead => {
                self.spare = ahead.map(|(copy, _)| copy);
                self.agent.begin(Some(advisory));
                let outcome = self.stepper.step(&Disturbance::Nominal)?;
                // The second flown is the one looked at: the same query, asked again.
                let asked = self.agent.take_query();
                debug_assert_eq!(
                    asked.as_ref().map(|q| (&q.belief, q.previous)),
                    Some((&decision.belief, decision.previous))
                );
                outcome
            }
        };
        let mut outcomes = vec![outcome];
        outcomes.extend(self.advance()?);
        Ok(AgentStep {
            decision,
            answer: advisory,
            outcomes,
        })
    }

    /// The run's record and details (as [`EncounterStepper::finish`]).
    pub fn finish(self) -> EncounterRun {
        self.stepper.finish()
    }
}
