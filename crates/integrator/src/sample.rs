//! One instant of a run as a recorder receives it, and the signals of every time-series output
//! (CSV, MCAP, Python arrays), each with its unit.

use hvrs_model::plant::{Mode, State};

/// One instant of a run, handed to a recorder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// State (z_s, z_h, z_u, ż_s, ż_h, ż_u, z_r), m and m/s.
    pub x: State,
    /// Road velocity ż_r over the step, m/s.
    pub road_velocity: f64,
    /// Sprung-mass acceleration, m/s².
    pub body_acc: f64,
    /// Its ISO 2631-1 W_k-weighted value a_w, m/s² (NaN with the comfort metrics off).
    pub body_acc_wk: f64,
    /// Dynamic tyre load F_d, N.
    pub tyre_load: f64,
    /// Inertial force F_r, N.
    pub inertial_force: f64,
    /// Damper velocity, m/s.
    pub damper_velocity: f64,
    /// Damping coefficient in force, N·s/m.
    pub c_s: f64,
    /// PWM duty in force.
    pub duty: f64,
    /// Electrical power c_s v_d², W.
    pub power: f64,
    /// Recoverable share of it, W.
    pub recoverable_power: f64,
    /// Mode.
    pub mode: Mode,
}

/// One signal of a time series: name, SI unit, meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeriesDef {
    /// Column name.
    pub name: &'static str,
    /// SI unit ("–" for a ratio).
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

const fn sig(name: &'static str, unit: &'static str, doc: &'static str) -> SeriesDef {
    SeriesDef { name, unit, doc }
}

/// Signals in a time series.
pub const N_SERIES: usize = 21;

/// The signals of [`Sample::values`], in order: the columns of every time-series output (CSV,
/// MCAP, Python), each with its unit.
pub const SERIES: [SeriesDef; N_SERIES] = [
    sig("t", "s", "time"),
    sig("z_s", "m", "sprung-mass displacement"),
    sig("z_h", "m", "HVRS node displacement"),
    sig("z_u", "m", "unsprung-mass displacement"),
    sig("v_s", "m/s", "sprung-mass velocity"),
    sig("v_h", "m/s", "HVRS node velocity"),
    sig("v_u", "m/s", "unsprung-mass velocity"),
    sig("z_r", "m", "road height"),
    sig("v_r", "m/s", "road velocity over the step"),
    sig("a_s", "m/s²", "sprung-mass acceleration"),
    sig(
        "a_w",
        "m/s²",
        "W_k-weighted sprung-mass acceleration (ISO 2631-1)",
    ),
    sig("f_d", "N", "dynamic tyre load"),
    sig(
        "f_d_rel",
        "–",
        "dynamic tyre load over the static wheel load G_j",
    ),
    sig("s_d", "m", "suspension deflection z_s − z_u"),
    sig("s_h", "m", "HVRS deformation z_h − z_u"),
    sig("f_r", "N", "inertial force of the inerter"),
    sig("v_d", "m/s", "damper velocity"),
    sig("c_s", "N·s/m", "damping coefficient in force"),
    sig("duty", "–", "PWM duty in force"),
    sig("p_elec", "W", "electrical power c_s v_d²"),
    sig("p_recoverable", "W", "power reaching R_d"),
];

/// The names of [`SERIES`], in order.
pub const SERIES_COLUMNS: [&str; N_SERIES] = {
    let mut names = [""; N_SERIES];
    let mut i = 0;
    while i < N_SERIES {
        names[i] = SERIES[i].name;
        i += 1;
    }
    names
};

impl Sample {
    /// The sample as the numbers of [`SERIES_COLUMNS`] (SI); `g_j` is the static wheel load, N.
    pub fn values(&self, g_j: f64) -> [f64; N_SERIES] {
        let x = &self.x;
        [
            self.t,
            x[0],
            x[1],
            x[2],
            x[3],
            x[4],
            x[5],
            x[6],
            self.road_velocity,
            self.body_acc,
            self.body_acc_wk,
            self.tyre_load,
            self.tyre_load / g_j,
            x[0] - x[2],
            x[1] - x[2],
            self.inertial_force,
            self.damper_velocity,
            self.c_s,
            self.duty,
            self.power,
            self.recoverable_power,
        ]
    }
}
