//! What `casx table info` shows of a table file: a typed summary, as text (`Display`) or JSON
//! (`serde`).

use std::fmt;
use std::path::Path;

use crate::error::MdpError;
use crate::table::{FORMAT_VERSION, QTable};

/// Metadata lines the text shows (the JSON carries all of it).
const METADATA_LINES_SHOWN: usize = 8;

/// A table file's axes, sizes, actions, tau values, logic hash, metadata and value range.
///
/// The fields are in the alphabetical order the JSON has always had (it was a sorted map), so
/// the JSON's bytes stay the same.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TableInfo {
    /// Action names.
    pub actions: Vec<String>,
    /// The state axes, first varies fastest.
    pub axes: Vec<AxisInfo>,
    /// The file, as given.
    pub file: String,
    /// Its size in bytes.
    pub file_bytes: u64,
    /// The file format version.
    pub format_version: u32,
    /// The logic-configuration hash, `0x` and 16 hex digits.
    pub logic_hash: String,
    /// The free-form metadata (the logic's kind, name and configuration).
    pub metadata: String,
    /// States per tau layer.
    pub states_per_layer: usize,
    /// The tau values of the layers.
    pub tau: Vec<f64>,
    /// The value type (`f32`).
    pub value_type: &'static str,
    /// The value range.
    pub values: ValuesInfo,
}

/// One state axis of a [`TableInfo`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct AxisInfo {
    /// The cut points of a continuous axis (absent for a discrete one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cuts: Option<Vec<f64>>,
    /// `continuous` or `discrete`.
    pub kind: &'static str,
    /// The axis name.
    pub name: String,
    /// Its number of points.
    pub points: usize,
}

/// The value statistics of a [`TableInfo`] (`None`, JSON `null`: not finite, e.g. no values).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ValuesInfo {
    /// Number of values.
    pub count: usize,
    /// Largest non-NaN value.
    #[serde(serialize_with = "finite_or_null")]
    pub max: f64,
    /// Mean of the non-NaN values.
    #[serde(serialize_with = "finite_or_null")]
    pub mean: f64,
    /// Smallest non-NaN value.
    #[serde(serialize_with = "finite_or_null")]
    pub min: f64,
    /// Number of NaN values.
    pub nan_count: usize,
}

fn finite_or_null<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

impl TableInfo {
    /// The summary of `table`, opened from `file`.
    ///
    /// # Errors
    /// The file's size cannot be read.
    pub fn of(table: &QTable, file: &Path) -> Result<Self, MdpError> {
        let file_bytes = std::fs::metadata(file)
            .map_err(|error| MdpError::Io {
                path: file.to_path_buf(),
                error,
            })?
            .len();
        let stats = table.stats();
        let axes = table
            .state_grid()
            .axes()
            .iter()
            .map(|axis| AxisInfo {
                cuts: axis.cuts().map(<[f64]>::to_vec),
                kind: if axis.cuts().is_some() {
                    "continuous"
                } else {
                    "discrete"
                },
                name: axis.name().to_owned(),
                points: axis.len(),
            })
            .collect();
        Ok(Self {
            actions: table.action_names().to_vec(),
            axes,
            file: file.display().to_string(),
            file_bytes,
            format_version: FORMAT_VERSION,
            logic_hash: format!("{:#018x}", table.logic_hash()),
            metadata: table.metadata().to_owned(),
            states_per_layer: table.n_states(),
            tau: table.tau_values().to_vec(),
            value_type: "f32",
            values: ValuesInfo {
                count: stats.count,
                max: stats.max,
                mean: stats.mean,
                min: stats.min,
                nan_count: stats.nan_count,
            },
        })
    }
}

impl fmt::Display for TableInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "file:       {} ({} bytes, casx Q table v{}, {})",
            self.file, self.file_bytes, self.format_version, self.value_type
        )?;
        writeln!(f, "axes:       {} (first varies fastest)", self.axes.len())?;
        for axis in &self.axes {
            match &axis.cuts {
                Some(cuts) => writeln!(
                    f,
                    "  {:<12} continuous {:>5} points  [{} .. {}]",
                    axis.name,
                    axis.points,
                    cuts[0],
                    cuts[cuts.len() - 1]
                )?,
                None => writeln!(
                    f,
                    "  {:<12} discrete   {:>5} values",
                    axis.name, axis.points
                )?,
            }
        }
        writeln!(f, "states:     {} per layer", self.states_per_layer)?;
        writeln!(
            f,
            "actions:    {} ({})",
            self.actions.len(),
            self.actions.join(", ")
        )?;
        let tau = &self.tau;
        writeln!(
            f,
            "tau:        {} layers [{} .. {}]",
            tau.len(),
            tau[0],
            tau[tau.len() - 1]
        )?;
        let v = &self.values;
        writeln!(
            f,
            "values:     {} (min {}, max {}, mean {}, NaN {})",
            v.count, v.min, v.max, v.mean, v.nan_count
        )?;
        writeln!(f, "logic hash: {}", self.logic_hash)?;
        if self.metadata.is_empty() {
            return writeln!(f, "metadata:   (none)");
        }
        let lines = self.metadata.lines().count();
        writeln!(
            f,
            "metadata:   {} bytes, {lines} lines",
            self.metadata.len()
        )?;
        for line in self.metadata.lines().take(METADATA_LINES_SHOWN) {
            writeln!(f, "  | {line}")?;
        }
        if lines > METADATA_LINES_SHOWN {
            writeln!(f, "  | ... (`casx table info --json` prints all of it)")?;
        }
        Ok(())
    }
}
