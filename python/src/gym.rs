//! `AgentEnv`: the engine of `casx.gym.EncounterEnv`. An agent answers for the ownship's logic
//! of one table (`casx_sim::AgentStepper`); the observation is the state that logic's table is
//! queried at, in the columns of `Table.columns` (`casx policy`'s), the reward the logic's MDP
//! reward of the state and the answer.
//!
//! The flight borrows the encounter, the tables and the settings, so it lives on a worker thread
//! that owns them (a Python object cannot hold a borrowing value): each `reset` and `step` is one
//! message to the thread and one reply.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;

use casx_encounters::Encounter;
use casx_logics::{LogicMdp, OnlineLogic};
use casx_mdp::model::{MAX_AXES, Reward};
use casx_sim::{
    AdvisoryLogic, AgentLogic, AgentStep, AgentStepper, AltimetryMode, Decision, Dimension,
    Equipage, LogicSelection, LogicSet, SimConfig, SimError, StepOutcome, TableLogic, load_tables,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors;

/// What the Python side asks the flight thread.
enum Request {
    Reset { index: usize, seed: u64 },
    Step { advisory: usize },
}

/// The flight's state after a reset or a step.
struct Reply {
    /// The pending decision's observation; `None` once the encounter has ended.
    observation: Option<Vec<f64>>,
    /// The MDP reward of the answered decision (0 at a reset).
    reward: f64,
    /// The advisory the table itself answers to the pending decision.
    logic_advisory: Option<usize>,
    /// The advisories coordination allows at the pending decision.
    action_mask: Option<Vec<bool>>,
    /// The time of the pending decision, else the end (s).
    t_s: f64,
    /// Seconds flown by this request.
    seconds: usize,
    /// The last second's outcome (`None` when nothing was flown).
    last: Option<StepOutcome>,
    /// The flight's sum of log-likelihoods so far.
    log_likelihood: f64,
    /// At the end: the run's record (the fields of `casx simulate`'s CSV).
    record: Option<serde_json::Value>,
}

/// The tables, settings and encounters a flight thread owns.
struct World {
    agent: TableLogic,
    dimension: Dimension,
    mdp: LogicMdp,
    intruder: [Option<TableLogic>; 3],
    config: SimConfig,
    encounters: Vec<Encounter>,
    layout: Layout,
}

/// How a decision becomes an observation.
#[derive(Clone)]
struct Layout {
    low: Vec<f64>,
    high: Vec<f64>,
    /// The tau value of a state that is no threat (beyond the last layer).
    no_threat_tau_s: f64,
}

/// The observation bounds of a logic: the grid's bounds on the axes the table clamps at its
/// edges, unbounded above on those it reads beyond by a rule (speed and horizontal logics: no
/// threat beyond the last range cut, overflow scaling of the speeds), tau up to one step beyond
/// the last layer (no threat), `prev_adv` an action index.
fn layout_of(logic: &OnlineLogic) -> Layout {
    let axes = logic.table().state_grid().axes();
    let bounds = |i: usize| {
        let cuts = axes[i].cuts().unwrap_or(&[0.0]);
        (cuts[0], cuts[cuts.len() - 1])
    };
    let n = logic.n_actions() as f64 - 1.0;
    let taus = logic.config().solve().tau_values();
    let step = if taus.len() >= 2 {
        taus[1] - taus[0]
    } else {
        1.0
    };
    let no_threat_tau_s = logic.tau_max_s() + step;
    let (low, high) = match logic.dimension() {
        casx_logics::Dimension::Vertical => {
            let [h, own, int] = [bounds(0), bounds(1), bounds(2)];
            (
                vec![h.0, own.0, int.0, 0.0, 0.0],
                vec![h.1, own.1, int.1, no_threat_tau_s, n],
            )
        }
        casx_logics::Dimension::Speed | casx_logics::Dimension::Horizontal => {
            let [theta, psi] = [bounds(1), bounds(2)];
            let inf = f64::INFINITY;
            (
                vec![0.0, theta.0, psi.0, 0.0, 0.0, 0.0, 0.0],
                vec![inf, theta.1, psi.1, inf, inf, no_threat_tau_s, n],
            )
        }
    };
    Layout {
        low,
        high,
        no_threat_tau_s,
    }
}

impl World {
    fn logic(&self) -> &OnlineLogic {
        self.agent.inner()
    }

    /// The state the decision's table query reads (the one belief sample), its tau (beyond the
    /// last layer for no threat) and previous advisory.
    fn query_of(&self, decision: &Decision) -> casx_logics::PolicyQuery {
        let state = decision.belief[0].1;
        let tau_s = self
            .logic()
            .tau_s(&state)
            .unwrap_or(self.layout.no_threat_tau_s);
        casx_logics::PolicyQuery {
            state,
            tau_s,
            prev: decision.previous,
        }
    }

    /// The observation: the query in `Table.columns` order, within the bounds.
    fn observation(&self, decision: &Decision) -> Vec<f64> {
        let q = self.query_of(decision);
        let s = &q.state;
        let raw = match self.dimension {
            Dimension::Vertical => vec![
                s.h_ft,
                s.own_vertical_rate_fps,
                s.int_vertical_rate_fps,
                q.tau_s,
                q.prev as f64,
            ],
            Dimension::Speed | Dimension::Horizontal => vec![
                s.r_ft,
                s.theta_rad,
                s.psi_rad,
                s.v_own_fps,
                s.v_int_fps,
                q.tau_s,
                q.prev as f64,
            ],
        };
        let l = &self.layout;
        raw.iter()
            .enumerate()
            .map(|(i, x)| x.clamp(l.low[i], l.high[i]))
            .collect()
    }

    /// The MDP's reward of `advisory` at the decision's table state (its coordinates, overflow
    /// rule applied) in the tau layer nearest the decision's tau (the last for no threat).
    fn reward(&self, decision: &Decision, advisory: usize) -> f64 {
        let q = self.query_of(decision);
        let logic = self.logic();
        let taus = logic.config().solve().tau_values();
        let tau = q.tau_s.min(logic.tau_max_s());
        let layer = (0..taus.len())
            .min_by(|&a, &b| (taus[a] - tau).abs().total_cmp(&(taus[b] - tau).abs()))
            .unwrap_or(0);
        let mut coords = [0.0; MAX_AXES];
        let n = logic.table_coordinates(&q.state, q.prev, tau, &mut coords);
        self.mdp.reward(&coords[..n - 1], advisory, layer)
    }

    fn reply(
        &self,
        stepper: &AgentStepper<'_, &TableLogic>,
        flown: &[StepOutcome],
        reward: f64,
    ) -> Result<Reply, SimError> {
        let decision = stepper.decision();
        let record = match decision {
            Some(_) => None,
            None => {
                let run = stepper.stepper().clone().finish();
                Some(
                    serde_json::to_value(run.record).map_err(|e| SimError::InvalidConfig {
                        field: "record",
                        value: e.to_string(),
                        expected: "a record serde can write",
                    })?,
                )
            }
        };
        Ok(Reply {
            observation: decision.map(|d| self.observation(d)),
            reward,
            logic_advisory: decision.map(|d| d.logic_choice),
            action_mask: decision.map(|d| {
                (0..self.agent.advisories().len())
                    .map(|i| d.mask & (1u64 << i) != 0)
                    .collect()
            }),
            t_s: decision.map_or(stepper.stepper().seconds_flown() as f64, |d| d.t_s),
            seconds: flown.len(),
            last: flown.last().copied(),
            log_likelihood: stepper.stepper().log_likelihood(),
            record,
        })
    }
}

/// The flight thread: one episode at a time, each started by a reset.
fn serve(world: World, requests: Receiver<Request>, replies: Sender<Result<Reply, SimError>>) {
    let own = LogicSet::new([AgentLogic::agent(&world.agent)]).expect("one logic");
    let intruder =
        LogicSet::new(world.intruder.iter().flatten().map(AgentLogic::logic)).expect("checked");
    let equipage = Equipage {
        own: &own,
        intruder: &intruder,
    };
    let mut request = requests.recv();
    while let Ok(next) = request {
        let Request::Reset { index, seed } = next else {
            let refused = Err(SimError::InvalidConfig {
                field: "step",
                value: "before any reset".into(),
                expected: "reset() first",
            });
            if replies.send(refused).is_err() {
                return;
            }
            request = requests.recv();
            continue;
        };
        let encounter = &world.encounters[index];
        let started = AgentStepper::reset(
            encounter,
            index as u64,
            equipage,
            &world.config,
            seed,
            world.dimension,
        );
        let mut stepper = match started {
            Ok(s) => s,
            Err(e) => {
                if replies.send(Err(e)).is_err() {
                    return;
                }
                request = requests.recv();
                continue;
            }
        };
        let reply = world.reply(&stepper, stepper.lead_in(), 0.0);
        if replies.send(reply).is_err() {
            return;
        }
        loop {
            request = requests.recv();
            let Ok(Request::Step { advisory }) = request else {
                break;
            };
            let reply = stepper.act(advisory).and_then(
                |AgentStep {
                     decision, outcomes, ..
                 }| {
                    let reward = world.reward(&decision, advisory);
                    world.reply(&stepper, &outcomes, reward)
                },
            );
            if replies.send(reply).is_err() {
                return;
            }
        }
    }
}

/// The flight engine of `casx.gym.EncounterEnv` (see the module docs).
#[pyclass(module = "casx._native")]
struct AgentEnv {
    requests: Option<Sender<Request>>,
    /// In a mutex so that the object is `Sync` (Python may call it from any thread).
    replies: std::sync::Mutex<Receiver<Result<Reply, SimError>>>,
    worker: Option<JoinHandle<()>>,
    count: usize,
    layout: Layout,
    advisories: Vec<String>,
    columns: Vec<String>,
    dimension: &'static str,
}

impl AgentEnv {
    fn ask(&self, py: Python<'_>, request: Request) -> PyResult<Reply> {
        let requests = self
            .requests
            .as_ref()
            .ok_or_else(|| errors::value_error("the environment is closed"))?;
        let stopped = || errors::value_error("the environment's flight thread has stopped");
        // One request and its reply under the lock: calls from several Python threads queue.
        let reply = py.detach(|| {
            let replies = self.replies.lock().unwrap_or_else(|e| e.into_inner());
            requests.send(request).ok()?;
            replies.recv().ok()
        });
        reply.ok_or_else(stopped)?.map_err(errors::sim)
    }
}

fn reply_dict<'py>(py: Python<'py>, reply: Reply) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("observation", reply.observation)?;
    d.set_item("reward", reply.reward)?;
    d.set_item("logic_advisory", reply.logic_advisory)?;
    d.set_item("action_mask", reply.action_mask)?;
    d.set_item("t_s", reply.t_s)?;
    d.set_item("seconds", reply.seconds)?;
    d.set_item("log_likelihood", reply.log_likelihood)?;
    if let Some(o) = reply.last {
        d.set_item("nmac", o.nmac)?;
        d.set_item("miss_distance", o.miss_distance)?;
        d.set_item("min_hsep_ft", o.min_hsep_ft)?;
        d.set_item("min_vsep_ft", o.min_vsep_ft)?;
    }
    if let Some(record) = reply.record {
        d.set_item("record", record.to_string())?;
    }
    Ok(d)
}

#[pymethods]
impl AgentEnv {
    /// `table`: the agent's table file; `encounters`: a set file; `intruder`: `unequipped` or
    /// logics flown from `intruder_tables` (a directory).
    #[new]
    #[pyo3(signature = (table, encounters, intruder = "unequipped", intruder_tables = None, altimetry = "analytic", coordination = true))]
    fn new(
        py: Python<'_>,
        table: PathBuf,
        encounters: PathBuf,
        intruder: &str,
        intruder_tables: Option<PathBuf>,
        altimetry: &str,
        coordination: bool,
    ) -> PyResult<Self> {
        let int_sel: LogicSelection = if intruder.trim().eq_ignore_ascii_case("unequipped") {
            LogicSelection::NONE
        } else {
            intruder
                .parse()
                .map_err(|e| errors::value_error(format!("intruder: {e}")))?
        };
        let config = SimConfig {
            // The observation is the state the table is queried at: one belief sample, the
            // tracker's mean (several would make the query a belief, not a state).
            belief_samples: 1,
            altimetry: match altimetry {
                "analytic" => AltimetryMode::Analytic,
                "sampled" => AltimetryMode::Sampled,
                "none" => AltimetryMode::None,
                other => {
                    return Err(errors::value_error(format!(
                        "altimetry `{other}`: expected analytic, sampled or none"
                    )));
                }
            },
            coordination,
            ..SimConfig::default()
        };
        config.validate().map_err(errors::sim)?;
        let world = py.detach(|| -> PyResult<World> {
            if let Err(e) = std::fs::metadata(&table) {
                return Err(errors::os_error(
                    e.kind(),
                    format!("table {}: {e}", table.display()),
                ));
            }
            let agent = TableLogic::open(&table).map_err(errors::sim)?;
            let mdp = LogicMdp::new(agent.inner().config()).map_err(errors::logics)?;
            let intruder = if int_sel.any() {
                let dir = intruder_tables.ok_or_else(|| {
                    errors::value_error(format!(
                        "intruder_tables: the intruder's logics {int_sel} need a tables directory"
                    ))
                })?;
                load_tables(&dir, int_sel).map_err(errors::sim)?
            } else {
                [None, None, None]
            };
            let (_, encounters) = crate::encounters::read_all(&encounters)?;
            if encounters.is_empty() {
                return Err(errors::value_error("encounters: the set has no encounters"));
            }
            Ok(World {
                dimension: agent.dimension(),
                layout: layout_of(agent.inner()),
                agent,
                mdp,
                intruder,
                config,
                encounters,
            })
        })?;
        let count = world.encounters.len();
        let layout = world.layout.clone();
        let advisories = world
            .agent
            .advisories()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let columns = casx_logics::policy_columns(world.logic().dimension())
            .iter()
            .map(|c| (*c).to_string())
            .collect();
        let dimension = world.dimension.name();
        let (requests, inbox) = channel();
        let (outbox, replies) = channel();
        let worker = std::thread::Builder::new()
            .name("casx-gym-flight".into())
            .spawn(move || serve(world, inbox, outbox))
            .map_err(|e| errors::os_error(e.kind(), format!("starting the flight thread: {e}")))?;
        Ok(Self {
            requests: Some(requests),
            replies: std::sync::Mutex::new(replies),
            worker: Some(worker),
            count,
            layout,
            advisories,
            columns,
            dimension,
        })
    }

    /// The number of encounters in the set.
    #[getter]
    fn count(&self) -> usize {
        self.count
    }

    /// The observation's lower bounds.
    #[getter]
    fn low(&self) -> Vec<f64> {
        self.layout.low.clone()
    }

    /// The observation's upper bounds.
    #[getter]
    fn high(&self) -> Vec<f64> {
        self.layout.high.clone()
    }

    /// The tau of a state that is no threat.
    #[getter]
    fn no_threat_tau_s(&self) -> f64 {
        self.layout.no_threat_tau_s
    }

    /// The agent logic's advisories (action index order).
    #[getter]
    fn advisories(&self) -> Vec<String> {
        self.advisories.clone()
    }

    /// The observation's columns (`Table.columns`).
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.columns.clone()
    }

    /// The agent logic's dimension.
    #[getter]
    fn dimension(&self) -> &'static str {
        self.dimension
    }

    /// Start encounter `index` under master seed `seed`, flown to the first decision.
    fn reset<'py>(&self, py: Python<'py>, index: usize, seed: u64) -> PyResult<Bound<'py, PyDict>> {
        if index >= self.count {
            return Err(errors::value_error(format!(
                "index {index} is out of range: the set has {} encounters",
                self.count
            )));
        }
        let reply = self.ask(py, Request::Reset { index, seed })?;
        reply_dict(py, reply)
    }

    /// Answer the pending decision with `advisory` and fly on to the next one or the end.
    fn step<'py>(&self, py: Python<'py>, advisory: usize) -> PyResult<Bound<'py, PyDict>> {
        let reply = self.ask(py, Request::Step { advisory })?;
        reply_dict(py, reply)
    }

    /// Stop the flight thread (also when the object is dropped).
    fn close(&mut self) {
        self.requests = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

impl Drop for AgentEnv {
    fn drop(&mut self) {
        // Closing the channel ends the thread; it is not joined here (it may be mid-request).
        self.requests = None;
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<AgentEnv>()?;
    Ok(())
}
