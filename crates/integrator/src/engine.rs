//! A configuration prepared for running ([`Engine`]) and the general run loop: one
//! configuration, one road, metrics accumulated on the fly, any mode structure, method,
//! controller, recorder or energy audit. Each step holds the road input w over [t_n, t_n+1);
//! when a stop event fires inside it the step is advanced by segments ([`crate::events`]).
//! Semi-active runs without stops go through their own loop ([`crate::semiactive`]) and give
//! the same bits.

use hvrs_model::config::{Config, Kind, Method};
use hvrs_model::control::Controller;
use hvrs_model::plant::{Mode, Plant, State, VS, ZR};
use hvrs_model::road::RoadSource;

use crate::accumulator::{Accumulator, RunInfo};
use crate::comfort::{WkMode, WkTrack};
use crate::error::{RecordError, SimError};
use crate::events::{
    advance_dyadic, advance_series, check_level, near_event, settle, z_of, At, CHECK_ANGLE,
    MAX_CHECK_LEVEL,
};
use crate::kernel::{self, Cols, Outputs};
use crate::levels::LevelTable;
use crate::metrics::{EnergyAudit, Metrics};
use crate::modes::ModeCache;
use crate::propagator::augment;
use crate::sample::Sample;
use crate::stability::{self, SAMPLE_ANGLE};
use crate::step::{check_due, diverged, ControlClock};

/// A callback that receives samples; an `Err` stops the run (e.g. a full disk).
pub type Recorder<'a> = &'a mut dyn FnMut(&Sample) -> Result<(), RecordError>;

/// What a run returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunReport {
    /// Metrics.
    pub metrics: Metrics,
    /// Energy balance, when the audit was on.
    pub audit: Option<EnergyAudit>,
    /// Final state.
    pub final_state: State,
    /// Mode switches (events) in the run.
    pub mode_switches: u64,
}

/// The step kernel of a linear passive configuration and what its metrics need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearKernel {
    /// Kernel columns.
    pub cols: Cols<f64>,
    /// Damping, N·s/m.
    pub c_s: f64,
    /// Recoverable share R_d/(R_d+R_m).
    pub share: f64,
    /// Duty of the setting.
    pub duty: f64,
    /// Damper lower end (1 node, 2 wheel).
    pub lower: usize,
    /// HVRS layout.
    pub has_node: bool,
    /// Static wheel load G_j, static tyre force, dt and the settling reference.
    pub info: RunInfo,
    /// The W_k filter's X, when the comfort metrics are on.
    pub wk: Option<WkMode>,
    /// The step method (the filter's own step follows it).
    pub method: Method,
}

/// A configuration prepared for running: plant, controller and mode kernels (built lazily per
/// mode and duty level and kept for the next run).
pub struct Engine {
    cfg: Config,
    pub(crate) modes: ModeCache,
    pub(crate) info: RunInfo,
    has_events: bool,
    /// Semi-active without stops, exact, no audit: duty levels come from the damping family.
    use_family: bool,
}

impl Engine {
    /// Prepares a configuration; refuses an RK4 step beyond the stability or accuracy limit of
    /// any mode, and, with events, a step that samples a mode's ringing too coarsely or is too
    /// long to check its events.
    pub fn new(cfg: &Config) -> Result<Engine, SimError> {
        let modes = ModeCache::new(cfg);
        let has_events = modes.plant.modes().len() > 1;
        let use_family = modes.controller.is_active()
            && !has_events
            && cfg.sim.method == Method::Exact
            && !cfg.sim.energy_audit;
        let engine = Engine {
            cfg: cfg.clone(),
            modes,
            info: RunInfo::of(cfg),
            has_events,
            use_family,
        };
        if cfg.sim.method == Method::Rk4 {
            engine.check_rk4()?;
        }
        if has_events {
            engine.check_event_modes()?;
        }
        Ok(engine)
    }

    /// True when [`crate::stops::run_batch`] can run this configuration: passive, with stop
    /// events, exact method, no audit, a converged in-step series in every mode, and no mode
    /// ringing too fast for the lanes' end-of-step screen.
    pub fn stops_batchable(&mut self) -> bool {
        self.has_events
            && !self.modes.controller.is_active()
            && self.cfg.sim.method == Method::Exact
            && !self.cfg.sim.energy_audit
            && self.modes.series_ready(0)
            && self.modes.checked_at_step_ends(0)
    }

    /// True when [`crate::semiactive::run_group`] can run this configuration: semi-active,
    /// without stop events, exact method, no audit, and a converged damping family.
    pub fn pwm_groupable(&mut self) -> bool {
        self.use_family && self.modes.family_ready()
    }

    /// The controller.
    pub(crate) fn controller(&self) -> &Controller {
        &self.modes.controller
    }

    /// An empty accumulator for a run of this configuration (`share`: a passive run's
    /// recoverable share).
    pub(crate) fn accumulator(&self, share: Option<f64>) -> Accumulator {
        let mut acc = Accumulator::new(share, self.info);
        acc.bump = self.cfg.vehicle.bump_stops;
        acc
    }

    /// The duty levels built so far, taken out for a run's loop (put back with `put_levels`).
    pub(crate) fn take_levels(&mut self) -> LevelTable {
        std::mem::take(&mut self.modes.levels)
    }

    /// Keeps the duty levels for the next run.
    pub(crate) fn put_levels(&mut self, levels: LevelTable) {
        self.modes.levels = levels;
    }

    /// An accumulator for a passive run: its recoverable share and (duty, c_s) in force.
    pub(crate) fn passive_accumulator(&mut self) -> Accumulator {
        let e = self.modes.entry(Mode::Free, 0);
        let (share, setting) = (e.share, (e.duty, e.sys.c_s));
        let mut acc = self.accumulator(Some(share));
        acc.passive_setting = setting;
        acc
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.modes.plant
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// For a passive configuration without stop events, run without audit (either method):
    /// its step kernel, so that many of them can be batched across SIMD lanes.
    pub fn linear_kernel(&mut self) -> Option<LinearKernel> {
        // Both methods are a fixed matrix per step (exact: Φ; RK4: T₄), so both batch.
        if self.has_events || self.modes.controller.is_active() || self.cfg.sim.energy_audit {
            return None;
        }
        self.modes.entry(Mode::Free, 0);
        if self.modes.wk_failed {
            // The general loop reports why.
            return None;
        }
        let lower = self.plant().damper_lower_end();
        let e = self.modes.entry(Mode::Free, 0);
        Some(LinearKernel {
            cols: *e.cols,
            c_s: e.sys.c_s,
            share: e.share,
            duty: e.duty,
            lower,
            has_node: self.cfg.kind == Kind::Hvrs,
            info: self.info,
            wk: self.cfg.sim.comfort.then(|| *e.wk),
            method: self.cfg.sim.method,
        })
    }

    /// The dampings a configuration's limits are checked at, N·s/m: the passive setting, or
    /// both ends of the controller's range.
    fn checked_dampings(&self) -> Vec<f64> {
        if self.modes.controller.is_active() {
            let (lo, hi) = self.modes.controller.c_range();
            vec![lo, hi]
        } else {
            vec![self.cfg.absorber.c_s()]
        }
    }

    /// Refuses a step too long for the modes of a configuration with events: one that samples
    /// a mode's ringing more coarsely than [`SAMPLE_ANGLE`] per step (its peaks and RMS would be
    /// read at random phases of each contact), or one whose events could not be checked within
    /// it ([`MAX_CHECK_LEVEL`] halvings). Both limits failing, the stricter one is named.
    fn check_event_modes(&self) -> Result<(), SimError> {
        let dt = self.cfg.sim.dt;
        let mut sampled: Option<(f64, String)> = None;
        let mut checked: Option<(f64, String)> = None;
        for mode in self.plant().modes() {
            for c in self.checked_dampings() {
                let sys = self.plant().mode_system(mode, c);
                let omega = stability::ringing(&self.plant().matrix_form(mode, c));
                if !sys.events.is_empty()
                    && check_level(omega, dt) > MAX_CHECK_LEVEL
                    && checked.as_ref().is_none_or(|w| omega > w.0)
                {
                    checked = Some((omega, mode.to_string()));
                }
                // |Im λ| ≤ ω: the bound clears most modes without an eigensolver.
                if omega * dt <= SAMPLE_ANGLE {
                    continue;
                }
                let eigs = stability::eigenvalues(&sys.abar);
                let rings = eigs.iter().map(|l| l.im.abs()).fold(0.0, f64::max);
                if rings * dt > SAMPLE_ANGLE && sampled.as_ref().is_none_or(|w| rings > w.0) {
                    sampled = Some((rings, mode.to_string()));
                }
            }
        }
        let round = |limit: f64| hvrs_model::fmt::round_bound(limit, 4, false);
        let sample = sampled.map(|(rings, mode)| {
            let limit = round(SAMPLE_ANGLE / rings);
            let hz = rings / std::f64::consts::TAU;
            let angle = rings * dt;
            (
                limit,
                SimError::UnsampledRinging {
                    dt,
                    limit,
                    hz,
                    angle,
                    mode,
                },
            )
        });
        let check = checked.map(|(omega, mode)| {
            let limit = round(CHECK_ANGLE * (1u64 << MAX_CHECK_LEVEL) as f64 / omega);
            let hz = omega / std::f64::consts::TAU;
            (
                limit,
                SimError::TooFastForStep {
                    dt,
                    limit,
                    hz,
                    mode,
                },
            )
        });
        match sample
            .into_iter()
            .chain(check)
            .min_by(|a, b| a.0.total_cmp(&b.0))
        {
            Some((_, e)) => Err(e),
            None => Ok(()),
        }
    }

    fn check_rk4(&self) -> Result<(), SimError> {
        let dt = self.cfg.sim.dt;
        let mut systems: Vec<(String, Vec<nalgebra::Complex<f64>>)> = Vec::new();
        for mode in self.plant().modes() {
            for c in self.checked_dampings() {
                let sys = self.plant().mode_system(mode, c);
                systems.push((mode.to_string(), stability::eigenvalues(&sys.abar)));
            }
        }
        // RK4 also steps the W_k filter (the augmented system is block-triangular, so its
        // eigenvalues are the vehicle's and the filter's): an unstable filter step would make
        // every comfort metric NaN or infinite while the vehicle's own stay finite.
        if self.cfg.sim.comfort {
            let f = crate::comfort::filter();
            let poles = (0..hvrs_model::comfort::NF / 2)
                .flat_map(|k| [f.pole(k), f.pole(k).conj()])
                .collect();
            systems.push(("ISO 2631-1 W_k filter".into(), poles));
        }
        // The strictest limit of those the step breaks, so that the step it names is enough.
        let worst = systems
            .iter()
            .filter(|(_, eigs)| !stability::rk4_stable(eigs, dt))
            .map(|(name, eigs)| (stability::rk4_limit(eigs), name))
            .min_by(|a, b| a.0 .0.total_cmp(&b.0 .0));
        if let Some(((limit, lam), name)) = worst {
            return Err(SimError::UnstableStep {
                dt,
                limit,
                lambda: format!("{:.1}{:+.1}i", lam.re, lam.im),
                mode: name.clone(),
            });
        }
        // Stable, but a mode's step must also be near its exact transition: RK4 inside its
        // stability limit can still ring a fast mode at a wrong rate (an a_w 88 % off).
        let worst = systems
            .iter()
            .filter(|(_, eigs)| !stability::rk4_accurate(eigs, dt))
            .map(|(name, eigs)| (stability::rk4_accuracy_limit(eigs), name))
            .min_by(|a, b| a.0 .0.total_cmp(&b.0 .0));
        match worst {
            None => Ok(()),
            Some(((limit, lam), name)) => Err(SimError::InaccurateStep {
                dt,
                limit,
                lambda: format!("{:.1}{:+.1}i", lam.re, lam.im),
                mode: name.clone(),
                error: stability::transition_error(lam * dt),
            }),
        }
    }

    #[inline(always)]
    fn run_impl(
        &mut self,
        road: &mut dyn RoadSource,
        mut recorder: Option<Recorder<'_>>,
        decimate: u64,
    ) -> Result<RunReport, SimError> {
        let sim = self.cfg.sim;
        let dt = sim.dt;
        let x = State::from(hvrs_model::plant::rest_state(road.initial_height()));
        let stored0 = self.modes.stored(&x, Mode::Free, 0);
        let mut mode = Mode::Free;
        let mut slot = 0usize;
        let active = self.modes.controller.is_active();
        let mut acc = if active {
            self.accumulator(None)
        } else {
            self.passive_accumulator()
        };
        let mut audit = sim.energy_audit.then(EnergyAudit::default);
        let lower = self.plant().damper_lower_end();
        let lower_v = 3 + lower;
        let mut clock = ControlClock::new(self.modes.controller.period_steps(), sim.warmup_steps);
        // Duty levels of a semi-active run without stops, taken out of the cache for the loop
        // (put back at the end; a failed run only loses the cache).
        let mut levels = self.take_levels();
        let mut family = self.use_family;
        let has_node = self.cfg.kind == Kind::Hvrs;
        let mut switches = 0u64;
        let decimate = decimate.max(1);
        let mut xa: [f64; 7] = x.into();
        let mut cur = self.modes.current(mode, slot);
        if self.modes.comfort() {
            let mut wk = self.start_wk(&cur, family, &xa);
            // A run that can change neither mode nor damping needs only the superposition.
            wk.recurse = self.has_events || active || audit.is_some();
            acc.wk = Some(Box::new(wk));
        }
        for n in 0..sim.steps {
            let t = n as f64 * dt;
            let w = road.next_input();
            if let Some(wk) = acc.wk.as_deref_mut() {
                wk.enter(w);
            }
            if active {
                let c = &self.modes.controller;
                slot = clock.slot(c, xa[VS], xa[lower_v], slot, n, &mut acc.switches);
            }
            if self.has_events && near_event(&cur.events, &xa, w, false) {
                let mut x = State::from(xa);
                let at = At {
                    slot,
                    w,
                    t,
                    tau: 0.0,
                };
                switches += settle(&mut self.modes, &mut x, &mut mode, at, &mut acc)? as u64;
                xa = x.into();
            }
            if family && slot > 0 && levels.get(slot).is_none() {
                // No converged family: every level is built exactly instead.
                let modes = &mut self.modes;
                family = levels.build(slot, |first, chunk| modes.family_chunk(first, chunk));
            }
            let level = if family && slot > 0 {
                levels.get(slot)
            } else {
                None
            };
            if level.is_none() && (mode, slot) != (cur.mode, cur.slot) {
                cur = self.modes.current(mode, slot);
            }
            let (cols, c_s, share, duty) = match level {
                Some(l) => (l.cols, l.c_s, l.share, l.duty),
                None => (&*cur.cols, cur.c_s, cur.share, cur.duty),
            };
            if let Some(wk) = acc.wk.as_deref_mut() {
                if wk.key != (mode, slot) {
                    self.relevel_wk(wk, level.map(|l| l.wk), &cur, (mode, slot), &xa, w);
                }
            }
            let before = xa;
            let y = kernel::step_one(cols, &mut xa, w);
            if n >= sim.warmup_steps {
                let setting = active.then_some((share, duty));
                acc.add_sample(&before, &y, lower, has_node, c_s, mode, setting);
            }
            if let Some(rec) = recorder.as_mut() {
                if n % decimate == 0 {
                    let a_w = acc.wk.as_deref().map_or(f64::NAN, |wk| wk.weighted(y[3]));
                    let setting = (c_s, share, duty);
                    let sample = self.sample(t, &before, &y, a_w, w, mode, setting);
                    rec(&sample).map_err(|e| SimError::Record(e.into()))?;
                }
            }
            // The full step is taken unless an event fires inside it, the mode rings too fast
            // for the step's end alone to be checked, or the audit needs the dyadic machinery.
            if audit.is_some()
                || (self.has_events && cur.checked_within)
                || near_event(&cur.events, &xa, w, true)
            {
                let mut x = State::from(before);
                let step = (w, t, dt);
                switches +=
                    self.through_events(&mut x, &mut mode, slot, step, &mut acc, audit.as_mut())?;
                xa = x.into();
            } else if self.has_events {
                let mut x = State::from(xa);
                self.modes.plant.snap(&mut x, mode);
                xa = x.into();
            }
            if let Some(wk) = acc.wk.as_deref_mut() {
                wk.advance();
            }
            if check_due(n, sim.steps) && diverged(&xa) {
                return Err(SimError::Diverged { t: t + dt });
            }
        }
        self.put_levels(levels);
        self.check_comfort()?;
        let end = (State::from(xa), mode, slot);
        let mut report = self.report(acc, audit, stored0, end, switches);
        report.metrics = report.metrics.checked(sim.comfort, sim.steps as f64 * dt)?;
        Ok(report)
    }

    /// The W_k filter's track at the run's start (on the family's levels for a semi-active
    /// run that uses them).
    fn start_wk(&mut self, cur: &crate::modes::Current, family: bool, xa: &[f64; 7]) -> WkTrack {
        let sim = self.cfg.sim;
        let mut wk = WkTrack::new(sim.dt, sim.method, &cur.wk, (cur.mode, cur.slot), xa);
        if family && self.modes.family_ready() {
            if let (Some(fam), Some(start)) =
                (self.modes.wk_damping.as_ref(), self.modes.passive_level())
            {
                wk.on_levels(fam, &start, xa);
            }
        }
        wk
    }

    /// The W_k filter rebased on the system it now follows: a family level's rank-one X, or
    /// the mode's own.
    fn relevel_wk(
        &self,
        wk: &mut WkTrack,
        level: Option<&crate::comfort::WkLevel>,
        cur: &crate::modes::Current,
        key: (Mode, usize),
        xa: &[f64; 7],
        w: f64,
    ) {
        let z = z_of(&State::from(*xa), w);
        match (level, self.modes.wk_damping.as_ref()) {
            (Some(l), Some(fam)) => wk.relevel_family(fam, l, key, &z),
            _ => wk.relevel(&cur.wk, key, &z),
        }
    }

    /// The run's report: its metrics, the closed energy balance, the final state.
    fn report(
        &mut self,
        mut acc: Accumulator,
        mut audit: Option<EnergyAudit>,
        stored0: f64,
        (x, mode, slot): (State, Mode, usize),
        switches: u64,
    ) -> RunReport {
        let sim = self.cfg.sim;
        if let Some(a) = audit.as_mut() {
            a.stored_change = self.modes.stored(&x, mode, slot) - stored0;
            a.impact_loss = acc.impact_loss_all;
            a.contact_loss = acc.switch_energy;
            a.residual =
                a.road_work - a.stored_change - a.dissipated - a.impact_loss - a.contact_loss;
        }
        acc.end(sim.steps as f64 * sim.dt);
        RunReport {
            metrics: acc.finish(),
            audit,
            final_state: x,
            mode_switches: switches,
        }
    }
}

impl Engine {
    /// A run whose W_k filter met a mode it cannot be split from reports why, not a number.
    pub(crate) fn check_comfort(&self) -> Result<(), SimError> {
        if self.modes.wk_failed {
            return Err(SimError::IllConditioned {
                reason: "a pole of the W_k filter is an eigenvalue of the vehicle: the weighted acceleration is not determined (set sim.comfort = false to run without it)".into(),
            });
        }
        Ok(())
    }

    /// The sample a recorder receives for the step from `before` (the state at its start),
    /// with outputs `y`, the weighted acceleration a_w and the damping setting (c_s,
    /// recoverable share, duty) in force.
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &mut self,
        t: f64,
        before: &[f64; 7],
        y: &Outputs<f64>,
        a_w: f64,
        w: f64,
        mode: Mode,
        (c_s, share, duty): (f64, f64, f64),
    ) -> Sample {
        let xb = State::from(*before);
        let lower_v = 3 + self.plant().damper_lower_end();
        let vd = before[lower_v] - before[VS];
        let p = c_s * vd * vd;
        let z = augment(&xb, w);
        let zr_dot = self
            .modes
            .entry(mode, 0)
            .sys
            .abar
            .row(ZR)
            .transpose()
            .dot(&z);
        Sample {
            t,
            x: xb,
            road_velocity: zr_dot,
            body_acc: y[0],
            body_acc_wk: a_w,
            tyre_load: y[1],
            inertial_force: y[2],
            damper_velocity: vd,
            c_s,
            duty,
            power: p,
            recoverable_power: p * share,
            mode,
        }
    }

    /// Advances a step in which an event fires (or that the audit integrates) from its start
    /// `x`, by the in-step series where it converges, else by dyadic bisection; `step` is
    /// (held input w, t, dt). Returns the mode switches made.
    fn through_events(
        &mut self,
        x: &mut State,
        mode: &mut Mode,
        slot: usize,
        (w, t, dt): (f64, f64, f64),
        acc: &mut Accumulator,
        audit: Option<&mut EnergyAudit>,
    ) -> Result<u64, SimError> {
        let m = &mut self.modes;
        let series =
            audit.is_none() && self.cfg.sim.method == Method::Exact && m.series_ready(slot);
        Ok(if series {
            advance_series(m, x, mode, slot, (w, t, dt), acc)?
        } else {
            advance_dyadic(m, x, mode, slot, w, t, dt, acc, audit)?
        } as u64)
    }
}

crate::simd_dispatch! {
    pub(crate) fn run_dispatched(engine: &mut Engine, road: &mut dyn RoadSource, recorder: Option<Recorder<'_>>, decimate: u64) -> Result<RunReport, SimError> => Engine::run_impl
}

/// Convenience: one run of a validated configuration on its own road.
pub fn simulate(cfg: &Config) -> Result<RunReport, SimError> {
    let mut engine = Engine::new(cfg)?;
    let mut road = hvrs_model::road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
    engine.run(road.as_mut(), None, 1)
}

/// A road source over a precomputed slice of inputs (shared noise in sweeps), zero past its end.
pub struct SliceRoad<'a> {
    inputs: &'a [f64],
    z0: f64,
    n: u64,
}

impl<'a> SliceRoad<'a> {
    /// Inputs w_n and the initial height.
    pub fn new(inputs: &'a [f64], z0: f64) -> Self {
        SliceRoad { inputs, z0, n: 0 }
    }
}

impl RoadSource for SliceRoad<'_> {
    fn initial_height(&self) -> f64 {
        self.z0
    }
    fn next_input(&mut self) -> f64 {
        let w = crate::step::shared_input(self.inputs, self.n);
        self.n += 1;
        w
    }
}
