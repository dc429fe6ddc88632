//! Rectilinear grids (being built).
/// Placeholder.
#[derive(Debug, Clone)]
pub struct RectilinearGrid;
