//! The running sums of a run and how they become [`Metrics`]: the sums one step adds (written
//! once over a lane type, so batched lanes sum the same bits as single runs), the counts of
//! events and duty changes, and the finish that turns them into RMS values and powers.

// Index loops over lanes are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

pub use crate::window::{window_fits, window_samples, Window};
use hvrs_model::plant::Mode;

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
    /// max a_w² (its square root is max |a_w| to the bit: √(a·a) = |a| in binary floating
    /// point with rounding to nearest, short of underflow).
    pub wk_peak2: L,
    /// Σ a_w² over the last τ = 1 s of samples (the running window).
    pub wk_run: L,
    /// Its largest value.
    pub wk_run_max: L,
    /// max |z̈_s|.
    pub acc_peak: L,
    /// max F_d.
    pub load_max: L,
    /// min F_d.
    pub load_min: L,
    /// max |s_d|.
    pub defl_peak: L,
    /// Samples with the tyre force negative (F_d < −F_st).
    pub tension: L,
    /// The last sample index with |z̈_s| above 5 % of its running peak (−1: none).
    pub settle_last: L,
}

/// What one sample's sums need beside the state and outputs.
#[derive(Debug, Clone, Copy)]
pub struct SampleCtx<L> {
    /// The sample's index among the counted ones.
    pub k: L,
    /// −F_st: below it the tyre force is negative, N.
    pub neg_fst: L,
    /// Track the settling of a transient road.
    pub settle: bool,
}

/// Share of its peak below which |z̈_s| counts as settled.
pub const SETTLED: f64 = 0.05;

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
            wk_peak2: self.wk_peak2.0[l],
            wk_run: self.wk_run.0[l],
            wk_run_max: self.wk_run_max.0[l],
            acc_peak: self.acc_peak.0[l],
            load_max: self.load_max.0[l],
            load_min: self.load_min.0[l],
            defl_peak: self.defl_peak.0[l],
            tension: self.tension.0[l],
            settle_last: self.settle_last.0[l],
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
            wk_peak2: z,
            wk_run: z,
            wk_run_max: z,
            acc_peak: z,
            load_max: L::splat(f64::NEG_INFINITY),
            load_min: L::splat(f64::INFINITY),
            defl_peak: z,
            tension: z,
            settle_last: L::splat(-1.0),
        }
    }
}

/// What a sample takes from the state at its step's start: suspension deflection s_d (m),
/// damper velocity v_d (m/s) and HVRS deflection (m, used when the layout has the node).
#[derive(Debug, Clone, Copy)]
pub struct StartState<L> {
    sd: L,
    vd: L,
    sh: L,
}

impl<L: Lane> StartState<L> {
    /// From the state x at the step's start; `lower` is the damper's lower end (1 node, 2
    /// wheel). Taken before the step, it keeps three values live across it instead of seven.
    #[inline(always)]
    pub fn of(x: &[L; 7], lower: usize) -> Self {
        StartState {
            sd: x[0] - x[2],
            vd: x[3 + lower] - x[3],
            sh: x[1] - x[2],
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
    ctx: &SampleCtx<L>,
) {
    accumulate_start::<L, false>(s, StartState::of(x, lower), y, c_s, has_node, ctx);
}

/// [`accumulate`] from the state at the step's start as [`StartState`] gives it. `HELD`: the
/// caller's loop holds the sums in registers, so its peaks take one instruction each
/// ([`Lane::peak`]); else they are kept in memory and take the form a masked store cannot be
/// made of ([`Lane::peak_kept`]). Both give the same bits.
#[inline(always)]
pub fn accumulate_start<L: Lane, const HELD: bool>(
    s: &mut Sums<L>,
    start: StartState<L>,
    y: &Outputs<L>,
    c_s: L,
    has_node: bool,
    ctx: &SampleCtx<L>,
) {
    let StartState { sd, vd, sh } = start;
    let zero = L::splat(0.0);
    let max_abs = |v: L, m: L| {
        if HELD {
            v.max_abs(m)
        } else {
            v.max_abs_kept(m)
        }
    };
    s.acc_peak = max_abs(y[0], s.acc_peak);
    s.load_max = y[1].max(s.load_max);
    s.load_min = y[1].min(s.load_min);
    s.defl_peak = max_abs(sd, s.defl_peak);
    s.tension = s.tension + ctx.neg_fst.select_gt(y[1], L::splat(1.0), zero);
    if ctx.settle {
        let a = y[0].max_abs(zero);
        // The last sample above the threshold, as a running peak of k (k grows by one per
        // sample, −1 where below): the same value as keeping k where a exceeds it, without a
        // select stored back where it was read (see [`Lane::peak_kept`]).
        let above = a.select_gt(s.acc_peak * L::splat(SETTLED), ctx.k, L::splat(-1.0));
        s.settle_last = if HELD {
            above.peak(s.settle_last)
        } else {
            above.peak_kept(s.settle_last)
        };
    }
    s.acc2 = y[0].fma(y[0], s.acc2);
    s.load2 = y[1].fma(y[1], s.load2);
    s.defl2 = sd.fma(sd, s.defl2);
    s.fr2 = y[2].fma(y[2], s.fr2);
    s.fr_peak = max_abs(y[2], s.fr_peak);
    s.vd2 = vd.fma(vd, s.vd2);
    s.power = (c_s * vd).fma(vd, s.power);
    if has_node {
        s.s2 = sh.fma(sh, s.s2);
    }
}

/// The sums of a semi-active run's damping setting: Σ recoverable power (W), Σ duty, Σ duty²,
/// Σ c_s (N·s/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettingSums<L> {
    /// Σ share · c_s · v_d², W.
    pub recoverable: L,
    /// Σ duty.
    pub duty: L,
    /// Σ duty².
    pub duty2: L,
    /// Σ c_s, N·s/m.
    pub c_s: L,
}

/// Adds one sample of a semi-active setting: damper velocity v_d (m/s), damping c_s (N·s/m),
/// recoverable share and duty (lane by lane the operations of a single run).
#[inline(always)]
pub fn accumulate_setting<L: Lane>(s: &mut SettingSums<L>, v_d: L, c_s: L, share: L, duty: L) {
    s.recoverable = s.recoverable + share * c_s * v_d * v_d;
    s.duty = s.duty + duty;
    s.duty2 = s.duty2 + duty * duty;
    s.c_s = s.c_s + c_s;
}

/// Adds one sample of the weighted acceleration a_w (m/s²) to the comfort sums, its square
/// entering the running window.
#[inline(always)]
pub fn accumulate_wk<L: Lane>(s: &mut Sums<L>, a: L, window: &mut Window<L>) {
    accumulate_wk_at::<L, false>(s, a, &mut window.ahead()[0]);
    window.pushed(1);
}

/// [`accumulate_wk`] with the window's slot for this sample given (`slot`: the square that
/// leaves, replaced by this one): the same operations, for a loop over a run of slots; `HELD`
/// as [`accumulate_start`] takes it.
#[inline(always)]
pub fn accumulate_wk_at<L: Lane, const HELD: bool>(s: &mut Sums<L>, a: L, slot: &mut L) {
    let peak = |v: L, m: L| if HELD { v.peak(m) } else { v.peak_kept(m) };
    let sq = a * a;
    s.wk2 = a.fma(a, s.wk2);
    s.wk4 = sq.fma(sq, s.wk4);
    // The peak as a square, so that no absolute value is taken per sample.
    s.wk_peak2 = peak(sq, s.wk_peak2);
    let old = std::mem::replace(slot, sq);
    s.wk_run = (s.wk_run + sq) - old;
    // A sum of squares: a negative value is rounding around zero and never the largest.
    s.wk_run_max = peak(s.wk_run, s.wk_run_max);
}

/// The comfort metrics from the sums over `n` samples of `dt` s (ISO 2631-1): a_w, VDV =
/// (Σ a_w⁴ dt)^¼, MTVV = √(max running mean square), crest factor = max |a_w| / a_w. Not
/// computed (`on` false): NaN, never a number that looks measured. After a warm-up
/// (`warmed`), the window's zeros before the first sample stand for vibration that happened,
/// so a run counted for less than the window (τ = 1 s) has no MTVV; from rest they are exact.
/// At a step too fine for the whole window ([`window_fits`]) there is no MTVV either.
pub fn comfort_metrics(
    s: &Sums<f64>,
    n: u64,
    dt: f64,
    (on, warmed): (bool, bool),
    m: &mut Metrics,
) {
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
    let window = window_samples(dt);
    m.mtvv_wk = if !window_fits(dt) || (warmed && n < window as u64) {
        f64::NAN
    } else {
        (s.wk_run_max / window as f64).sqrt()
    };
    m.crest_factor_wk = if m.rms_body_acc_wk > 0.0 {
        s.wk_peak2.sqrt() / m.rms_body_acc_wk
    } else {
        0.0
    };
}

/// What turning sums into metrics needs of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunInfo {
    /// Static wheel load G_j (normalises F_d), N.
    pub g_j: f64,
    /// Static tyre force F_st (static load the tyre carries), N.
    pub f_st: f64,
    /// Step, s.
    pub dt: f64,
    /// Whether the comfort sums were taken.
    pub comfort: bool,
    /// Transient roads: (the first obstacle's time, the first counted sample's time), s.
    pub settle: Option<(f64, f64)>,
    /// Start of the first counted step, s (the warm-up's end): events of earlier steps are left
    /// out of the metrics, as their samples are.
    pub counted_from: f64,
}

impl RunInfo {
    /// The run information of a configuration.
    pub fn of(cfg: &hvrs_model::Config) -> RunInfo {
        let plant = hvrs_model::plant::Plant::new(cfg);
        let dt = cfg.sim.dt;
        RunInfo {
            g_j: cfg.vehicle.static_wheel_load(),
            f_st: plant.static_tyre_force,
            dt,
            comfort: cfg.sim.comfort,
            settle: cfg
                .road
                .obstacle_time()
                .map(|t| (t, cfg.sim.warmup_steps as f64 * dt)),
            counted_from: cfg.sim.warmup_steps as f64 * dt,
        }
    }

    /// The per-sample context of sample k (lanes alike).
    #[inline(always)]
    pub fn ctx<L: Lane>(&self, k: u64) -> SampleCtx<L> {
        SampleCtx {
            k: L::splat(k as f64),
            neg_fst: L::splat(-self.f_st),
            settle: self.settle.is_some(),
        }
    }
}

/// Running sums behind [`Metrics`].
#[derive(Debug, Clone)]
pub struct Accumulator {
    pub(crate) n: u64,
    pub(crate) sums: Sums<f64>,
    pub(crate) at_stop: u64,
    pub(crate) airborne: u64,
    /// Σ recoverable power when the share varies (semi-active); None: passive share × Σ power.
    pub(crate) recoverable: f64,
    pub(crate) passive_share: Option<f64>,
    /// Passive runs: the constant (duty, c_s).
    pub(crate) passive_setting: (f64, f64),
    pub(crate) duty: f64,
    pub(crate) duty2: f64,
    pub(crate) c_s: f64,
    /// Impacts after the warm-up: count, Σ|impulse| (N·s), kinetic energy lost (J).
    pub(crate) impacts: u64,
    pub(crate) impulse: f64,
    pub(crate) impact_energy: f64,
    /// Kinetic energy lost in every impact of the run, warm-up included (the audit's), J.
    pub(crate) impact_loss_all: f64,
    /// Stored energy left at regime switches (the audit's contact loss), J.
    pub(crate) switch_energy: f64,
    pub(crate) switches: u64,
    pub(crate) liftoffs: u64,
    /// When the wheel last left the road, s (while it is off).
    pub(crate) flight_start: Option<f64>,
    pub(crate) longest_flight: f64,
    pub(crate) bump_hits: u64,
    pub(crate) bump_peak: f64,
    /// The run's constants for the finish.
    pub(crate) info: RunInfo,
    /// Bump stops (for their force).
    pub(crate) bump: Option<hvrs_model::config::BumpStops>,
    /// The W_k filter of a single run, when its comfort metrics are on.
    pub(crate) wk: Option<Box<WkTrack>>,
}

impl Accumulator {
    /// Empty sums; `passive_share` is R_d/(R_d+R_m) of a passive run.
    pub fn new(passive_share: Option<f64>, info: RunInfo) -> Self {
        Accumulator {
            n: 0,
            sums: Sums::zero(),
            at_stop: 0,
            airborne: 0,
            recoverable: 0.0,
            passive_share,
            passive_setting: (0.0, 0.0),
            duty: 0.0,
            duty2: 0.0,
            c_s: 0.0,
            impacts: 0,
            impulse: 0.0,
            impact_energy: 0.0,
            impact_loss_all: 0.0,
            switch_energy: 0.0,
            switches: 0,
            liftoffs: 0,
            flight_start: None,
            longest_flight: 0.0,
            bump_hits: 0,
            bump_peak: 0.0,
            info,
            bump: None,
            wk: None,
        }
    }

    /// Adds step n's sample once past the warm-up: the state `before` at the step's start, the
    /// outputs `y` = (z̈_s, F_d, F_r, r·z) over it, the damping c_s (N·s/m) in force, the mode,
    /// and for semi-active runs the setting (recoverable share, duty).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn add_sample(
        &mut self,
        before: &[f64; 7],
        y: &Outputs<f64>,
        lower: usize,
        has_node: bool,
        c_s: f64,
        mode: Mode,
        setting: Option<(f64, f64)>,
    ) {
        let ctx = self.info.ctx(self.n);
        self.n += 1;
        accumulate(&mut self.sums, before, y, lower, c_s, has_node, &ctx);
        if let Some(wk) = self.wk.as_deref_mut() {
            let a = wk.weighted(y[3]);
            accumulate_wk(&mut self.sums, a, &mut wk.window);
        }
        self.add_mode(before, mode);
        if let Some((share, duty)) = setting {
            self.add_setting(before[3 + lower] - before[3], c_s, share, duty);
        }
    }

    /// The mode's share of a sample: at the stop, airborne, the bump-stop force.
    #[inline(always)]
    pub(crate) fn add_mode(&mut self, x: &[f64; 7], mode: Mode) {
        self.at_stop += mode.at_stop() as u64;
        self.airborne += mode.airborne() as u64;
        self.add_bump(x, mode);
    }

    /// A sample's bump-stop force (state `x`) when `mode` is on a bump stop.
    #[inline(always)]
    pub(crate) fn add_bump(&mut self, x: &[f64; 7], mode: Mode) {
        if let (Some(b), true) = (self.bump, mode.bump_side() != 0.0) {
            let side = mode.bump_side();
            let force = b.k * (side * (x[0] - x[2]) - b.l_s) + b.c * side * (x[3] - x[5]);
            self.bump_peak = self.bump_peak.max(force);
        }
    }

    /// A regime change at time t (s) in a step that is `counted` (past the warm-up): counts
    /// lift-offs and bump hits there, and times flights from the warm-up's end on.
    pub(crate) fn add_switch(&mut self, from: Mode, to: Mode, t: f64, counted: bool) {
        if to.airborne() && !from.airborne() {
            self.liftoffs += counted as u64;
            self.flight_start = Some(t);
        }
        if from.airborne() && !to.airborne() {
            if let (Some(t0), true) = (self.flight_start.take(), counted) {
                self.add_flight(t0, t);
            }
        }
        if to.bump_side() != 0.0 && from.bump_side() == 0.0 {
            self.bump_hits += counted as u64;
        }
    }

    /// A flight from t0 to t (s), its part after the warm-up counted.
    fn add_flight(&mut self, t0: f64, t: f64) {
        let from = t0.max(self.info.counted_from);
        self.longest_flight = self.longest_flight.max(t - from);
    }

    /// The run ends at t (s): a flight still going counts to here.
    pub(crate) fn end(&mut self, t: f64) {
        if let Some(t0) = self.flight_start.take() {
            self.add_flight(t0, t);
        }
    }

    /// Adds a semi-active sample's setting: the recoverable power share·c_s·v_d² (v_d the damper
    /// velocity, m/s; c_s in N·s/m), the duty and its square, and c_s. Both semi-active loops
    /// call this, so they sum the same bits.
    #[inline(always)]
    pub(crate) fn add_setting(&mut self, v_d: f64, c_s: f64, share: f64, duty: f64) {
        let mut s = SettingSums {
            recoverable: self.recoverable,
            duty: self.duty,
            duty2: self.duty2,
            c_s: self.c_s,
        };
        accumulate_setting(&mut s, v_d, c_s, share, duty);
        self.set_settings(&s);
    }

    /// The setting sums of a semi-active run summed elsewhere (side by side with others).
    pub(crate) fn set_settings(&mut self, s: &SettingSums<f64>) {
        self.recoverable = s.recoverable;
        self.duty = s.duty;
        self.duty2 = s.duty2;
        self.c_s = s.c_s;
    }

    /// Turns sums into metrics.
    pub fn finish(&self) -> Metrics {
        let info = RunInfo {
            comfort: self.wk.is_some(),
            ..self.info
        };
        let mut m = match self.passive_share {
            Some(share) => passive_metrics(&self.sums, self.n, share, self.passive_setting, &info),
            None => {
                let n = self.n.max(1) as f64;
                let duty_mean = self.duty / n;
                let setting = (duty_mean, self.c_s / n);
                let dt = info.dt;
                let mut m = passive_metrics(&self.sums, self.n, 1.0, setting, &info);
                m.mean_recoverable_power = self.recoverable / n;
                m.mean_winding_loss = (self.sums.power - self.recoverable) / n;
                m.recoverable_energy = self.recoverable * dt;
                m.duty_std = (self.duty2 / n - duty_mean * duty_mean).max(0.0).sqrt();
                m.duty_switches = self.switches;
                m
            }
        };
        let nf = self.n.max(1) as f64;
        m.stop_time_fraction = self.at_stop as f64 / nf;
        m.airborne_fraction = self.airborne as f64 / nf;
        m.impacts = self.impacts;
        m.impact_impulse = self.impulse;
        m.impact_energy = self.impact_energy;
        m.liftoffs = self.liftoffs;
        m.longest_flight = self.longest_flight;
        m.bump_hits = self.bump_hits;
        m.peak_bump_force = self.bump_peak;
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
    info: &RunInfo,
) -> Metrics {
    let (g_j, dt) = (info.g_j, info.dt);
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
    comfort_metrics(s, n, dt, (info.comfort, info.counted_from > 0.0), &mut m);
    let counted = n > 0;
    m.peak_body_acc = s.acc_peak;
    m.peak_tyre_load = if counted { info.f_st + s.load_max } else { 0.0 };
    m.min_tyre_load = if counted { info.f_st + s.load_min } else { 0.0 };
    m.peak_suspension_deflection = s.defl_peak;
    m.tyre_tension_fraction = s.tension / nf;
    m.settling_time = match info.settle {
        None => f64::NAN,
        // Still above 5 % at the last sample: not settled within the run.
        Some(_) if counted && s.settle_last >= (n - 1) as f64 => f64::NAN,
        Some((obstacle, first)) => {
            let settled = first + (s.settle_last + 1.0) * dt;
            (settled - obstacle).max(0.0)
        }
    };
    m
}
