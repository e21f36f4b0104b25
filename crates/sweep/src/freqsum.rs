//! Per-configuration frequency summary for sweep rows (SPEC §5): the first and second main
//! frequencies and peak values of |z̈_s/ż_r| and the frequencies where it crosses the
//! reference configuration's curve — for an HVRS with a stroke limit, of the P(H)-weighted
//! response (Eqs. 17–24) with a suspension stroke L_s = 0.1 m (the paper's u_h = 0.1 at 10 mm).

use hvrs_integrator::freq::{crossings, log_grid, peaks, stroke_limited_body_acc};
use hvrs_model::config::Config;

/// One value of the summary: column name, unit, meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SummaryDef {
    /// Column name.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

const fn def(name: &'static str, unit: &'static str, doc: &'static str) -> SummaryDef {
    SummaryDef { name, unit, doc }
}

/// The summary's columns, in order (empty where a configuration has fewer peaks or crossings).
pub const FREQ_SUMMARY: [SummaryDef; 7] = [
    def("f1_body_acc_hz", "Hz", "first main frequency of |z̈_s/ż_r|"),
    def(
        "peak1_body_acc",
        "1/s",
        "|z̈_s/ż_r| at the first main frequency",
    ),
    def("f2_body_acc_hz", "Hz", "second main frequency of |z̈_s/ż_r|"),
    def(
        "peak2_body_acc",
        "1/s",
        "|z̈_s/ż_r| at the second main frequency",
    ),
    def(
        "cross1_body_acc_hz",
        "Hz",
        "first crossing with the reference's |z̈_s/ż_r|",
    ),
    def(
        "cross2_body_acc_hz",
        "Hz",
        "second crossing with the reference's |z̈_s/ż_r|",
    ),
    def(
        "cross3_body_acc_hz",
        "Hz",
        "third crossing with the reference's |z̈_s/ż_r|",
    ),
];

/// Suspension stroke used for P(H), m.
pub const SUSPENSION_STROKE: f64 = 0.1;

/// The frequency grid, Hz: 400 log-spaced points over 0.2–40 Hz.
pub fn grid() -> Vec<f64> {
    log_grid(0.2, 40.0, 400)
}

/// |z̈_s/ż_r| (1/s) of a configuration on [`grid`]; none for a semi-active law, which has no
/// linear system to respond (its passive setting's curve would describe another damper).
pub fn body_acc(cfg: &Config, f: &[f64]) -> Option<Vec<f64>> {
    stroke_limited_body_acc(cfg, f, SUSPENSION_STROKE).ok()
}

/// The summary of one response, with its crossings of the reference's when there is one.
pub fn summary(f: &[f64], mag: &[f64], reference: Option<&[f64]>) -> [f64; 7] {
    let mut out = [f64::NAN; 7];
    for (k, (fk, pk)) in peaks(f, mag).into_iter().take(2).enumerate() {
        out[2 * k] = fk;
        out[2 * k + 1] = pk;
    }
    let crossed = reference.map(|r| crossings(f, mag, r)).unwrap_or_default();
    for (k, c) in crossed.into_iter().take(3).enumerate() {
        out[4 + k] = c;
    }
    out
}
