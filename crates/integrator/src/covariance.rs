//! What the stationary analyses share: the covariance type and the accuracy a reported
//! stationary σ must reach (the vehicle's Lyapunov solution and the weighted one alike).

use hvrs_model::plant::{NX, ZR};
use nalgebra::SMatrix;

/// 7×7 covariance.
pub type Cov = SMatrix<f64, NX, NX>;

/// Largest estimated relative error of a reported stationary σ.
pub const SIGMA_ERROR: f64 = 1e-6;

/// True when Φ's road row reaches into the vehicle's states. The road state is driven by the
/// noise alone, so this never holds for a plant's Φ; the stationary solves, which split on
/// that block-triangular structure, refuse such a Φ instead of solving it wrongly.
pub fn road_feels_vehicle(phi: &Cov) -> bool {
    (0..ZR).any(|j| phi[(ZR, j)] != 0.0)
}
