//! The running sums of a run and how they become [`Metrics`]: the sums one step adds (written
//! once over a lane type, so batched lanes sum the same bits as single runs), the counts of
//! events and duty changes, and the finish that turns them into RMS values and powers.

// Index loops over lanes are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use crate::comfort::WkTrack;
use crate::kernel::Outputs;
use crate::lanes::{Lane, Lanes};
use crate::metrics::Metrics;

/// Running sums of one configuration's metrics (or N of them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sums<L> {
    /// Σ z̈_s².
    pub acc2: L,
    /// Σ F_d².
    pub load2: L,
    /// Σ s_d².
    pub defl2: L,
    /// Σ F_r².
    pub fr2: L,
    /// max |F_r|.
    pub fr_peak: L,
    /// Σ v_d².
    pub vd2: L,
    /// Σ s².
    pub s2: L,
    /// Σ c_s v_d².
    pub power: L,
    /// Σ a_w² (W_k-weighted z̈_s).
    pub wk2: L,
    /// Σ a_w⁴.
    pub wk4: L,
    /// max |a_w|.
    pub wk_peak: L,
    /// The running mean square of a_w (exponential, τ = 1 s) at the last sample.
    pub wk_run: L,
    /// Its largest value.
    pub wk_run_max: L,
}

impl<const N: usize> Sums<Lanes<N>> {
    /// The sums of lane `l` alone.
    pub fn lane(&self, l: usize) -> Sums<f64> {
        Sums {
            acc2: self.acc2.0[l],
            load2: self.load2.0[l],
            defl2: self.defl2.0[l],
            fr2: self.fr2.0[l],
            fr_peak: self.fr_peak.0[l],
            vd2: self.vd2.0[l],
            s2: self.s2.0[l],
            power: self.power.0[l],
            wk2: self.wk2.0[l],
            wk4: self.wk4.0[l],
            wk_peak: self.wk_peak.0[l],
            wk_run: self.wk_run.0[l],
            wk_run_max: self.wk_run_max.0[l],
        }
    }
}

impl<L: Lane> Sums<L> {
    /// All zero.
    pub fn zero() -> Self {
        let z = L::splat(0.0);
        Sums {
            acc2: z,
            load2: z,
            defl2: z,
            fr2: z,
            fr_peak: z,
            vd2: z,
            s2: z,
            power: z,
            wk2: z,
            wk4: z,
            wk_peak: z,
            wk_run: z,
            wk_run_max: z,
        }
    }
}

/// Adds one sample to the sums; `lower` is the damper's lower end (1 node, 2 wheel).
#[inline(always)]
pub fn accumulate<L: Lane>(
    s: &mut Sums<L>,
    x: &[L; 7],
    y: &Outputs<L>,
    lower: usize,
    c_s: L,
    has_node: bool,
) {
    let vd = x[3 + lower] - x[3];
    let sd = x[0] - x[2];
    s.acc2 = y[0].fma(y[0], s.acc2);
    s.load2 = y[1].fma(y[1], s.load2);
    s.defl2 = sd.fma(sd, s.defl2);
    s.fr2 = y[2].fma(y[2], s.fr2);
    s.fr_peak = y[2].max_abs(s.fr_peak);
    s.vd2 = vd.fma(vd, s.vd2);
    s.power = (c_s * vd).fma(vd, s.power);
    if has_node {
        let sh = x[1] - x[2];
        s.s2 = sh.fma(sh, s.s2);
    }
}

/// Adds one sample of the weighted acceleration a_w (m/s²) to the comfort sums; `alpha` is
/// the running RMS's weight per step ([`crate::comfort::running_weight`]).
#[inline(always)]
pub fn accumulate_wk<L: Lane>(s: &mut Sums<L>, a: L, alpha: L) {
    let sq = a * a;
    s.wk2 = a.fma(a, s.wk2);
    s.wk4 = sq.fma(sq, s.wk4);
    s.wk_peak = a.max_abs(s.wk_peak);
    s.wk_run = alpha.fma(s.wk_run - sq, sq);
    s.wk_run_max = s.wk_run.max_abs(s.wk_run_max);
}

/// The comfort metrics from the sums over `n` samples of `dt` s (ISO 2631-1): a_w, VDV =
/// (Σ a_w⁴ dt)^¼, MTVV = √(max running mean square), crest factor = max |a_w| / a_w. Not
/// computed (`on` false): NaN, never a number that looks measured.
pub fn comfort_metrics(s: &Sums<f64>, n: u64, dt: f64, on: bool, m: &mut Metrics) {
    if !on {
        m.rms_body_acc_wk = f64::NAN;
        m.vdv_wk = f64::NAN;
        m.mtvv_wk = f64::NAN;
        m.crest_factor_wk = f64::NAN;
        return;
    }
    let nf = n.max(1) as f64;
    m.rms_body_acc_wk = (s.wk2 / nf).sqrt();
    m.vdv_wk = (s.wk4 * dt).sqrt().sqrt();
    m.mtvv_wk = s.wk_run_max.sqrt();
    m.crest_factor_wk = if m.rms_body_acc_wk > 0.0 {
        s.wk_peak / m.rms_body_acc_wk
    } else {
        0.0
    };
}

/// Running sums behind [`Metrics`].
#[derive(Debug, Clone)]
pub struct Accumulator {
    pub(crate) n: u64,
    pub(crate) sums: Sums<f64>,
    pub(crate) at_stop: u64,
    /// Σ recoverable power when the share varies (semi-active); None: passive share × Σ power.
    pub(crate) recoverable: f64,
    pub(crate) passive_share: Option<f64>,
    /// Passive runs: the constant (duty, c_s).
    pub(crate) passive_setting: (f64, f64),
    pub(crate) duty: f64,
    pub(crate) duty2: f64,
    pub(crate) c_s: f64,
    pub(crate) impacts: u64,
    pub(crate) impulse: f64,
    pub(crate) impact_energy: f64,
    pub(crate) switches: u64,
    /// The W_k filter of a single run, when its comfort metrics are on.
    pub(crate) wk: Option<Box<WkTrack>>,
}

impl Accumulator {
    /// Empty sums; `passive_share` is R_d/(R_d+R_m) of a passive run.
    pub fn new(passive_share: Option<f64>) -> Self {
        Accumulator {
            n: 0,
            sums: Sums::zero(),
            at_stop: 0,
            recoverable: 0.0,
            passive_share,
            passive_setting: (0.0, 0.0),
            duty: 0.0,
            duty2: 0.0,
            c_s: 0.0,
            impacts: 0,
            impulse: 0.0,
            impact_energy: 0.0,
            switches: 0,
            wk: None,
        }
    }

    /// Adds step n's sample once past the warm-up: the state `before` at the step's start, the
    /// outputs `y` = (z̈_s, F_d, F_r) over it, the damping c_s (N·s/m) in force, whether the
    /// HVRS is at its stop, and for semi-active runs the setting (recoverable share, duty).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn add_sample(
        &mut self,
        before: &[f64; 7],
        y: &Outputs<f64>,
        lower: usize,
        has_node: bool,
        c_s: f64,
        at_stop: bool,
        setting: Option<(f64, f64)>,
    ) {
        self.n += 1;
        accumulate(&mut self.sums, before, y, lower, c_s, has_node);
        if let Some(wk) = &self.wk {
            let a = wk.weighted(y[3]);
            accumulate_wk(&mut self.sums, a, wk.alpha);
        }
        self.at_stop += at_stop as u64;
        if let Some((share, duty)) = setting {
            self.add_setting(before[3 + lower] - before[3], c_s, share, duty);
        }
    }

    /// Adds a semi-active sample's setting: the recoverable power share·c_s·v_d² (v_d the damper
    /// velocity, m/s; c_s in N·s/m), the duty and its square, and c_s. Both semi-active loops
    /// call this, so they sum the same bits.
    #[inline(always)]
    pub(crate) fn add_setting(&mut self, v_d: f64, c_s: f64, share: f64, duty: f64) {
        self.recoverable += share * c_s * v_d * v_d;
        self.duty += duty;
        self.duty2 += duty * duty;
        self.c_s += c_s;
    }

    /// Turns sums into metrics; `g_j` is the static wheel load (N), `dt` the step (s).
    pub fn finish(&self, g_j: f64, dt: f64) -> Metrics {
        let on = self.wk.is_some();
        let mut m = match self.passive_share {
            Some(share) => passive_metrics(
                &self.sums,
                self.n,
                share,
                self.passive_setting,
                (g_j, dt, on),
            ),
            None => {
                let n = self.n.max(1) as f64;
                let duty_mean = self.duty / n;
                let setting = (duty_mean, self.c_s / n);
                let mut m = passive_metrics(&self.sums, self.n, 1.0, setting, (g_j, dt, on));
                m.mean_recoverable_power = self.recoverable / n;
                m.mean_winding_loss = (self.sums.power - self.recoverable) / n;
                m.recoverable_energy = self.recoverable * dt;
                m.duty_std = (self.duty2 / n - duty_mean * duty_mean).max(0.0).sqrt();
                m.duty_switches = self.switches;
                m
            }
        };
        m.stop_time_fraction = self.at_stop as f64 / self.n.max(1) as f64;
        m.impacts = self.impacts;
        m.impact_impulse = self.impulse;
        m.impact_energy = self.impact_energy;
        m
    }
}

/// Metrics of a run with constant damping from its sums over `n` samples: `share` is
/// R_d/(R_d+R_m), `setting` the (duty, c_s) in force, then (static wheel load G_j in N, dt
/// in s, whether the comfort sums were taken). Shared by single and batched runs.
pub fn passive_metrics(
    s: &Sums<f64>,
    n: u64,
    share: f64,
    setting: (f64, f64),
    (g_j, dt, comfort): (f64, f64, bool),
) -> Metrics {
    let nf = n.max(1) as f64;
    let rms = |v: f64| (v / nf).sqrt();
    let recoverable = share * s.power;
    let mut m = Metrics {
        samples: n,
        rms_body_acc: rms(s.acc2),
        rms_rel_dynamic_load: rms(s.load2) / g_j,
        rms_suspension_deflection: rms(s.defl2),
        rms_inertial_force: rms(s.fr2),
        peak_inertial_force: s.fr_peak,
        rms_damper_velocity: rms(s.vd2),
        rms_hvrs_deflection: rms(s.s2),
        stop_time_fraction: 0.0,
        impacts: 0,
        impact_impulse: 0.0,
        impact_energy: 0.0,
        mean_power: s.power / nf,
        mean_recoverable_power: recoverable / nf,
        mean_winding_loss: (s.power - recoverable) / nf,
        recoverable_energy: recoverable * dt,
        duty_mean: setting.0,
        duty_std: 0.0,
        duty_switches: 0,
        c_s_mean: setting.1,
        ..Metrics::default()
    };
    comfort_metrics(s, n, dt, comfort, &mut m);
    m
}
