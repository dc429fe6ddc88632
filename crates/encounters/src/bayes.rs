//! MIT Lincoln Laboratory Bayesian-network encounter-model files (FORMULATION 9.1): parser and
//! sampler.
//!
//! A model file holds an initial network (one sample per encounter) and a transition network
//! (the dynamic "(t+1)" variables, drawn each second given their parents). Counts are used as they
//! are (Dirichlet prior 0). A parent configuration whose count column is all zeros is sampled
//! uniformly over the variable's bins ([`SampleStats::all_zero_columns`] counts how often): this
//! is the policy whose exact P(hmd < 500 ft, vmd < 100 ft) for `cor_v1.txt` is 0.00244.

use std::path::{Path, PathBuf};

use rand::Rng;

use crate::error::{EncounterError, Result};

/// One conditional probability table: for each parent configuration (a column, first parent
/// varying fastest) the counts of each of the variable's bins.
#[derive(Debug, Clone)]
struct Cpt {
    bins: usize,
    parents: Vec<usize>,
    /// Column stride of each parent (product of the earlier parents' bin counts).
    strides: Vec<usize>,
    /// Column-major `bins x columns` running sums within each column.
    cumulative: Vec<f64>,
}

impl Cpt {
    fn columns(&self) -> usize {
        self.cumulative.len() / self.bins
    }

    /// The parent-configuration column of `state` (0-based bins of the network's variables).
    #[inline]
    fn column(&self, state: &[usize]) -> usize {
        self.parents
            .iter()
            .zip(&self.strides)
            .map(|(&p, &s)| state[p] * s)
            .sum()
    }

    #[inline]
    fn column_cumulative(&self, column: usize) -> &[f64] {
        &self.cumulative[column * self.bins..(column + 1) * self.bins]
    }

    /// P(bin | column) under the all-zero-column policy (uniform).
    fn probability(&self, column: usize, bin: usize) -> f64 {
        let cum = self.column_cumulative(column);
        let total = cum[self.bins - 1];
        if total <= 0.0 {
            return 1.0 / self.bins as f64;
        }
        let below = if bin == 0 { 0.0 } else { cum[bin - 1] };
        (cum[bin] - below) / total
    }

    #[inline]
    fn draw<R: Rng + ?Sized>(&self, column: usize, rng: &mut R, stats: &mut SampleStats) -> usize {
        let cum = self.column_cumulative(column);
        let total = cum[self.bins - 1];
        if total <= 0.0 {
            stats.all_zero_columns += 1;
            return rng.random_range(0..self.bins);
        }
        let u = rng.random::<f64>() * total;
        // First bin whose running sum exceeds u: a zero-count bin is never chosen.
        cum.iter().position(|&c| c > u).unwrap_or(self.bins - 1)
    }
}

/// One network (initial or transition) of a model file.
#[derive(Debug, Clone)]
struct Network {
    labels: Vec<String>,
    bins: Vec<usize>,
    /// `cpts[i]` is `None` for the "(t)" variables of a transition network (copied, not drawn).
    cpts: Vec<Option<Cpt>>,
    /// Variables with a table, in topological order.
    order: Vec<usize>,
}

/// Counters of unusual events met while sampling (summed over a set by the generators).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SampleStats {
    /// Draws from a parent configuration whose count column is all zeros (drawn uniformly).
    pub all_zero_columns: u64,
    /// Airspeeds clamped to the model's speed range during a track's construction.
    pub speed_clamps: u64,
    /// Candidate pairs or tracks rejected (uncorrelated pairing, rejection steps).
    pub rejections: u64,
}

/// The counters as `casx encounters generate` reports them.
impl std::fmt::Display for SampleStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "all-zero count columns met: {}, speeds held at the envelope: {}, candidates rejected: {}",
            self.all_zero_columns, self.speed_clamps, self.rejections
        )
    }
}

impl SampleStats {
    /// Adds another set of counters to this one.
    pub fn add(&mut self, other: &SampleStats) {
        self.all_zero_columns += other.all_zero_columns;
        self.speed_clamps += other.speed_clamps;
        self.rejections += other.rejections;
    }
}

/// A defensive-mixture proposal for one initial variable: with probability `mix` the bin is drawn
/// from `bin_probabilities`, otherwise from the model's own conditional. Because the proposal
/// keeps the model's conditional as a component, every bin the model can produce stays possible
/// and the importance ratio p/q is at most `1 / (1 - mix)`.
#[derive(Debug, Clone, PartialEq)]
pub struct BinProposal {
    /// Probability of drawing from `bin_probabilities` instead of the model (in `[0, 1)`).
    pub mix: f64,
    /// A distribution over the variable's bins (sums to 1).
    pub bin_probabilities: Vec<f64>,
}

/// A sample of the dynamic Bayesian network: the initial bins and the continuous value of every
/// initial variable at each second.
#[derive(Debug, Clone, PartialEq)]
pub struct DbnSample {
    /// Number of initial variables (row length of `values`).
    pub variables: usize,
    /// 0-based bin of each initial variable at `t = 0`.
    pub initial_bins: Vec<usize>,
    /// Time-major values: `values[t * variables + i]` is variable `i` at second `t`. Categorical
    /// variables hold their 1-based bin number, continuous ones a value in their bin (exactly 0
    /// in a bin that straddles 0).
    pub values: Vec<f64>,
    /// Importance weight p/q of the initial sample (1 without a proposal).
    pub weight: f64,
}

impl DbnSample {
    /// Number of one-second samples.
    pub fn steps(&self) -> usize {
        self.values.len() / self.variables
    }

    /// Value of initial variable `var` at second `t`.
    #[inline]
    pub fn value(&self, t: usize, var: usize) -> f64 {
        self.values[t * self.variables + var]
    }
}

/// An MIT LL Bayesian-network encounter model (initial and transition networks, bin boundaries,
/// within-bin resample rates), with cumulative count tables for fast sampling.
#[derive(Debug, Clone)]
pub struct BayesNetModel {
    file: PathBuf,
    initial: Network,
    transition: Network,
    /// Per initial variable: `None` for categorical, else `bins + 1` edges.
    boundaries: Vec<Option<Vec<f64>>>,
    /// Per initial variable: the bin straddling 0 (value exactly 0), if any.
    zero_bins: Vec<Option<usize>>,
    resample_rates: Vec<f64>,
    /// (initial variable index of a "(t)" variable, transition index of its "(t+1)" variable).
    temporal_map: Vec<(usize, usize)>,
    /// `dynamic_target[i]` = transition index of the "(t+1)" variable of initial variable `i`.
    dynamic_target: Vec<Option<usize>>,
}

/// Lines of one `#` section.
struct Section<'a> {
    name: &'a str,
    header_line: usize,
    lines: Vec<(usize, &'a str)>,
}

fn split_sections(text: &str) -> Vec<Section<'_>> {
    let mut sections: Vec<Section<'_>> = Vec::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.trim_end_matches(['\r', ' ', '\t']);
        let number = index + 1;
        if let Some(name) = line.strip_prefix('#') {
            sections.push(Section {
                name: name.trim(),
                header_line: number,
                lines: Vec::new(),
            });
        } else if let Some(section) = sections.last_mut()
            && !line.trim().is_empty()
        {
            section.lines.push((number, line));
        }
    }
    sections
}

struct Parser<'a> {
    file: &'a Path,
    sections: Vec<Section<'a>>,
    next: usize,
}

impl<'a> Parser<'a> {
    fn error(&self, line: usize, section: &str, expected: impl Into<String>) -> EncounterError {
        EncounterError::ModelParse {
            file: self.file.to_path_buf(),
            line,
            section: section.to_string(),
            expected: expected.into(),
        }
    }

    fn section(&mut self, name: &str) -> Result<Section<'a>> {
        let Some(section) = self.sections.get_mut(self.next) else {
            let line = self
                .sections
                .last()
                .map(|s| s.lines.last().map_or(s.header_line, |l| l.0) + 1)
                .unwrap_or(1);
            return Err(self.error(
                line,
                name,
                format!("a `# {name}` section, found end of file"),
            ));
        };
        if section.name != name {
            let (line, found) = (section.header_line, section.name.to_string());
            return Err(self.error(line, name, format!("`# {name}`, found `# {found}`")));
        }
        self.next += 1;
        Ok(Section {
            name: section.name,
            header_line: section.header_line,
            lines: std::mem::take(&mut section.lines),
        })
    }

    fn numbers(&self, section: &Section<'_>, line: usize, text: &str) -> Result<Vec<f64>> {
        text.split_whitespace()
            .map(|token| {
                token.parse::<f64>().map_err(|_| {
                    self.error(line, section.name, format!("a number, found `{token}`"))
                })
            })
            .collect()
    }

    fn labels(&mut self, name: &str) -> Result<Vec<String>> {
        let section = self.section(name)?;
        let Some(&(line, text)) = section.lines.first() else {
            return Err(self.error(section.header_line, name, "one line of quoted labels"));
        };
        let labels: Vec<String> = text
            .split(',')
            .map(|l| l.trim().trim_matches('"').to_string())
            .collect();
        if labels.iter().any(String::is_empty) {
            return Err(self.error(line, name, "non-empty, comma-separated quoted labels"));
        }
        Ok(labels)
    }

    fn adjacency(&mut self, name: &str, n: usize) -> Result<Vec<Vec<bool>>> {
        let section = self.section(name)?;
        if section.lines.len() != n {
            let line = section.lines.first().map_or(section.header_line, |l| l.0);
            return Err(self.error(
                line,
                name,
                format!(
                    "{n} rows of the {n} x {n} 0/1 adjacency matrix, found {}",
                    section.lines.len()
                ),
            ));
        }
        let mut rows = Vec::with_capacity(n);
        for &(line, text) in &section.lines {
            let values = self.numbers(&section, line, text)?;
            if values.len() != n || values.iter().any(|&v| v != 0.0 && v != 1.0) {
                return Err(self.error(line, name, format!("{n} entries each 0 or 1")));
            }
            rows.push(values.iter().map(|&v| v == 1.0).collect());
        }
        Ok(rows)
    }

    fn bin_counts(&mut self, name: &str, n: usize) -> Result<Vec<usize>> {
        let section = self.section(name)?;
        let (line, values) = self.one_row(&section)?;
        if values.len() != n || values.iter().any(|&v| v < 1.0 || v.fract() != 0.0) {
            return Err(self.error(
                line,
                name,
                format!("{n} positive integer bin counts, found {}", values.len()),
            ));
        }
        Ok(values.iter().map(|&v| v as usize).collect())
    }

    fn one_row(&self, section: &Section<'_>) -> Result<(usize, Vec<f64>)> {
        let mut values = Vec::new();
        for &(line, text) in &section.lines {
            values.extend(self.numbers(section, line, text)?);
        }
        let line = section.lines.first().map_or(section.header_line, |l| l.0);
        Ok((line, values))
    }

    /// Reads the counts of the variables in `drawn` and builds their tables.
    fn counts(
        &mut self,
        name: &str,
        adjacency: &[Vec<bool>],
        bins: &[usize],
        drawn: &[usize],
    ) -> Result<Vec<Option<Cpt>>> {
        let section = self.section(name)?;
        let (line, values) = self.one_row(&section)?;
        let mut cpts: Vec<Option<Cpt>> = vec![None; bins.len()];
        let mut expected_len = 0usize;
        let mut layouts = Vec::new();
        for &child in drawn {
            let parents: Vec<usize> = (0..bins.len()).filter(|&p| adjacency[p][child]).collect();
            let mut strides = Vec::with_capacity(parents.len());
            let mut columns = 1usize;
            for &p in &parents {
                strides.push(columns);
                columns *= bins[p];
            }
            expected_len += bins[child] * columns;
            layouts.push((child, parents, strides, columns));
        }
        if values.len() != expected_len {
            return Err(self.error(
                line,
                name,
                format!(
                    "{expected_len} counts (sum over the drawn variables of bins x parent configurations), found {}",
                    values.len()
                ),
            ));
        }
        if let Some(bad) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(self.error(line, name, format!("non-negative counts, found {bad}")));
        }
        let mut offset = 0;
        for (child, parents, strides, columns) in layouts {
            let r = bins[child];
            let mut cumulative = values[offset..offset + r * columns].to_vec();
            for column in cumulative.chunks_mut(r) {
                for k in 1..r {
                    column[k] += column[k - 1];
                }
            }
            offset += r * columns;
            cpts[child] = Some(Cpt {
                bins: r,
                parents,
                strides,
                cumulative,
            });
        }
        Ok(cpts)
    }
}

/// Topological order of the variables in `drawn` under `adjacency` (row = parent), or the index
/// of a variable on a cycle.
fn topological_order(
    adjacency: &[Vec<bool>],
    drawn: &[usize],
) -> std::result::Result<Vec<usize>, usize> {
    let n = adjacency.len();
    let mut is_drawn = vec![false; n];
    for &d in drawn {
        is_drawn[d] = true;
    }
    let mut placed = vec![false; n];
    for v in 0..n {
        if !is_drawn[v] {
            placed[v] = true; // given (the "(t)" variables of a transition network)
        }
    }
    let mut order = Vec::with_capacity(drawn.len());
    while order.len() < drawn.len() {
        let before = order.len();
        for &v in drawn {
            if !placed[v] && (0..n).all(|p| !adjacency[p][v] || placed[p]) {
                placed[v] = true;
                order.push(v);
            }
        }
        if order.len() == before {
            return Err(*drawn.iter().find(|&&v| !placed[v]).unwrap_or(&0));
        }
    }
    Ok(order)
}

impl BayesNetModel {
    /// Reads and parses a model file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| EncounterError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses the text of a model file; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let mut parser = Parser {
            file,
            sections: split_sections(text),
            next: 0,
        };
        let labels_initial = parser.labels("labels_initial")?;
        let n = labels_initial.len();
        let g_initial = parser.adjacency("G_initial", n)?;
        let r_initial = parser.bin_counts("r_initial", n)?;
        let all: Vec<usize> = (0..n).collect();
        let order_initial = topological_order(&g_initial, &all).map_err(|v| {
            parser.error(
                1,
                "G_initial",
                format!(
                    "an acyclic graph; variable {} is on a cycle",
                    labels_initial[v]
                ),
            )
        })?;
        let cpts_initial = parser.counts("N_initial", &g_initial, &r_initial, &all)?;

        let labels_transition = parser.labels("labels_transition")?;
        let m = labels_transition.len();
        let g_transition = parser.adjacency("G_transition", m)?;
        let r_transition = parser.bin_counts("r_transition", m)?;
        if m < n {
            return Err(parser.error(
                1,
                "labels_transition",
                format!("at least the {n} initial variables, found {m}"),
            ));
        }
        let current: Vec<usize> = (0..m)
            .filter(|&i| labels_transition[i].contains("(t)"))
            .collect();
        let next: Vec<usize> = (0..m)
            .filter(|&i| labels_transition[i].contains("(t+1)"))
            .collect();
        if current.len() != next.len() || next.iter().any(|&j| j < n) || next.len() != m - n {
            return Err(parser.error(
                1,
                "labels_transition",
                "the initial variables (the dynamic ones marked `(t)`) followed by one `(t+1)` variable per `(t)` variable",
            ));
        }
        for (&c, &j) in current.iter().zip(&next) {
            if r_transition[c] != r_transition[j] || c >= n || r_transition[c] != r_initial[c] {
                return Err(parser.error(
                    1,
                    "r_transition",
                    format!(
                        "`{}` and `{}` to have the same bin count as the initial variable",
                        labels_transition[c], labels_transition[j]
                    ),
                ));
            }
        }
        let order_transition = topological_order(&g_transition, &next).map_err(|v| {
            parser.error(
                1,
                "G_transition",
                format!(
                    "an acyclic graph; variable {} is on a cycle",
                    labels_transition[v]
                ),
            )
        })?;
        let cpts_transition = parser.counts("N_transition", &g_transition, &r_transition, &next)?;

        let section = parser.section("boundaries")?;
        if section.lines.len() != n {
            return Err(parser.error(
                section.header_line,
                "boundaries",
                format!(
                    "{n} lines (one per initial variable), found {}",
                    section.lines.len()
                ),
            ));
        }
        let mut boundaries = Vec::with_capacity(n);
        for (i, &(line, text)) in section.lines.iter().enumerate() {
            if text.trim() == "*" {
                boundaries.push(None);
                continue;
            }
            let edges = parser.numbers(&section, line, text)?;
            if edges.len() != r_initial[i] + 1 || edges.windows(2).any(|w| w[1] <= w[0]) {
                return Err(parser.error(
                    line,
                    "boundaries",
                    format!(
                        "`*` or {} increasing bin edges for `{}`, found {} values",
                        r_initial[i] + 1,
                        labels_initial[i],
                        edges.len()
                    ),
                ));
            }
            boundaries.push(Some(edges));
        }
        let section = parser.section("resample_rates")?;
        let (line, resample_rates) = parser.one_row(&section)?;
        if resample_rates.len() != n || resample_rates.iter().any(|&r| !(0.0..=1.0).contains(&r)) {
            return Err(parser.error(
                line,
                "resample_rates",
                format!("{n} probabilities in [0, 1]"),
            ));
        }
        let zero_bins = boundaries
            .iter()
            .map(|b| {
                b.as_ref()
                    .and_then(|edges| edges.windows(2).position(|w| w[0] < 0.0 && w[1] > 0.0))
            })
            .collect();
        let temporal_map: Vec<(usize, usize)> =
            current.iter().copied().zip(next.iter().copied()).collect();
        let mut dynamic_target = vec![None; n];
        for &(c, j) in &temporal_map {
            dynamic_target[c] = Some(j);
        }
        Ok(Self {
            file: file.to_path_buf(),
            initial: Network {
                labels: labels_initial,
                bins: r_initial,
                cpts: cpts_initial,
                order: order_initial,
            },
            transition: Network {
                labels: labels_transition,
                bins: r_transition,
                cpts: cpts_transition,
                order: order_transition,
            },
            boundaries,
            zero_bins,
            resample_rates,
            temporal_map,
            dynamic_target,
        })
    }

    /// The file the model was read from.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// Labels of the initial variables, as written in the file (e.g. `\dot h_1`).
    pub fn labels(&self) -> &[String] {
        &self.initial.labels
    }

    /// Labels of the transition network's variables.
    pub fn transition_labels(&self) -> &[String] {
        &self.transition.labels
    }

    /// Number of initial variables.
    pub fn variable_count(&self) -> usize {
        self.initial.labels.len()
    }

    /// Number of bins of initial variable `var`.
    pub fn bin_count(&self, var: usize) -> usize {
        self.initial.bins[var]
    }

    /// Bin edges of initial variable `var` (`None` when categorical).
    pub fn boundaries(&self, var: usize) -> Option<&[f64]> {
        self.boundaries[var].as_deref()
    }

    /// The bin of `var` that straddles 0 (its values are exactly 0), if any.
    pub fn zero_bin(&self, var: usize) -> Option<usize> {
        self.zero_bins[var]
    }

    /// Per-second within-bin resample probability of initial variable `var`.
    pub fn resample_rate(&self, var: usize) -> f64 {
        self.resample_rates[var]
    }

    /// Parents (initial-variable indices, ascending) of initial variable `var`.
    pub fn parents(&self, var: usize) -> &[usize] {
        self.initial.cpts[var].as_ref().map_or(&[], |c| &c.parents)
    }

    /// Pairs (initial index of a "(t)" variable, transition index of its "(t+1)" variable).
    pub fn temporal_map(&self) -> &[(usize, usize)] {
        &self.temporal_map
    }

    /// Index of the initial variable labelled `label`.
    pub fn variable_index(&self, label: &str) -> Option<usize> {
        self.initial.labels.iter().position(|l| l == label)
    }

    /// Like [`variable_index`](Self::variable_index) but an error naming the purpose when absent.
    pub fn require_variable(&self, label: &str, purpose: &str) -> Result<usize> {
        self.variable_index(label)
            .ok_or_else(|| EncounterError::MissingVariable {
                file: self.file.clone(),
                label: label.to_string(),
                purpose: purpose.to_string(),
            })
    }

    /// The number of parent configurations (count columns) of initial variable `var` whose counts
    /// are all zero.
    pub fn all_zero_column_count(&self, var: usize) -> usize {
        let cpt = self.initial.cpts[var]
            .as_ref()
            .expect("initial variables all have tables");
        (0..cpt.columns())
            .filter(|&c| cpt.column_cumulative(c)[cpt.bins - 1] <= 0.0)
            .count()
    }

    /// P(initial variable `var` is in `bin` | the parents' bins in `state`) (0-based bins of all
    /// initial variables; only the parents' entries are read).
    pub fn conditional_probability(&self, var: usize, bin: usize, state: &[usize]) -> f64 {
        let cpt = self.initial.cpts[var]
            .as_ref()
            .expect("initial variables all have tables");
        cpt.probability(cpt.column(state), bin)
    }

    /// Exact probability that every `(variable, bins)` pair of `event` holds (the variable's bin is
    /// in the list) under the initial network, by enumerating the event variables' ancestors.
    pub fn exact_event_probability(&self, event: &[(usize, Vec<usize>)]) -> f64 {
        let n = self.variable_count();
        let mut needed = vec![false; n];
        let mut stack: Vec<usize> = event.iter().map(|e| e.0).collect();
        while let Some(v) = stack.pop() {
            if !needed[v] {
                needed[v] = true;
                stack.extend_from_slice(self.parents(v));
            }
        }
        let order: Vec<usize> = self
            .initial
            .order
            .iter()
            .copied()
            .filter(|&v| needed[v])
            .collect();
        let mut allowed: Vec<Option<&[usize]>> = vec![None; n];
        for (v, bins) in event {
            allowed[*v] = Some(bins);
        }
        let mut state = vec![0usize; n];
        self.enumerate(&order, 0, &allowed, &mut state, 1.0)
    }

    fn enumerate(
        &self,
        order: &[usize],
        depth: usize,
        allowed: &[Option<&[usize]>],
        state: &mut [usize],
        mass: f64,
    ) -> f64 {
        let Some(&var) = order.get(depth) else {
            return mass;
        };
        let cpt = self.initial.cpts[var]
            .as_ref()
            .expect("initial variables all have tables");
        let column = cpt.column(state);
        let mut total = 0.0;
        for bin in 0..cpt.bins {
            if allowed[var].is_some_and(|a| !a.contains(&bin)) {
                continue;
            }
            let p = cpt.probability(column, bin);
            if p > 0.0 {
                state[var] = bin;
                total += self.enumerate(order, depth + 1, allowed, state, mass * p);
            }
        }
        total
    }

    /// A continuous value drawn uniformly within `bin` of initial variable `var` (exactly 0 in the
    /// bin straddling 0; the 1-based bin number for categorical variables).
    #[inline]
    pub fn value_in_bin<R: Rng + ?Sized>(&self, var: usize, bin: usize, rng: &mut R) -> f64 {
        match &self.boundaries[var] {
            None => (bin + 1) as f64,
            Some(_) if self.zero_bins[var] == Some(bin) => 0.0,
            Some(edges) => {
                let (lo, hi) = (edges[bin], edges[bin + 1]);
                lo + (hi - lo) * rng.random::<f64>()
            }
        }
    }

    /// Samples the initial network (ancestral sampling in topological order) into `bins`
    /// (0-based), drawing the variables that have a proposal from it; returns the importance
    /// weight p/q (1 without proposals).
    pub fn sample_initial_bins<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        proposals: &[Option<BinProposal>],
        bins: &mut [usize],
        stats: &mut SampleStats,
    ) -> f64 {
        let mut weight = 1.0;
        for &var in &self.initial.order {
            let cpt = self.initial.cpts[var]
                .as_ref()
                .expect("initial variables all have tables");
            let column = cpt.column(bins);
            match proposals.get(var).and_then(Option::as_ref) {
                None => bins[var] = cpt.draw(column, rng, stats),
                Some(proposal) => {
                    let bin = if rng.random::<f64>() < proposal.mix {
                        draw_from_probabilities(&proposal.bin_probabilities, rng)
                    } else {
                        cpt.draw(column, rng, stats)
                    };
                    let p = cpt.probability(column, bin);
                    let q =
                        (1.0 - proposal.mix) * p + proposal.mix * proposal.bin_probabilities[bin];
                    weight *= p / q;
                    bins[var] = bin;
                }
            }
        }
        weight
    }

    /// Samples the whole dynamic network for `steps` one-second samples (`t = 0..steps`): the
    /// initial network, then `steps - 1` transitions. A transition that keeps a variable in its
    /// bin keeps its continuous value; otherwise the value is redrawn in the new bin. Each second
    /// each continuous variable is also redrawn within its bin with its resample rate.
    pub fn sample_dbn<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        steps: usize,
        proposals: &[Option<BinProposal>],
        stats: &mut SampleStats,
    ) -> DbnSample {
        let n = self.variable_count();
        let mut initial_bins = vec![0usize; n];
        let weight = self.sample_initial_bins(rng, proposals, &mut initial_bins, stats);
        let mut values = Vec::with_capacity(n * steps.max(1));
        for (var, &bin) in initial_bins.iter().enumerate() {
            values.push(self.value_in_bin(var, bin, rng));
        }
        let first = values.clone();
        let following =
            self.continue_dbn(rng, &initial_bins, &first, steps.saturating_sub(1), stats);
        values.extend_from_slice(&following);
        DbnSample {
            variables: n,
            initial_bins,
            values,
            weight,
        }
    }

    /// Runs the transition network for `transitions` seconds from one time slice: `bins` (0-based)
    /// and `values` hold every initial variable at that second. Returns the values of the
    /// following `transitions` seconds, time-major (`transitions * variable_count()` values),
    /// with the rules of [`Self::sample_dbn`] (which is the initial network followed by this).
    pub fn continue_dbn<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        bins: &[usize],
        values: &[f64],
        transitions: usize,
        stats: &mut SampleStats,
    ) -> Vec<f64> {
        let n = self.variable_count();
        assert!(
            bins.len() == n && values.len() == n,
            "a time slice has one bin and one value per initial variable"
        );
        let mut out = Vec::with_capacity(n * transitions);
        let mut state = vec![0usize; self.transition.labels.len()];
        state[..n].copy_from_slice(bins);
        let mut previous = values.to_vec();
        for _ in 0..transitions {
            for &var in &self.transition.order {
                let cpt = self.transition.cpts[var]
                    .as_ref()
                    .expect("drawn variables have tables");
                state[var] = cpt.draw(cpt.column(&state), rng, stats);
            }
            for var in 0..n {
                let old = previous[var];
                let value = match self.dynamic_target[var] {
                    Some(next) if state[next] != state[var] => {
                        state[var] = state[next];
                        self.value_in_bin(var, state[var], rng)
                    }
                    _ => {
                        let rate = self.resample_rates[var];
                        if rate > 0.0 && rng.random::<f64>() < rate {
                            self.value_in_bin(var, state[var], rng)
                        } else {
                            old
                        }
                    }
                };
                out.push(value);
                previous[var] = value;
            }
        }
        out
    }
}

/// Index drawn from a discrete distribution given as probabilities (summing to 1).
pub(crate) fn draw_from_probabilities<R: Rng + ?Sized>(
    probabilities: &[f64],
    rng: &mut R,
) -> usize {
    let u = rng.random::<f64>();
    let mut acc = 0.0;
    for (i, &p) in probabilities.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probabilities.iter().rposition(|&p| p > 0.0).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A two-variable model: A (2 bins) -> B (3 bins, continuous edges -1 -0.5 0.5 1, zero bin 1),
    /// B dynamic with B(t+1) <- B(t).
    pub(crate) const TINY: &str = "# labels_initial\n\"A\", \"B\"\n# G_initial\n0 1\n0 0\n# r_initial\n2 3\n\
# N_initial\n3 1 1 0 2 0 0 0\n# labels_transition\n\"A\", \"B(t)\", \"B(t+1)\"\n# G_transition\n0 0 0\n0 0 1\n0 0 0\n\
# r_transition\n2 3 3\n# N_transition\n10 0 0 0 10 0 0 0 0\n# boundaries\n*\n-1 -0.5 0.5 1\n# resample_rates\n0 0.5\n";

    fn tiny() -> BayesNetModel {
        BayesNetModel::parse(TINY, Path::new("tiny.txt")).unwrap()
    }

    #[test]
    fn parses_column_major_counts_and_zero_bins() {
        let m = tiny();
        // N_initial: A's 2x1 matrix = [3 1]; B's 3x2 matrix column-major: column A=1 -> [1 0 2],
        // column A=2 -> [0 0 0] (all zero).
        assert_eq!(m.conditional_probability(0, 0, &[0, 0]), 0.75);
        assert_eq!(m.conditional_probability(1, 2, &[0, 0]), 2.0 / 3.0);
        assert_eq!(
            m.conditional_probability(1, 1, &[1, 0]),
            1.0 / 3.0,
            "all-zero column is uniform"
        );
        assert_eq!(m.zero_bin(1), Some(1));
        assert_eq!(m.all_zero_column_count(1), 1);
        assert_eq!(m.temporal_map(), &[(1, 2)]);
        // P(B in bin 2) = 0.75 * 2/3 + 0.25 * 1/3 = 7/12.
        let p = m.exact_event_probability(&[(1, vec![2])]);
        assert!((p - 7.0 / 12.0).abs() < 1e-15);
    }

    #[test]
    fn sampler_matches_hand_probabilities_and_counts_all_zero_columns() {
        let m = tiny();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut stats = SampleStats::default();
        let n = 60_000;
        let mut bin2 = 0;
        let mut zero_values_ok = true;
        for _ in 0..n {
            let s = m.sample_dbn(&mut rng, 5, &[], &mut stats);
            if s.initial_bins[1] == 2 {
                bin2 += 1;
            }
            // The transition keeps B's bin (only diagonal counts except column 3, which is all
            // zero and so uniform), and bin 1 is exactly 0.
            for t in 0..5 {
                let v = s.value(t, 1);
                if v > -0.5 && v < 0.5 && v != 0.0 {
                    zero_values_ok = false;
                }
            }
        }
        let f = bin2 as f64 / n as f64;
        // 7/12 = 0.5833; sd = sqrt(p(1-p)/n) = 0.002: 5 sd tolerance.
        assert!((f - 7.0 / 12.0).abs() < 0.01, "{f}");
        assert!(zero_values_ok);
        // A = 2 has probability 1/4: about n/4 all-zero draws in the initial network, plus the
        // transitions from B bin 2 (column 3 of B(t+1) is all zero): each sample in bin 2 costs
        // at least one more.
        assert!(stats.all_zero_columns as f64 > 0.24 * n as f64, "{stats:?}");
    }

    #[test]
    fn same_bin_keeps_value_unless_resampled() {
        let m = tiny();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut stats = SampleStats::default();
        let mut kept = 0;
        let mut changed = 0;
        for _ in 0..5000 {
            let s = m.sample_dbn(&mut rng, 2, &[], &mut stats);
            // B in bin 0 transitions to bin 0 with certainty (counts 10 0 0): the value changes only
            // by resampling (rate 0.5).
            if s.initial_bins[1] == 0 {
                if s.value(0, 1) == s.value(1, 1) {
                    kept += 1;
                } else {
                    changed += 1;
                }
            }
        }
        let f = changed as f64 / (kept + changed) as f64;
        assert!((f - 0.5).abs() < 0.06, "{f} of {}", kept + changed);
    }

    #[test]
    fn rejects_malformed_files_with_line_and_section() {
        let bad_count = TINY.replace("3 1 1 0 2 0 0 0", "3 1 1 0 2 0 0");
        let err = BayesNetModel::parse(&bad_count, Path::new("m.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("m.txt:9: section `N_initial`: expected 8 counts"),
            "{err}"
        );
        let bad_token = TINY.replace("0 1\n0 0\n# r_initial", "0 x\n0 0\n# r_initial");
        let err = BayesNetModel::parse(&bad_token, Path::new("m.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("m.txt:4: section `G_initial`: expected a number, found `x`"),
            "{err}"
        );
        let missing = TINY.split("# boundaries").next().unwrap();
        let err = BayesNetModel::parse(missing, Path::new("m.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(
                "section `boundaries`: expected a `# boundaries` section, found end of file"
            ),
            "{err}"
        );
        let renamed = TINY.replace("# r_initial", "# r_init");
        let err = BayesNetModel::parse(&renamed, Path::new("m.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(
                "m.txt:6: section `r_initial`: expected `# r_initial`, found `# r_init`"
            ),
            "{err}"
        );
        let bad_edges = TINY.replace("-1 -0.5 0.5 1", "-1 -0.5 1");
        let err = BayesNetModel::parse(&bad_edges, Path::new("m.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("section `boundaries`: expected `*` or 4 increasing bin edges for `B`"),
            "{err}"
        );
    }

    #[test]
    fn proposal_weights_are_p_over_q() {
        let m = tiny();
        let proposals = vec![
            None,
            Some(BinProposal {
                mix: 0.5,
                bin_probabilities: vec![1.0, 0.0, 0.0],
            }),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut stats = SampleStats::default();
        let mut bins = [0usize; 2];
        for _ in 0..100 {
            let w = m.sample_initial_bins(&mut rng, &proposals, &mut bins, &mut stats);
            let p = m.conditional_probability(1, bins[1], &bins);
            let t = if bins[1] == 0 { 1.0 } else { 0.0 };
            assert!((w - p / (0.5 * p + 0.5 * t)).abs() < 1e-12);
        }
    }
}
