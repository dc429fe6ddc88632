//! The probabilistic pilot-response system model (paper section "Effect of complexity",
//! FORMULATION section 7).
//!
//! With `N` advisory dimensions and a probability `P_none` that the pilot responds to none, each
//! dimension is responded to independently with `p = 1 - P_none^(1/N)`; a given subset of `k`
//! dimensions is the response with probability `p^k (1 - p)^(N - k)`, and the system P(NMAC) is the
//! sum over subsets of that probability times P(NMAC | that subset responded).

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};

/// Most dimensions a model may have (subsets are bitmasks; 2^16 subsets is already far beyond use).
pub const MAX_DIMENSIONS: usize = 16;

/// Probability that the pilot responds to any one dimension: `1 - p_none^(1/n)`.
pub fn response_probability(p_none: f64, dimensions: usize) -> f64 {
    1.0 - p_none.powf(1.0 / dimensions as f64)
}

/// Probability that the response is one given subset of `k` of the `n` dimensions:
/// `p^k (1 - p)^(n - k)`.
pub fn subset_probability(p: f64, k: usize, n: usize) -> f64 {
    // powi(0) is 1 even for a zero base, which is what p = 1 (P_none = 0) needs.
    p.powi(k as i32) * (1.0 - p).powi((n - k) as i32)
}

/// P(NMAC) when exactly one subset of the dimensions is responded to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubsetPNmac {
    /// Bitmask over [`ResponseModel::dimensions`] (bit `i` = dimension `i` responded).
    pub mask: u32,
    /// Canonical name: the dimensions in model order joined with `+`, `None` for the empty subset.
    pub name: String,
    /// The entry as written in the input (before canonicalisation).
    pub written: String,
    /// P(NMAC | exactly this subset responded).
    pub p_nmac: f64,
}

/// P(NMAC) per responded subset for a set of advisory dimensions (names such as `H`, `V`, `S`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResponseModel {
    dimensions: Vec<String>,
    /// One entry per subset, in input order.
    entries: Vec<SubsetPNmac>,
}

/// One row of a [`SystemResponse`]: a responded subset, its probability and its P(NMAC).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubsetResponse {
    /// Canonical subset name (`None`, `H`, `H+S`, ...).
    pub subset: String,
    /// Number of dimensions in the subset.
    pub size: usize,
    /// P(NMAC | this subset responded).
    pub p_nmac: f64,
    /// Probability that exactly this subset is the response.
    pub probability: f64,
}

/// The system P(NMAC) of a model at one `P_none`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SystemResponse {
    /// Canonical name of the system: all its dimensions joined with `+`.
    pub system: String,
    /// The system's dimensions.
    pub dimensions: Vec<String>,
    /// Probability of responding to no dimension.
    pub p_none: f64,
    /// Probability of responding to each single dimension, `1 - P_none^(1/N)`.
    pub p_response: f64,
    /// One row per subset, in the model's entry order.
    pub subsets: Vec<SubsetResponse>,
    /// The system P(NMAC): the probability-weighted sum of the rows.
    pub total_p_nmac: f64,
    /// `total_p_nmac` divided by P(NMAC | no response), `None` when the latter is 0.
    pub ratio_to_none: Option<f64>,
}

/// One point of a P_none sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Probability of responding to no dimension.
    pub p_none: f64,
    /// System P(NMAC).
    pub total_p_nmac: f64,
    /// System P(NMAC) over P(NMAC | no response) (the paper's last figure), `None` when the latter
    /// is 0.
    pub ratio_to_none: Option<f64>,
}

impl ResponseModel {
    /// Parses a comma-separated list of `SUBSET=P_NMAC` entries, such as
    /// `None=3.01e-3,H=8.08e-5,V=2.14e-5,H+V=1.68e-5`.
    ///
    /// A subset is `None` (any case) or dimension names joined with `+` in any order (`S+H` is
    /// `H+S`). Names are letters, digits and `_`. The dimensions are those named anywhere in the
    /// list, in order of first appearance, and every one of their subsets needs exactly one entry.
    ///
    /// # Errors
    /// [`MetricsError::MalformedSubsetEntry`] naming the entry, [`MetricsError::DuplicateSubset`] or
    /// [`MetricsError::MissingSubset`].
    pub fn parse(list: &str) -> Result<Self> {
        let mut pairs = Vec::new();
        for (index, entry) in list.split(',').enumerate() {
            let malformed = |reason: &str| MetricsError::MalformedSubsetEntry {
                index,
                entry: entry.trim().to_string(),
                reason: reason.to_string(),
            };
            let Some((name, value)) = entry.split_once('=') else {
                return Err(if entry.trim().is_empty() {
                    malformed("empty entry (expected SUBSET=P_NMAC, e.g. H+S=4.33e-5)")
                } else {
                    malformed("no `=` (expected SUBSET=P_NMAC, e.g. H+S=4.33e-5)")
                });
            };
            let value: f64 = value.trim().parse().map_err(|_| {
                malformed(&format!(
                    "`{}` is not a number (expected a probability such as 4.33e-5)",
                    value.trim()
                ))
            })?;
            pairs.push((
                index,
                entry.trim().to_string(),
                name.trim().to_string(),
                value,
            ));
        }
        Self::build(pairs)
    }

    /// Builds a model from `(subset name, P(NMAC))` pairs; names as in [`parse`](Self::parse).
    pub fn new<S: AsRef<str>>(entries: impl IntoIterator<Item = (S, f64)>) -> Result<Self> {
        let pairs = entries
            .into_iter()
            .enumerate()
            .map(|(index, (name, value))| {
                let name = name.as_ref().trim().to_string();
                (index, format!("{name}={value}"), name, value)
            })
            .collect();
        Self::build(pairs)
    }

    /// `pairs`: (index, entry as written, subset name, value).
    fn build(pairs: Vec<(usize, String, String, f64)>) -> Result<Self> {
        let mut dimensions: Vec<String> = Vec::new();
        let mut parsed: Vec<(usize, String, Vec<usize>, f64)> = Vec::new();
        for (index, entry, name, value) in pairs {
            let malformed = |reason: String| MetricsError::MalformedSubsetEntry {
                index,
                entry: entry.clone(),
                reason,
            };
            if !(0.0..=1.0).contains(&value) {
                return Err(malformed(format!(
                    "P(NMAC) {value} is not a probability (expected a value in [0, 1])"
                )));
            }
            let mut members = Vec::new();
            if !name.eq_ignore_ascii_case("none") {
                for part in name.split('+').map(str::trim) {
                    if part.is_empty() {
                        return Err(malformed(format!(
                            "subset `{name}` has an empty dimension name (expected names joined \
                             with `+`, e.g. H+S, or None)"
                        )));
                    }
                    if part.eq_ignore_ascii_case("none") {
                        return Err(malformed(format!(
                            "`None` cannot be combined with dimensions in `{name}`"
                        )));
                    }
                    if !part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                        return Err(malformed(format!(
                            "dimension name `{part}` has characters other than letters, digits \
                             and `_`"
                        )));
                    }
                    let position = match dimensions.iter().position(|d| d == part) {
                        Some(position) => position,
                        None => {
                            dimensions.push(part.to_string());
                            dimensions.len() - 1
                        }
                    };
                    if members.contains(&position) {
                        return Err(malformed(format!(
                            "dimension `{part}` appears twice in `{name}`"
                        )));
                    }
                    members.push(position);
                }
            }
            parsed.push((index, entry, members, value));
        }
        if dimensions.len() > MAX_DIMENSIONS {
            return Err(MetricsError::InvalidParameter {
                parameter: "pilot-response dimensions",
                value: dimensions.len().to_string(),
                expected: "at most 16 dimensions",
            });
        }
        if parsed.is_empty() {
            return Err(MetricsError::InvalidParameter {
                parameter: "pilot-response P(NMAC) list",
                value: "empty".into(),
                expected: "at least the entry None=...",
            });
        }
        let mut entries: Vec<SubsetPNmac> = Vec::with_capacity(parsed.len());
        for (_, written, members, p_nmac) in parsed {
            let mask = members.iter().fold(0u32, |m, &i| m | (1 << i));
            let name = subset_name(&dimensions, mask);
            if let Some(previous) = entries.iter().find(|e| e.mask == mask) {
                return Err(MetricsError::DuplicateSubset {
                    subset: name,
                    first: previous.written.clone(),
                    second: written,
                });
            }
            entries.push(SubsetPNmac {
                mask,
                name,
                written,
                p_nmac,
            });
        }
        let model = Self {
            dimensions,
            entries,
        };
        model.check_complete()?;
        Ok(model)
    }

    fn check_complete(&self) -> Result<()> {
        let n = self.dimensions.len();
        // Report missing subsets smallest first so `None` is named before pairs.
        let mut masks: Vec<u32> = (0..1u32 << n).collect();
        masks.sort_by_key(|m| (m.count_ones(), *m));
        for mask in masks {
            if !self.entries.iter().any(|e| e.mask == mask) {
                return Err(MetricsError::MissingSubset {
                    subset: subset_name(&self.dimensions, mask),
                    dimensions: self.dimensions.join("+"),
                });
            }
        }
        Ok(())
    }

    /// The dimensions, in order of first appearance.
    pub fn dimensions(&self) -> &[String] {
        &self.dimensions
    }

    /// The subsets and their P(NMAC), in input order.
    pub fn entries(&self) -> &[SubsetPNmac] {
        &self.entries
    }

    /// Canonical name of the whole system (its dimensions joined with `+`, `None` if it has none).
    pub fn system_name(&self) -> String {
        subset_name(&self.dimensions, (1u32 << self.dimensions.len()) - 1)
    }

    /// P(NMAC | no dimension responded).
    pub fn none_p_nmac(&self) -> f64 {
        self.entries
            .iter()
            .find(|e| e.mask == 0)
            .map(|e| e.p_nmac)
            .expect("a complete model has the empty subset")
    }

    /// Whether the model has a dimension of that name.
    pub fn has_dimension(&self, dimension: &str) -> bool {
        self.dimensions.iter().any(|d| d == dimension)
    }

    /// The model of the system without `dimension`: the subsets that do not contain it, with the
    /// remaining dimensions (so `N` drops by one).
    pub fn without(&self, dimension: &str) -> Result<Self> {
        let Some(removed) = self.dimensions.iter().position(|d| d == dimension) else {
            return Err(MetricsError::UnknownDimension {
                dimension: dimension.to_string(),
                dimensions: self.dimensions.join("+"),
            });
        };
        let dimensions: Vec<String> = self
            .dimensions
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != removed)
            .map(|(_, d)| d.clone())
            .collect();
        // Squeeze bit `removed` out of every mask that does not have it set.
        let low = (1u32 << removed) - 1;
        let entries = self
            .entries
            .iter()
            .filter(|e| e.mask & (1 << removed) == 0)
            .map(|e| {
                let mask = (e.mask & low) | ((e.mask >> 1) & !low);
                SubsetPNmac {
                    mask,
                    name: subset_name(&dimensions, mask),
                    written: e.written.clone(),
                    p_nmac: e.p_nmac,
                }
            })
            .collect();
        Ok(Self {
            dimensions,
            entries,
        })
    }

    /// The system P(NMAC) at `p_none`, with every subset's probability.
    ///
    /// # Errors
    /// `p_none` outside [0, 1].
    pub fn evaluate(&self, p_none: f64) -> Result<SystemResponse> {
        if !(0.0..=1.0).contains(&p_none) {
            return Err(MetricsError::InvalidParameter {
                parameter: "P_none",
                value: p_none.to_string(),
                expected: "a probability in [0, 1]",
            });
        }
        let n = self.dimensions.len();
        // With no dimension at all the pilot can only "respond to none".
        let p = if n == 0 {
            0.0
        } else {
            response_probability(p_none, n)
        };
        let subsets: Vec<SubsetResponse> = self
            .entries
            .iter()
            .map(|e| {
                let k = e.mask.count_ones() as usize;
                SubsetResponse {
                    subset: e.name.clone(),
                    size: k,
                    p_nmac: e.p_nmac,
                    probability: subset_probability(p, k, n),
                }
            })
            .collect();
        let total_p_nmac = subsets.iter().map(|s| s.probability * s.p_nmac).sum();
        let none = self.none_p_nmac();
        Ok(SystemResponse {
            system: self.system_name(),
            dimensions: self.dimensions.clone(),
            p_none,
            p_response: p,
            subsets,
            total_p_nmac,
            ratio_to_none: (none > 0.0).then(|| total_p_nmac / none),
        })
    }

    /// The system P(NMAC) at `P_none = i / steps` for `i = 0..=steps` (the paper's figure uses 200
    /// steps).
    ///
    /// # Errors
    /// `steps == 0`.
    pub fn sweep(&self, steps: usize) -> Result<Vec<SweepPoint>> {
        if steps == 0 {
            return Err(MetricsError::InvalidParameter {
                parameter: "sweep steps",
                value: "0".into(),
                expected: "at least 1 step",
            });
        }
        (0..=steps)
            .map(|i| {
                let r = self.evaluate(i as f64 / steps as f64)?;
                Ok(SweepPoint {
                    p_none: r.p_none,
                    total_p_nmac: r.total_p_nmac,
                    ratio_to_none: r.ratio_to_none,
                })
            })
            .collect()
    }
}

/// Canonical name of a subset mask over `dimensions`.
fn subset_name(dimensions: &[String], mask: u32) -> String {
    if mask == 0 {
        return "None".to_string();
    }
    dimensions
        .iter()
        .enumerate()
        .filter(|&(i, _)| mask & (1 << i) != 0)
        .map(|(_, d)| d.as_str())
        .collect::<Vec<_>>()
        .join("+")
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE4: &str = "None=3.01e-3,H=8.08e-5,V=2.14e-5,S=1.32e-3,H+S=4.33e-5,V+S=1.50e-5,H+V=1.68e-5,H+V+S=1.41e-5";

    #[test]
    fn subset_probabilities_sum_to_one() {
        // sum_k C(n, k) p^k (1 - p)^(n - k) = (p + 1 - p)^n = 1, including the P_none = 0 and 1 ends.
        for n in 1..6usize {
            for p_none in [0.0, 0.1, 0.5, 1.0] {
                let p = response_probability(p_none, n);
                let sum: f64 = (0..1u32 << n)
                    .map(|m| subset_probability(p, m.count_ones() as usize, n))
                    .sum();
                assert!((sum - 1.0).abs() < 1e-12, "n {n} p_none {p_none}: {sum}");
                // The empty subset has probability (1 - p)^n = P_none.
                assert!((subset_probability(p, 0, n) - p_none).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn names_are_order_insensitive_and_canonical() {
        let model =
            ResponseModel::parse(" none = 0.5 , S+H=0.1, H=0.2 ,S=0.3").expect("a complete model");
        assert_eq!(model.dimensions(), ["S", "H"]);
        let names: Vec<_> = model.entries().iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["None", "S+H", "H", "S"]);
        assert_eq!(model.system_name(), "S+H");
        let without = model.without("S").unwrap();
        assert_eq!(without.dimensions(), ["H"]);
        let names: Vec<_> = without.entries().iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["None", "H"]);
    }

    #[test]
    fn without_renumbers_masks() {
        let model = ResponseModel::parse(TABLE4).unwrap();
        // Dimensions H, V, S; dropping V leaves H (bit 0) and S (bit 1).
        let hs = model.without("V").unwrap();
        assert_eq!(hs.dimensions(), ["H", "S"]);
        let by_name = |name: &str| {
            hs.entries()
                .iter()
                .find(|e| e.name == name)
                .unwrap()
                .clone()
        };
        assert_eq!((by_name("S").mask, by_name("S").p_nmac), (0b10, 1.32e-3));
        assert_eq!(
            (by_name("H+S").mask, by_name("H+S").p_nmac),
            (0b11, 4.33e-5)
        );
        assert_eq!(hs.entries().len(), 4);
        assert!(matches!(
            model.without("X"),
            Err(MetricsError::UnknownDimension { .. })
        ));
    }

    #[test]
    fn malformed_lists_name_the_entry() {
        let err = |list: &str| ResponseModel::parse(list).unwrap_err().to_string();
        assert_eq!(
            err("None=0.1,H=abc"),
            "pilot-response entry 1 `H=abc`: `abc` is not a number (expected a probability such as 4.33e-5)"
        );
        assert!(err("None=0.1,H").contains("entry 1 `H`: no `=`"));
        assert!(err("None=0.1,,H=0.2").contains("entry 1 ``: empty entry"));
        assert!(err("None=0.1,H+=0.2").contains("empty dimension name"));
        assert!(err("None=0.1,H+H=0.2").contains("appears twice"));
        assert!(err("None=0.1,H=1.5").contains("not a probability"));
        assert!(err("None=0.1,H-S=0.5").contains("characters other than"));
        assert!(err("None=0.1,None+H=0.5").contains("cannot be combined"));
        assert_eq!(
            err("None=0.1,H+S=0.2,H=0.1,S=0.1,S+H=0.3"),
            "pilot-response entries `H+S=0.2` and `S+H=0.3` name the same subset H+S"
        );
        assert_eq!(
            err("None=0.1,H=0.1,S=0.2"),
            "pilot-response: no P(NMAC) for the subset H+S (expected one value for every subset of \
             the dimensions H+S, `None` for the empty subset)"
        );
        assert!(err("H=0.1").contains("subset None"));
    }

    #[test]
    fn evaluate_rejects_bad_p_none() {
        let model = ResponseModel::parse(TABLE4).unwrap();
        assert!(model.evaluate(1.5).is_err());
        assert!(model.evaluate(f64::NAN).is_err());
        assert!(model.sweep(0).is_err());
    }

    #[test]
    fn p_none_one_is_the_unequipped_risk() {
        // P_none = 1: p = 0, only the empty subset has probability 1, so the total is P(NMAC|None).
        let r = ResponseModel::parse(TABLE4).unwrap().evaluate(1.0).unwrap();
        assert_eq!(r.total_p_nmac, 3.01e-3);
        assert_eq!(r.ratio_to_none, Some(1.0));
    }
}
