//! Run metrics (SPEC §5): RMS of body acceleration, relative dynamic load and suspension
//! deflection; inertial force; HVRS stroke use and impacts; electrical power split; duty statistics.

use serde::Serialize;

use crate::kernel::Sums;

/// What a user compares between runs. RMS values are about zero (the static equilibrium).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Metrics {
    /// Samples counted (after warm-up).
    pub samples: u64,
    /// σ of sprung-mass acceleration z̈_s, m/s².
    pub rms_body_acc: f64,
    /// σ of the relative dynamic tyre load F_d/G_j, –.
    pub rms_rel_dynamic_load: f64,
    /// σ of the suspension dynamic deflection s_d = z_s − z_u, m.
    pub rms_suspension_deflection: f64,
    /// σ of the inertial force F_r, N.
    pub rms_inertial_force: f64,
    /// Peak |F_r|, N.
    pub peak_inertial_force: f64,
    /// σ of the damper velocity, m/s.
    pub rms_damper_velocity: f64,
    /// σ of the HVRS deformation s = z_h − z_u, m (0 without HVRS).
    pub rms_hvrs_deflection: f64,
    /// Fraction of samples with the HVRS at (or in) its stop.
    pub stop_time_fraction: f64,
    /// Number of rigid-stop impacts.
    pub impacts: u64,
    /// Sum of impact impulses, N·s.
    pub impact_impulse: f64,
    /// Kinetic energy lost in impacts, J.
    pub impact_energy: f64,
    /// Mean electrical power c_s v_d², W.
    pub mean_power: f64,
    /// Mean power reaching R_d (recoverable), W.
    pub mean_recoverable_power: f64,
    /// Mean power heating the winding R_m, W.
    pub mean_winding_loss: f64,
    /// Recoverable energy over the counted time, J.
    pub recoverable_energy: f64,
    /// Mean PWM duty (semi-active; passive duty otherwise).
    pub duty_mean: f64,
    /// Standard deviation of the duty.
    pub duty_std: f64,
    /// Number of duty changes.
    pub duty_switches: u64,
    /// Mean damping coefficient, N·s/m.
    pub c_s_mean: f64,
}

/// Exact energy balance of a run, J: road work = Δ stored + dissipated + impact loss + residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct EnergyAudit {
    /// Work done by the road on the tyre.
    pub road_work: f64,
    /// Stored energy at the end minus at the start.
    pub stored_change: f64,
    /// Dissipated in c_s, c_h, c_u and the buffer.
    pub dissipated: f64,
    /// Of which in c_s (electrical), exact.
    pub damper: f64,
    /// Lost in plastic impacts.
    pub impact_loss: f64,
    /// road_work − stored_change − dissipated − impact_loss.
    pub residual: f64,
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
        let mut m = match self.passive_share {
            Some(share) => {
                passive_metrics(&self.sums, self.n, share, self.passive_setting, g_j, dt)
            }
            None => {
                let n = self.n.max(1) as f64;
                let duty_mean = self.duty / n;
                let mut m =
                    passive_metrics(&self.sums, self.n, 1.0, (duty_mean, self.c_s / n), g_j, dt);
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
/// R_d/(R_d+R_m), `setting` the (duty, c_s) in force. Shared by single and batched runs.
pub fn passive_metrics(
    s: &Sums<f64>,
    n: u64,
    share: f64,
    setting: (f64, f64),
    g_j: f64,
    dt: f64,
) -> Metrics {
    let nf = n.max(1) as f64;
    let rms = |v: f64| (v / nf).sqrt();
    let recoverable = share * s.power;
    Metrics {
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
    }
}
