//! Physics checks a reviewer would ask for, one module per topic, in one test binary: stationary
//! RMS against Lyapunov, convergence order, limits that reproduce simpler models, energy
//! balance, impacts, the ISO road spectrum, semi-active control, responses, the damper rig.

mod comfort;
mod common;
mod contacts;
mod dyno;
mod limits;
mod lyapunov;
mod methods;
mod problems;
mod response;
mod roads;
mod semiactive;
mod stops;
mod tyre;
mod warmup;
