//! Rectilinear grids and multilinear interpolation (FORMULATION section 2).
//!
//! A [`RectilinearGrid`] is a list of [`Axis`]: continuous axes with strictly increasing cut
//! points, and discrete axes with `count` integer values `0..count`.
//!
//! # Linear index order
//! The **first axis varies fastest** (the HorizontalCAS / GridInterpolations.jl layout: `r`
//! fastest, then `theta`, `psi`, `v_own`, `v_int`, previous advisory). With per-axis indices
//! `i_0, i_1, ...` and axis lengths `n_0, n_1, ...` the linear index is
//! `i_0 + n_0 * (i_1 + n_1 * (i_2 + ...))`, i.e. `sum_d i_d * stride_d` with `stride_0 = 1` and
//! `stride_{d+1} = stride_d * n_d`.
//!
//! # Interpolation semantics (GridInterpolations.jl `interpolants`)
//! Per continuous axis with coordinate `x`:
//! - `x <= first cut` or `x >= last cut`: clamped, one corner (the edge) with factor 1;
//! - `x` exactly on a cut point: one corner with factor 1;
//! - otherwise the enclosing cut points `lo < x < hi` give two corners, the low one with factor
//!   `low = 1 - (x - lo) / (hi - lo)` and the high one with factor `1 - low`.
//!
//! Discrete axes are exact: the coordinate is rounded to the nearest integer index and clamped to
//! `0..count`, one corner. A corner's weight is the product of its axes' factors, multiplied in
//! axis order; corners are enumerated as GridInterpolations.jl does (each two-corner axis doubles
//! the list: the existing corners take the low side, the appended copies the high side), so the
//! weights are bitwise those of the Julia reference solvers.
//!
//! A NaN coordinate is not silently clamped: it yields NaN weights, so the interpolated value is
//! NaN and the bug is visible.
//!
//! No lookup allocates: [`Interpolants`] is a fixed-capacity value the caller reuses, and
//! [`RectilinearGrid::interpolate`] and [`RectilinearGrid::interpolate_columns`] (several values
//! per grid point, such as a Q table's actions) work on the stack.

use crate::error::MdpError;
use crate::model::MAX_AXES;

/// Maximum number of interpolation corners: `2^MAX_AXES` (every axis continuous and strictly
/// inside a cell).
pub const MAX_CORNERS: usize = 1 << MAX_AXES;

/// The values of one axis.
#[derive(Debug, Clone, PartialEq)]
enum AxisValues {
    Continuous {
        cuts: Vec<f64>,
        /// `1 / step` when the cut points are (close to) evenly spaced: the cell is then found by
        /// arithmetic and corrected against the real cut points, so the result is always exact.
        inv_step: Option<f64>,
    },
    Discrete {
        count: usize,
    },
}

/// One grid axis: a named continuous axis (cut points) or a discrete axis (`count` values).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    name: String,
    values: AxisValues,
}

impl Axis {
    /// A continuous axis over `cuts`, which must be non-empty, finite and strictly increasing.
    /// A single cut point is allowed (a constant state variable: every coordinate clamps to it).
    pub fn continuous(
        name: impl Into<String>,
        cuts: impl Into<Vec<f64>>,
    ) -> Result<Self, MdpError> {
        let name = name.into();
        let cuts = cuts.into();
        if cuts.is_empty() {
            return Err(MdpError::EmptyAxis { axis: name });
        }
        for (index, &value) in cuts.iter().enumerate() {
            if !value.is_finite() {
                return Err(MdpError::NonFiniteCut {
                    axis: name,
                    index,
                    value,
                });
            }
            if index > 0 && value <= cuts[index - 1] {
                return Err(MdpError::NotIncreasing {
                    axis: name,
                    index,
                    value,
                    previous: cuts[index - 1],
                });
            }
        }
        let inv_step = uniform_inv_step(&cuts);
        Ok(Self {
            name,
            values: AxisValues::Continuous { cuts, inv_step },
        })
    }

    /// A continuous axis of `count` evenly spaced cut points from `lo` to `hi` (both included):
    /// cut `i` is `lo + i * (hi - lo) / (count - 1)` and the last is exactly `hi`. (Julia's
    /// `range(lo, hi, length = n)` can differ in the last bit; reproduce it explicitly with
    /// [`Axis::continuous`] where that matters.)
    pub fn linspace(
        name: impl Into<String>,
        lo: f64,
        hi: f64,
        count: usize,
    ) -> Result<Self, MdpError> {
        let cuts: Vec<f64> = match count {
            0 => Vec::new(),
            1 => vec![lo],
            _ => (0..count)
                .map(|i| {
                    if i + 1 == count {
                        hi
                    } else {
                        lo + i as f64 * (hi - lo) / (count - 1) as f64
                    }
                })
                .collect(),
        };
        Self::continuous(name, cuts)
    }

    /// A discrete axis with `count >= 1` values `0, 1, ..., count - 1` (for example the previous
    /// advisory). Interpolation on it is exact.
    pub fn discrete(name: impl Into<String>, count: usize) -> Result<Self, MdpError> {
        let name = name.into();
        if count == 0 {
            return Err(MdpError::EmptyAxis { axis: name });
        }
        Ok(Self {
            name,
            values: AxisValues::Discrete { count },
        })
    }

    /// The axis name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of points on the axis (cut points or discrete values).
    pub fn len(&self) -> usize {
        match &self.values {
            AxisValues::Continuous { cuts, .. } => cuts.len(),
            AxisValues::Discrete { count } => *count,
        }
    }

    /// Always `false`: axes are never empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `true` for a discrete axis.
    pub fn is_discrete(&self) -> bool {
        matches!(self.values, AxisValues::Discrete { .. })
    }

    /// The cut points of a continuous axis (`None` for a discrete axis).
    pub fn cuts(&self) -> Option<&[f64]> {
        match &self.values {
            AxisValues::Continuous { cuts, .. } => Some(cuts),
            AxisValues::Discrete { .. } => None,
        }
    }

    /// Coordinate of point `index` on this axis (a cut point, or `index` itself for a discrete
    /// axis).
    ///
    /// # Panics
    /// When `index >= self.len()`.
    pub fn value(&self, index: usize) -> f64 {
        match &self.values {
            AxisValues::Continuous { cuts, .. } => cuts[index],
            AxisValues::Discrete { count } => {
                assert!(
                    index < *count,
                    "axis `{}`: index {index} >= {count}",
                    self.name
                );
                index as f64
            }
        }
    }

    /// The enclosing cell of coordinate `x` (see the module docs for the rules).
    #[inline(always)]
    pub(crate) fn bracket(&self, x: f64) -> Bracket {
        match &self.values {
            AxisValues::Continuous { cuts, inv_step } => {
                let n = cuts.len();
                let first = cuts[0];
                let last = cuts[n - 1];
                if x <= first {
                    return Bracket::Single(0);
                }
                if x >= last {
                    return Bracket::Single(n - 1);
                }
                if x.is_nan() {
                    return Bracket::Nan;
                }
                // Now first < x < last, so n >= 2 and the smallest `hi` with cuts[hi] >= x is in 1..n.
                let hi = match inv_step {
                    Some(inv) => {
                        let guess = (((x - first) * inv) as usize + 1).clamp(1, n - 1);
                        let mut hi = guess;
                        while cuts[hi] < x {
                            hi += 1;
                        }
                        while cuts[hi - 1] >= x {
                            hi -= 1;
                        }
                        hi
                    }
                    None => cuts.partition_point(|&c| c < x),
                };
                let hi_cut = cuts[hi];
                if hi_cut == x {
                    return Bracket::Single(hi);
                }
                let lo_cut = cuts[hi - 1];
                Bracket::Pair {
                    lo: hi - 1,
                    low: 1.0 - (x - lo_cut) / (hi_cut - lo_cut),
                }
            }
            AxisValues::Discrete { count } => {
                if x.is_nan() {
                    return Bracket::Nan;
                }
                // Saturating float-to-int cast: negative values give 0.
                let index = (x.round() as usize).min(count - 1);
                Bracket::Single(index)
            }
        }
    }
}

/// `1 / step` if the cut points are evenly spaced to within a tenth of a step.
fn uniform_inv_step(cuts: &[f64]) -> Option<f64> {
    let n = cuts.len();
    if n < 3 {
        return None;
    }
    let step = (cuts[n - 1] - cuts[0]) / (n - 1) as f64;
    let uniform = cuts
        .iter()
        .enumerate()
        .all(|(i, &c)| (c - (cuts[0] + i as f64 * step)).abs() <= 0.1 * step);
    uniform.then(|| 1.0 / step)
}

/// The cell of one coordinate on one axis.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Bracket {
    /// One corner with factor 1.
    Single(usize),
    /// Two corners: `lo` with factor `low`, `lo + 1` with factor `1 - low`.
    Pair { lo: usize, low: f64 },
    /// A NaN coordinate: index 0 with factor NaN, so every weight becomes NaN.
    Nan,
}

/// The corners and weights of one multilinear interpolation: at most [`MAX_CORNERS`] entries,
/// stored inline (no heap). Create one with [`Interpolants::new`] and reuse it for many lookups.
#[derive(Debug, Clone)]
pub struct Interpolants {
    len: usize,
    indices: [usize; MAX_CORNERS],
    weights: [f64; MAX_CORNERS],
}

impl Default for Interpolants {
    fn default() -> Self {
        Self::new()
    }
}

impl Interpolants {
    /// An empty set of interpolants.
    pub fn new() -> Self {
        Self {
            len: 0,
            indices: [0; MAX_CORNERS],
            weights: [0.0; MAX_CORNERS],
        }
    }

    /// Number of corners.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before the first fill.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Linear grid indices of the corners (GridInterpolations.jl order).
    pub fn indices(&self) -> &[usize] {
        &self.indices[..self.len]
    }

    /// Weights of the corners (non-negative, summing to 1 up to rounding).
    pub fn weights(&self) -> &[f64] {
        &self.weights[..self.len]
    }

    /// `(linear index, weight)` pairs.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.indices()
            .iter()
            .copied()
            .zip(self.weights().iter().copied())
    }
}

/// A rectilinear grid: the cartesian product of its axes. See the module docs for the index order
/// and the interpolation rules.
#[derive(Debug, Clone, PartialEq)]
pub struct RectilinearGrid {
    axes: Vec<Axis>,
    strides: [usize; MAX_AXES],
    len: usize,
    continuous: usize,
    /// Continuous axes with at least two cut points (the ones that can give two corners).
    pair_axes: Vec<usize>,
    /// Fast path: `corner_offsets[j] = sum_b bit_b(j) * strides[pair_axes[b]]`, the offset of
    /// corner `j` from the cell's low corner when every pair axis is strictly inside a cell.
    corner_offsets: Vec<usize>,
    /// `corner_offsets[2 k]` (the low corners of the first pair axis's pairs).
    pair_offsets: Vec<usize>,
    /// Stride of the first pair axis (0 if there is none).
    first_pair_stride: usize,
}

impl RectilinearGrid {
    /// A grid over `axes` (between 1 and [`MAX_AXES`] of them; the number of points must fit in
    /// `usize`).
    pub fn new(axes: Vec<Axis>) -> Result<Self, MdpError> {
        if axes.is_empty() || axes.len() > MAX_AXES {
            return Err(MdpError::AxisCount {
                got: axes.len(),
                max: MAX_AXES,
            });
        }
        let mut strides = [0usize; MAX_AXES];
        let mut len = 1usize;
        for (d, axis) in axes.iter().enumerate() {
            strides[d] = len;
            len = len
                .checked_mul(axis.len())
                .ok_or_else(|| MdpError::GridTooLarge {
                    axes: axes
                        .iter()
                        .map(|a| format!("{}={}", a.name(), a.len()))
                        .collect::<Vec<_>>()
                        .join(" x "),
                    limit: usize::MAX as u64,
                })?;
        }
        let continuous = axes.iter().filter(|a| !a.is_discrete()).count();
        let pair_axes: Vec<usize> = (0..axes.len())
            .filter(|&d| !axes[d].is_discrete() && axes[d].len() >= 2)
            .collect();
        let corner_offsets: Vec<usize> = (0..1usize << pair_axes.len())
            .map(|j| {
                pair_axes
                    .iter()
                    .enumerate()
                    .filter(|&(b, _)| j >> b & 1 == 1)
                    .map(|(_, &d)| strides[d])
                    .sum()
            })
            .collect();
        let pair_offsets = corner_offsets.iter().step_by(2).copied().collect();
        let first_pair_stride = pair_axes.first().map_or(0, |&d| strides[d]);
        Ok(Self {
            axes,
            strides,
            len,
            continuous,
            pair_axes,
            pair_offsets,
            first_pair_stride,
            corner_offsets,
        })
    }

    /// The axes, first (fastest-varying) first.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// Axis `d`.
    ///
    /// # Panics
    /// When `d >= self.dims()`.
    pub fn axis(&self, d: usize) -> &Axis {
        &self.axes[d]
    }

    /// Number of axes.
    pub fn dims(&self) -> usize {
        self.axes.len()
    }

    /// Number of grid points (the product of the axis lengths).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: grids have at least one point.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Linear-index stride of each axis (`strides()[0] == 1`).
    pub fn strides(&self) -> &[usize] {
        &self.strides[..self.axes.len()]
    }

    /// Number of continuous axes.
    pub fn continuous_dims(&self) -> usize {
        self.continuous
    }

    /// Write the coordinates of grid point `index` into `out[..dims]`.
    ///
    /// # Panics
    /// When `index >= self.len()` or `out.len() < self.dims()`.
    pub fn point(&self, index: usize, out: &mut [f64]) {
        assert!(
            index < self.len,
            "grid point {index} out of range (grid has {} points)",
            self.len
        );
        assert!(
            out.len() >= self.axes.len(),
            "point: output has {} slots, grid has {} axes",
            out.len(),
            self.dims()
        );
        let mut rest = index;
        for (axis, slot) in self.axes.iter().zip(out.iter_mut()) {
            let n = axis.len();
            *slot = axis.value(rest % n);
            rest /= n;
        }
    }

    /// Write the per-axis indices of grid point `index` into `out[..dims]`.
    ///
    /// # Panics
    /// When `index >= self.len()` or `out.len() < self.dims()`.
    pub fn multi_index(&self, index: usize, out: &mut [usize]) {
        assert!(
            index < self.len,
            "grid point {index} out of range (grid has {} points)",
            self.len
        );
        assert!(
            out.len() >= self.axes.len(),
            "multi_index: output has {} slots, grid has {} axes",
            out.len(),
            self.dims()
        );
        let mut rest = index;
        for (axis, slot) in self.axes.iter().zip(out.iter_mut()) {
            let n = axis.len();
            *slot = rest % n;
            rest /= n;
        }
    }

    /// The linear index of the point with per-axis indices `indices` (one per axis).
    pub fn index_of(&self, indices: &[usize]) -> Result<usize, MdpError> {
        if indices.len() != self.axes.len() {
            return Err(MdpError::DimensionMismatch {
                what: "grid multi-index",
                expected: self.axes.len(),
                got: indices.len(),
            });
        }
        let mut index = 0;
        for (d, (axis, &i)) in self.axes.iter().zip(indices).enumerate() {
            if i >= axis.len() {
                return Err(MdpError::IndexOutOfRange {
                    axis: axis.name.clone(),
                    index: i,
                    len: axis.len(),
                });
            }
            index += i * self.strides[d];
        }
        Ok(index)
    }

    /// The linear index of the low corner of the cell of `x` (`x[..dims]` is used): per axis
    /// the last point at or below the coordinate, clamped to the axis (0 for NaN); the grid
    /// point a lookup at `x` reads first. Lookups run in the order of this index read a large
    /// table nearly sequentially (neighbours share its pages and cache lines).
    ///
    /// # Panics
    /// When `x.len() < self.dims()`.
    #[inline]
    pub fn cell_index(&self, x: &[f64]) -> usize {
        assert!(
            x.len() >= self.axes.len(),
            "cell_index: {} coordinates for a {}-axis grid",
            x.len(),
            self.dims()
        );
        let mut index = 0;
        for (d, (axis, &coord)) in self.axes.iter().zip(x).enumerate() {
            let i = match axis.bracket(coord) {
                Bracket::Single(i) | Bracket::Pair { lo: i, .. } => i,
                Bracket::Nan => 0,
            };
            index += i * self.strides[d];
        }
        index
    }

    /// Fill `out` with the corners and weights of coordinate `x` (`x[..dims]` is used), exactly as
    /// GridInterpolations.jl's `interpolants` (see the module docs).
    ///
    /// # Panics
    /// When `x.len() < self.dims()`.
    #[inline]
    pub fn interpolants(&self, x: &[f64], out: &mut Interpolants) {
        assert!(
            x.len() >= self.axes.len(),
            "interpolants: {} coordinates for a {}-axis grid",
            x.len(),
            self.dims()
        );
        out.indices[0] = 0;
        out.weights[0] = 1.0;
        let mut l = 1;
        for (d, (axis, &coord)) in self.axes.iter().zip(x).enumerate() {
            let stride = self.strides[d];
            match axis.bracket(coord) {
                Bracket::Single(i) => {
                    let offset = i * stride;
                    for index in &mut out.indices[..l] {
                        *index += offset;
                    }
                }
                Bracket::Nan => out.weights[..l].fill(f64::NAN),
                Bracket::Pair { lo, low } => {
                    let lo_offset = lo * stride;
                    let hi_offset = lo_offset + stride;
                    let high = 1.0 - low;
                    let (lows, highs) = out.indices.split_at_mut(l);
                    let (wlows, whighs) = out.weights.split_at_mut(l);
                    for i in 0..l {
                        highs[i] = lows[i] + hi_offset;
                        lows[i] += lo_offset;
                        whighs[i] = wlows[i] * high;
                        wlows[i] *= low;
                    }
                    l *= 2;
                }
            }
        }
        out.len = l;
    }

    /// The multilinear interpolation of `values` (one per grid point, in linear index order) at
    /// `x` (`x[..dims]` is used): `sum_k w_k * values[i_k]` over
    /// [`RectilinearGrid::interpolants`], computed in f64 (inside a cell by contracting one axis
    /// at a time, so it equals the corner sum up to rounding, not bitwise).
    ///
    /// # Panics
    /// When `values.len() != self.len()` or `x.len() < self.dims()`.
    #[inline]
    pub fn interpolate<V: Copy + Into<f64>>(&self, values: &[V], x: &[f64]) -> f64 {
        assert_eq!(
            values.len(),
            self.len,
            "interpolate: {} values for a grid of {} points",
            values.len(),
            self.len
        );
        assert!(
            x.len() >= self.axes.len(),
            "interpolate: {} coordinates for a {}-axis grid",
            x.len(),
            self.dims()
        );
        // Fast path (every pair axis strictly inside a cell, the common case): gather the 2^k
        // corners at precomputed offsets and contract axis by axis, monomorphized per k.
        let fast = match self.pair_axes.len() {
            0 => self.interpolate_cell::<0, 1, V>(values, x),
            1 => self.interpolate_cell::<1, 1, V>(values, x),
            2 => self.interpolate_cell::<2, 2, V>(values, x),
            3 => self.interpolate_cell::<3, 4, V>(values, x),
            4 => self.interpolate_cell::<4, 8, V>(values, x),
            5 => self.interpolate_cell::<5, 16, V>(values, x),
            6 => self.interpolate_cell::<6, 32, V>(values, x),
            7 => self.interpolate_cell::<7, 64, V>(values, x),
            _ => self.interpolate_cell::<8, 128, V>(values, x),
        };
        if let Some(v) = fast {
            return v;
        }
        // General path (some coordinate on a cut point or clamped, or NaN).
        match self.pair_axes.len() {
            0..=3 => self.interpolate_with::<8, V>(values, x),
            4..=6 => self.interpolate_with::<64, V>(values, x),
            _ => self.interpolate_with::<MAX_CORNERS, V>(values, x),
        }
    }

    /// The fast path: `None` unless every pair axis is strictly inside a cell (K pair axes,
    /// N = 2^K corners).
    #[inline(always)]
    fn interpolate_cell<const K: usize, const N: usize, V: Copy + Into<f64>>(
        &self,
        values: &[V],
        x: &[f64],
    ) -> Option<f64> {
        match self.cell::<K>(x) {
            Cell::Inside { base, lows } => Some(self.contract::<K, N, V>(values, base, &lows)),
            Cell::Edge => None,
            Cell::Nan => Some(f64::NAN),
        }
    }

    /// The cell of `x` when every pair axis is strictly inside a cell: the linear index of its
    /// low corner and each pair axis's low-corner factor.
    #[inline(always)]
    fn cell<const K: usize>(&self, x: &[f64]) -> Cell<K> {
        let mut base = 0usize;
        let mut lows = [0.0f64; K];
        let mut b = 0;
        for (d, (axis, &coord)) in self.axes.iter().zip(x).enumerate() {
            match axis.bracket(coord) {
                Bracket::Pair { lo, low } => {
                    base += lo * self.strides[d];
                    lows[b] = low;
                    b += 1;
                }
                // A pair axis on a cut point or clamped: general path. (Discrete and
                // single-cut axes always land here and only shift the base.)
                Bracket::Single(i) => {
                    if !axis.is_discrete() && axis.len() >= 2 {
                        return Cell::Edge;
                    }
                    base += i * self.strides[d];
                }
                Bracket::Nan => return Cell::Nan,
            }
        }
        Cell::Inside { base, lows }
    }

    /// The interpolated value in the cell whose low corner is `base` (K pair axes,
    /// `H = 2^(K-1)` pairs of corners along the first pair axis).
    #[inline(always)]
    fn contract<const K: usize, const H: usize, V: Copy + Into<f64>>(
        &self,
        values: &[V],
        base: usize,
        lows: &[f64; K],
    ) -> f64 {
        if K == 0 {
            return values[base].into();
        }
        contract_pairs::<K, H, V>(&self.load_pairs::<H, V>(values, base), lows)
    }

    /// The corner values of the cell whose low corner is `base`, as pairs along the first pair
    /// axis. Loaded in a tight loop so that all the cache misses of a large table are in
    /// flight together; converted and contracted afterwards.
    #[inline(always)]
    fn load_pairs<const H: usize, V: Copy>(&self, values: &[V], base: usize) -> [[V; 2]; H] {
        let offsets: &[usize; H] = self
            .pair_offsets
            .as_slice()
            .try_into()
            .expect("H = 2^(K-1)");
        let s0 = self.first_pair_stride;
        let window = &values[base..=base + offsets[H - 1] + s0];
        let mut raw = [[window[0]; 2]; H];
        if s0 == 1 {
            for k in 0..H {
                let pair = &window[offsets[k]..offsets[k] + 2];
                raw[k] = [pair[0], pair[1]];
            }
        } else {
            for k in 0..H {
                raw[k] = [window[offsets[k]], window[offsets[k] + s0]];
            }
        }
        raw
    }

    /// The corners of `x` (at most N) and their weights, in the order [`Self::interpolants`]
    /// gives them: each axis with a pair doubles the list, the low corners first.
    #[inline(always)]
    fn corners_on_stack<const N: usize>(&self, x: &[f64]) -> ([usize; N], [f64; N], usize) {
        let mut indices = [0usize; N];
        let mut weights = [0.0f64; N];
        weights[0] = 1.0;
        let mut l = 1;
        for (d, (axis, &coord)) in self.axes.iter().zip(x).enumerate() {
            let stride = self.strides[d];
            match axis.bracket(coord) {
                Bracket::Single(i) => {
                    let offset = i * stride;
                    for index in &mut indices[..l] {
                        *index += offset;
                    }
                }
                Bracket::Nan => weights[..l].fill(f64::NAN),
                Bracket::Pair { lo, low } => {
                    let lo_offset = lo * stride;
                    let hi_offset = lo_offset + stride;
                    let high = 1.0 - low;
                    let (lows, highs) = indices.split_at_mut(l);
                    let (wlows, whighs) = weights.split_at_mut(l);
                    for i in 0..l {
                        highs[i] = lows[i] + hi_offset;
                        lows[i] += lo_offset;
                        whighs[i] = wlows[i] * high;
                        wlows[i] *= low;
                    }
                    l *= 2;
                }
            }
        }
        (indices, weights, l)
    }

    #[inline(always)]
    fn interpolate_with<const N: usize, V: Copy + Into<f64>>(
        &self,
        values: &[V],
        x: &[f64],
    ) -> f64 {
        let (indices, weights, l) = self.corners_on_stack::<N>(x);
        let mut sum = 0.0;
        for k in 0..l {
            sum += weights[k] * values[indices[k]].into();
        }
        sum
    }

    /// The multilinear interpolation of `width` interleaved columns of values: `values` holds
    /// `width` values per grid point (point `i`'s at `values[i * width..(i + 1) * width]`, as a
    /// Q table holds one per action) and `out[c]` receives `sum_k w_k * values[i_k * width + c]`
    /// over the corners of [`RectilinearGrid::interpolants`], summed in corner order from 0.0:
    /// bitwise the sum a caller of `interpolants` computes, without filling an [`Interpolants`]
    /// (whose 256-corner capacity must be zeroed when made), and with the corner values of the
    /// common case loaded together before they are summed (so that the cache misses of a large
    /// table are in flight together).
    ///
    /// # Panics
    /// When `values.len() != self.len() * width`, `out.len() != width` or
    /// `x.len() < self.dims()`.
    #[inline]
    pub fn interpolate_columns<V: Copy + Default + Into<f64>>(
        &self,
        values: &[V],
        width: usize,
        x: &[f64],
        out: &mut [f64],
    ) {
        assert_eq!(
            values.len(),
            self.len * width,
            "interpolate_columns: {} values for a grid of {} points of {width}",
            values.len(),
            self.len
        );
        assert_eq!(
            out.len(),
            width,
            "interpolate_columns: one output per column"
        );
        assert!(
            x.len() >= self.axes.len(),
            "interpolate_columns: {} coordinates for a {}-axis grid",
            x.len(),
            self.dims()
        );
        // Fast path (every pair axis strictly inside a cell, at most COLUMNS_MAX columns),
        // monomorphized per pair-axis count; otherwise the corners one at a time.
        let done = match self.pair_axes.len() {
            1 => self.columns_in_cell::<1, 2, V>(values, x, out),
            2 => self.columns_in_cell::<2, 4, V>(values, x, out),
            3 => self.columns_in_cell::<3, 8, V>(values, x, out),
            4 => self.columns_in_cell::<4, 16, V>(values, x, out),
            5 => self.columns_in_cell::<5, 32, V>(values, x, out),
            6 => self.columns_in_cell::<6, 64, V>(values, x, out),
            7 => self.columns_in_cell::<7, 128, V>(values, x, out),
            8 => self.columns_in_cell::<8, 256, V>(values, x, out),
            _ => false,
        };
        if done {
            return;
        }
        match self.pair_axes.len() {
            0..=3 => self.columns_with::<8, V>(values, x, out),
            4..=6 => self.columns_with::<64, V>(values, x, out),
            _ => self.columns_with::<MAX_CORNERS, V>(values, x, out),
        }
    }

    /// The fast path of [`RectilinearGrid::interpolate_columns`]: `false` (nothing written)
    /// unless every pair axis is strictly inside a cell and there are at most
    /// [`COLUMNS_MAX`] columns (K pair axes, N = 2^K corners).
    #[inline(always)]
    fn columns_in_cell<const K: usize, const N: usize, V: Copy + Default + Into<f64>>(
        &self,
        values: &[V],
        x: &[f64],
        out: &mut [f64],
    ) -> bool {
        let Cell::Inside { base, lows } = self.cell::<K>(x) else {
            return false;
        };
        // The weights exactly as `interpolants` forms them: each pair axis, in axis order, splits
        // every corner so far into its low side (kept in place) and its high side (appended).
        let mut weights = [0.0f64; N];
        weights[0] = 1.0;
        let mut l = 1;
        for &low in &lows {
            let high = 1.0 - low;
            let (wlows, whighs) = weights.split_at_mut(l);
            for i in 0..l {
                whighs[i] = wlows[i] * high;
                wlows[i] *= low;
            }
            l *= 2;
        }
        let offsets: &[usize; N] = self
            .corner_offsets
            .as_slice()
            .try_into()
            .expect("N = 2^K corner offsets");
        match out.len() {
            1 => sum_columns::<N, 1, V>(values, base, offsets, &weights, out),
            2 => sum_columns::<N, 2, V>(values, base, offsets, &weights, out),
            3 => sum_columns::<N, 3, V>(values, base, offsets, &weights, out),
            4 => sum_columns::<N, 4, V>(values, base, offsets, &weights, out),
            5 => sum_columns::<N, 5, V>(values, base, offsets, &weights, out),
            6 => sum_columns::<N, 6, V>(values, base, offsets, &weights, out),
            7 => sum_columns::<N, 7, V>(values, base, offsets, &weights, out),
            8 => sum_columns::<N, 8, V>(values, base, offsets, &weights, out),
            9 => sum_columns::<N, 9, V>(values, base, offsets, &weights, out),
            10 => sum_columns::<N, 10, V>(values, base, offsets, &weights, out),
            _ => return false,
        }
        true
    }

    /// The general path of [`RectilinearGrid::interpolate_columns`]: the corners of
    /// `interpolants` (at most N) on the stack, summed one corner after another.
    #[inline(always)]
    fn columns_with<const N: usize, V: Copy + Into<f64>>(
        &self,
        values: &[V],
        x: &[f64],
        out: &mut [f64],
    ) {
        let (indices, weights, l) = self.corners_on_stack::<N>(x);
        let width = out.len();
        out.fill(0.0);
        for (&corner, &w) in indices[..l].iter().zip(&weights[..l]) {
            let row = &values[corner * width..(corner + 1) * width];
            for (o, &v) in out.iter_mut().zip(row) {
                *o += w * v.into();
            }
        }
    }

    /// Interpolate `values` at many points: `points` holds `out.len()` points of `dims`
    /// coordinates each, back to back; `out[i]` receives the value at point `i`.
    ///
    /// # Panics
    /// When `points.len() != out.len() * self.dims()` or `values.len() != self.len()`.
    pub fn interpolate_batch<V: Copy + Into<f64>>(
        &self,
        values: &[V],
        points: &[f64],
        out: &mut [f64],
    ) {
        let dims = self.dims();
        assert_eq!(
            points.len(),
            out.len() * dims,
            "interpolate_batch: {} coordinates for {} points of {dims} axes",
            points.len(),
            out.len()
        );
        assert_eq!(
            values.len(),
            self.len,
            "interpolate_batch: {} values for a grid of {} points",
            values.len(),
            self.len
        );
        // One lookup after another. Grouping 2, 4 or 8 lookups (all cells, then all loads, then
        // all contractions) was measured and did not help: a random lookup on a table beyond
        // cache already keeps as many misses in flight as the core sustains (its 32 cache lines
        // cost what 32 independent random-line loads cost, the `casx bench` memory floor), and
        // grouping only adds copies. See docs/decisions/mdp.md, "6-D lookup cost".
        for (point, slot) in points.chunks_exact(dims).zip(out.iter_mut()) {
            *slot = self.interpolate(values, point);
        }
    }
}

/// Contract pairs of corner values: the first pair axis inside each pair (two lanes, low and
/// high side, kept apart until the end), then the other pair axes one at a time (log depth,
/// independent multiply-adds).
#[inline(always)]
fn contract_pairs<const K: usize, const H: usize, V: Copy + Into<f64>>(
    raw: &[[V; 2]; H],
    lows: &[f64; K],
) -> f64 {
    let (l0, h0) = (lows[0], 1.0 - lows[0]);
    let mut p = [[0.0f64; 2]; H];
    for k in 0..H {
        p[k] = [raw[k][0].into() * l0, raw[k][1].into() * h0];
    }
    let mut half = H;
    for &low in lows.iter().skip(1) {
        half /= 2;
        let high = 1.0 - low;
        for i in 0..half {
            let (a, b) = (p[2 * i], p[2 * i + 1]);
            p[i] = [a[0] * low + b[0] * high, a[1] * low + b[1] * high];
        }
    }
    p[0][0] + p[0][1]
}

/// The most columns [`RectilinearGrid::interpolate_columns`] sums on its fast path (the actions
/// of every logic's table; wider values take the general path).
pub const COLUMNS_MAX: usize = 10;

/// The corner sums of `W` columns in the cell whose low corner is `base`: the corner rows
/// loaded first, in a tight loop (all their cache misses in flight together), then summed in
/// corner order from 0.0 with one accumulator per column (the columns are independent sums,
/// so they can share vector registers without changing any sum).
#[inline(always)]
fn sum_columns<const N: usize, const W: usize, V: Copy + Into<f64>>(
    values: &[V],
    base: usize,
    offsets: &[usize; N],
    weights: &[f64; N],
    out: &mut [f64],
) {
    // Built in place (no zeroing of the N * W values first).
    let rows: [[V; W]; N] = std::array::from_fn(|j| {
        let at = (base + offsets[j]) * W;
        values[at..at + W].try_into().expect("W values")
    });
    let mut sums = [0.0f64; W];
    for (row, &w) in rows.iter().zip(weights) {
        for (sum, &v) in sums.iter_mut().zip(row) {
            *sum += w * v.into();
        }
    }
    out.copy_from_slice(&sums);
}

/// Where a point lies for the fast path.
enum Cell<const K: usize> {
    /// Strictly inside a cell on every pair axis.
    Inside { base: usize, lows: [f64; K] },
    /// On a cut point or clamped on some pair axis: use the general path.
    Edge,
    /// Some coordinate is NaN.
    Nan,
}

/// Walks consecutive grid points in linear index order, keeping their coordinates up to date by
/// incrementing the multi-index (no division per point, unlike [`RectilinearGrid::point`]).
pub(crate) struct GridWalker<'g> {
    grid: &'g RectilinearGrid,
    index: [usize; MAX_AXES],
    coords: [f64; MAX_AXES],
}

impl<'g> GridWalker<'g> {
    /// Start at linear index `start`.
    pub(crate) fn new(grid: &'g RectilinearGrid, start: usize) -> Self {
        let mut index = [0usize; MAX_AXES];
        let mut coords = [0.0f64; MAX_AXES];
        grid.multi_index(start, &mut index);
        grid.point(start, &mut coords);
        Self {
            grid,
            index,
            coords,
        }
    }

    /// Coordinates of the current point (one per axis).
    #[inline]
    pub(crate) fn coords(&self) -> &[f64] {
        &self.coords[..self.grid.dims()]
    }

    /// Move to the next linear index (wrapping to the first point after the last).
    #[inline]
    pub(crate) fn advance(&mut self) {
        for (d, axis) in self.grid.axes.iter().enumerate() {
            self.index[d] += 1;
            if self.index[d] < axis.len() {
                self.coords[d] = axis.value(self.index[d]);
                return;
            }
            self.index[d] = 0;
            self.coords[d] = axis.value(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walker_matches_point() {
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("a", vec![0.0, 1.5, 4.0]).unwrap(),
            Axis::discrete("b", 2).unwrap(),
            Axis::continuous("c", vec![7.0]).unwrap(),
            Axis::linspace("d", -1.0, 1.0, 4).unwrap(),
        ])
        .unwrap();
        for start in [0, 5, 23] {
            let mut walker = GridWalker::new(&grid, start);
            let mut expected = [0.0; MAX_AXES];
            for i in start..grid.len() + 3 {
                grid.point(i % grid.len(), &mut expected);
                assert_eq!(walker.coords(), &expected[..4], "index {i}");
                walker.advance();
            }
        }
    }
}
