//! What the stationary analyses share: the covariance type and the accuracy a reported
//! stationary σ must reach (the vehicle's Lyapunov solution and the weighted one alike).

use hvrs_model::plant::NX;
use nalgebra::SMatrix;

/// 7×7 covariance.
pub type Cov = SMatrix<f64, NX, NX>;

/// Largest estimated relative error of a reported stationary σ.
pub const SIGMA_ERROR: f64 = 1e-6;
