//! The fixed-step run loop: one configuration, one road, metrics accumulated on the fly.
//!
//! Each step holds the road input w over [t_n, t_n+1). A step is advanced in dyadic chunks:
//! the whole step when no stop event fires, otherwise bisection to dt/2^LEVELS with one
//! propagation per level, the switch applied there (plastic impact with the coupled mass
//! matrix, or release when the contact force reverses) and the rest of the step in the new mode.

use hvrs_model::config::{Config, Kind, Method};
use hvrs_model::control::Controller;
use hvrs_model::plant::{Mat3, Mat9, Mode, ModeSystem, Plant, State, VH, VS, VU, ZH, ZR, ZU};
use hvrs_model::road::RoadSource;
use nalgebra::Vector3;

use std::sync::Arc;

use crate::damping::DampingFamily;
use crate::error::SimError;
use crate::flow::Flow;
use crate::kernel::{self, Cols, Lane, KR};
use crate::metrics::{Accumulator, EnergyAudit, Metrics};
use crate::propagator::{
    augment, dyadic_expm1, dyadic_quadrature, dyadic_rk4, expm1, rk4_matrix, tops, Top, LEVELS,
};
use crate::semiactive::{LevelChunk, LevelTable};
use crate::stability;

/// Most stop events accepted inside one step before the run is declared chattering.
pub const MAX_EVENTS_PER_STEP: u32 = 64;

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

/// Names of [`Sample::values`], in order: the columns of every time-series output.
pub const SERIES_COLUMNS: [&str; 20] = [
    "t",
    "z_s",
    "z_h",
    "z_u",
    "v_s",
    "v_h",
    "v_u",
    "z_r",
    "v_r",
    "a_s",
    "f_d",
    "f_d_rel",
    "s_d",
    "s_h",
    "f_r",
    "v_d",
    "c_s",
    "duty",
    "p_elec",
    "p_recoverable",
];

impl Sample {
    /// The sample as the numbers of [`SERIES_COLUMNS`] (SI); `g_j` is the static wheel load, N.
    pub fn values(&self, g_j: f64) -> [f64; 20] {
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

/// A callback that receives samples; an `Err` stops the run (e.g. a full disk).
pub type Recorder<'a> = &'a mut dyn FnMut(&Sample) -> Result<(), String>;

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

struct ModeEntry {
    sys: ModeSystem,
    /// Step tables, top rows of Φ(dt/2^j) − I (exact) or T₄(Ā dt/2^j) − I (RK4).
    table: Vec<Top>,
    /// Kernel columns: full exact step (zero for RK4) and outputs (z̈_s, F_d, F_r).
    cols: Arc<Cols<f64>>,
    /// Event rows over z with their impact flags, shared with the step loop.
    event_rows: Arc<[([f64; 9], bool)]>,
    /// Audit: W tables for road power, dissipation, damper power.
    energy: Vec<[Mat9; 3]>,
    /// R_d of this damping setting (recoverable share), Ω.
    share: f64,
    duty: f64,
    /// The in-step series for event location: None until first needed, then Some(None) when
    /// it does not converge for this mode (the dyadic bisection is used instead).
    flow: Option<Option<Flow>>,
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
    /// Static wheel load, N.
    pub g_j: f64,
}

/// The current mode's kernel and event rows, kept in the loop's locals.
pub(crate) struct Current {
    pub(crate) mode: Mode,
    pub(crate) slot: usize,
    pub(crate) cols: Arc<Cols<f64>>,
    pub(crate) events: Arc<[([f64; 9], bool)]>,
    pub(crate) c_s: f64,
    pub(crate) share: f64,
    pub(crate) duty: f64,
}

/// An event function r·z at z = (x, w, 1), for one run or for lanes side by side: the single
/// and the batched screens share this, so they decide on the same bits.
#[inline(always)]
pub(crate) fn event_value<L: Lane>(row: &[L; 9], x: &[L; 7], w: L) -> L {
    let mut g = row[8] + row[7] * w;
    for i in 0..7 {
        g = g + row[i] * x[i];
    }
    g
}

/// True when an event function is on or past its surface at (x, w): at the end of a step
/// (`strict`: positive) or at its start (non-negative). Impact events need outward motion,
/// which `settle` and `advance` check exactly; this is the cheap screen.
#[inline(always)]
fn near_event(events: &[([f64; 9], bool)], x: &[f64; 7], w: f64, strict: bool) -> bool {
    events.iter().any(|(row, _)| {
        let g = event_value(row, x, w);
        if strict {
            g > 0.0
        } else {
            g >= 0.0
        }
    })
}

/// A configuration prepared for running: plant, controller, propagators (built lazily per
/// mode and duty level and kept for the next run).
pub struct Engine {
    cfg: Config,
    plant: Plant,
    controller: Controller,
    passive_c_s: f64,
    slots: usize,
    cache: Vec<Option<Box<ModeEntry>>>,
    g_j: f64,
    has_events: bool,
    /// Semi-active without stops, exact, no audit: duty levels come from the damping family.
    use_family: bool,
    /// The kernel over c_s in [c_min, c_max]: None until first needed, Some(None) if it does
    /// not converge (each level is then built exactly).
    family: Option<Option<DampingFamily>>,
    /// Per duty slot: whether every mode has a converged in-step series (None: not yet known).
    series: Vec<Option<bool>>,
    /// Per duty slot, from the family, built on first use.
    levels: LevelTable,
}

impl Engine {
    /// Prepares a configuration; refuses an RK4 step beyond the stability limit of any mode.
    pub fn new(cfg: &Config) -> Result<Engine, SimError> {
        let plant = Plant::new(cfg);
        let controller = Controller::new(cfg.control, cfg.absorber);
        let slots = if controller.is_active() {
            controller.levels() as usize + 2
        } else {
            1
        };
        let engine = Engine {
            cfg: cfg.clone(),
            plant,
            controller,
            passive_c_s: cfg.absorber.c_s(),
            slots,
            cache: (0..slots * Mode::ALL.len()).map(|_| None).collect(),
            g_j: cfg.vehicle.static_wheel_load(),
            has_events: false,
            use_family: false,
            family: None,
            series: vec![None; slots],
            levels: LevelTable::new(slots),
        };
        let mut engine = engine;
        engine.has_events = engine.plant.modes().len() > 1;
        engine.use_family = engine.controller.is_active()
            && !engine.has_events
            && cfg.sim.method == Method::Exact
            && !cfg.sim.energy_audit;
        if cfg.sim.method == Method::Rk4 {
            engine.check_rk4()?;
        }
        Ok(engine)
    }

    /// True when [`crate::stops::run_batch`] can run this configuration: passive, with stop
    /// events, exact method, no audit, and a converged in-step series in every mode.
    pub fn stops_batchable(&mut self) -> bool {
        self.has_events
            && !self.controller.is_active()
            && self.cfg.sim.method == Method::Exact
            && !self.cfg.sim.energy_audit
            && self.series_ready(0)
    }

    /// True when [`crate::semiactive::run_group`] can run this configuration: semi-active,
    /// without stop events, exact method, no audit, and a converged damping family.
    pub fn pwm_groupable(&mut self) -> bool {
        if !self.use_family {
            return false;
        }
        self.ensure_family();
        matches!(self.family, Some(Some(_)))
    }

    /// The controller.
    pub(crate) fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Static wheel load G_j, N.
    pub(crate) fn static_wheel_load(&self) -> f64 {
        self.g_j
    }

    /// The duty levels built so far, taken out for a run's loop (put back with `put_levels`).
    pub(crate) fn take_levels(&mut self) -> LevelTable {
        std::mem::take(&mut self.levels)
    }

    /// Keeps the duty levels for the next run.
    pub(crate) fn put_levels(&mut self, levels: LevelTable) {
        self.levels = levels;
    }

    /// The passive setting's (recoverable share, duty, c_s) and the static wheel load G_j (N).
    pub(crate) fn passive_setting(&mut self) -> (f64, f64, f64, f64) {
        let g_j = self.g_j;
        let e = self.entry(Mode::Free, 0);
        (e.share, e.duty, e.sys.c_s, g_j)
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// For a passive configuration without stop events, run without audit (either method):
    /// its step kernel, so that many of them can be batched across SIMD lanes.
    pub fn linear_kernel(&mut self) -> Option<LinearKernel> {
        let sim = self.cfg.sim;
        // Both methods are a fixed matrix per step (exact: Φ; RK4: T₄), so both batch.
        if self.has_events || self.controller.is_active() || sim.energy_audit {
            return None;
        }
        let e = self.entry(Mode::Free, 0);
        Some(LinearKernel {
            cols: *e.cols,
            c_s: e.sys.c_s,
            share: e.share,
            duty: e.duty,
            lower: self.plant.damper_lower_end(),
            has_node: self.cfg.kind == Kind::Hvrs,
            g_j: self.g_j,
        })
    }

    fn check_rk4(&self) -> Result<(), SimError> {
        let dt = self.cfg.sim.dt;
        let mut dampings = vec![self.passive_c_s];
        if self.controller.is_active() {
            let (lo, hi) = self.controller.c_range();
            dampings = vec![lo, hi];
        }
        for mode in self.plant.modes() {
            for &c in &dampings {
                let sys = self.plant.mode_system(mode, c);
                let eigs = stability::eigenvalues(&sys.abar);
                if !stability::rk4_stable(&eigs, dt) {
                    let (limit, lam) = stability::rk4_limit(&eigs);
                    return Err(SimError::UnstableStep {
                        dt,
                        limit,
                        lambda: format!("{:.1}{:+.1}i", lam.re, lam.im),
                        mode: format!("{mode:?}").to_lowercase(),
                    });
                }
            }
        }
        Ok(())
    }

    fn slot_c_s(&self, slot: usize) -> (f64, f64, f64) {
        let a = &self.cfg.absorber;
        if slot == 0 {
            let r_d = a.r_d();
            let duty = if r_d.is_finite() && r_d > 0.0 {
                a.r_r / r_d
            } else {
                0.0
            };
            (self.passive_c_s, r_d, duty)
        } else {
            let k = (slot - 1) as u32;
            let duty = self.controller.duty(k);
            let r_d = if duty > 0.0 {
                a.r_r / duty
            } else {
                f64::INFINITY
            };
            (self.controller.c_s(k), r_d, duty)
        }
    }

    fn entry(&mut self, mode: Mode, slot: usize) -> &ModeEntry {
        let idx = mode.index() * self.slots + slot;
        if self.cache[idx].is_none() {
            let (c_s, r_d, duty) = self.slot_c_s(slot);
            let sys = self.plant.mode_system(mode, c_s);
            let dt = self.cfg.sim.dt;
            let audit = self.cfg.sim.energy_audit;
            // The audit integrates the exact trajectory from each step's start, whatever the
            // method, and needs every level at once; otherwise only the full step is built now
            // and the bisection levels when an event first needs them (see `with_table`).
            let e = if audit {
                dyadic_expm1(&sys.abar, dt)
            } else {
                Vec::new()
            };
            let energy = if audit {
                let f = &sys.energy;
                let r = dyadic_quadrature(&sys.abar, &f.road_power, &e, dt);
                let d = dyadic_quadrature(&sys.abar, &f.dissipation, &e, dt);
                let s = dyadic_quadrature(&sys.abar, &f.damper_power, &e, dt);
                (0..r.len()).map(|j| [r[j], d[j], s[j]]).collect()
            } else {
                Vec::new()
            };
            let full_step = match self.cfg.sim.method {
                Method::Exact => expm1(&sys.abar, dt),
                Method::Rk4 => rk4_matrix(&sys.abar, dt),
            };
            let table = match (audit, self.cfg.sim.method) {
                (true, Method::Exact) => tops(&e),
                (true, Method::Rk4) => tops(&dyadic_rk4(&sys.abar, dt)),
                (false, _) => Vec::new(),
            };
            let cols = Arc::new(kernel_cols(&full_step, &sys));
            let event_rows = sys
                .events
                .iter()
                .map(|ev| (ev.row.into(), ev.impact))
                .collect();
            let share = hvrs_model::config::Absorber::recoverable_share(r_d, self.cfg.absorber.r_m);
            self.cache[idx] = Some(Box::new(ModeEntry {
                sys,
                table,
                cols,
                event_rows,
                energy,
                share,
                duty,
                flow: None,
            }));
        }
        self.cache[idx].as_deref().expect("entry just built")
    }

    /// The entry with its bisection levels, built on first use: level 0 is the full step the
    /// kernel takes (same bits), levels 1.. halve it down to dt/2^LEVELS.
    fn with_table(&mut self, mode: Mode, slot: usize) -> &ModeEntry {
        let idx = mode.index() * self.slots + slot;
        self.entry(mode, slot);
        let dt = self.cfg.sim.dt;
        let method = self.cfg.sim.method;
        if let Some(e) = self.cache[idx].as_deref_mut() {
            if e.table.is_empty() {
                let mut levels = match method {
                    Method::Exact => tops(&dyadic_expm1(&e.sys.abar, dt)),
                    Method::Rk4 => tops(&dyadic_rk4(&e.sys.abar, dt)),
                };
                let mut full = Top::zeros();
                for j in 0..9 {
                    for r in 0..7 {
                        full[(r, j)] = e.cols[j][r];
                    }
                }
                levels[0] = full;
                e.table = levels;
            }
        }
        self.cache[idx].as_deref().expect("entry just built")
    }

    /// True when every mode of this duty slot has a converged in-step series (built here on
    /// first use from the exact step), so events can be located by [`Engine::advance_series`].
    pub(crate) fn series_ready(&mut self, slot: usize) -> bool {
        if let Some(r) = self.series[slot] {
            return r;
        }
        let dt = self.cfg.sim.dt;
        let mut ready = true;
        for mode in self.plant.modes() {
            self.entry(mode, slot);
            let idx = mode.index() * self.slots + slot;
            if let Some(e) = self.cache[idx].as_deref_mut() {
                if e.flow.is_none() {
                    let mut full = Top::zeros();
                    for j in 0..9 {
                        for r in 0..7 {
                            full[(r, j)] = e.cols[j][r];
                        }
                    }
                    e.flow = Some(Flow::new(&e.sys.abar, &full, dt));
                }
                ready &= matches!(e.flow, Some(Some(_)));
            }
        }
        self.series[slot] = Some(ready);
        ready
    }

    /// Runs the configuration over a road source, calling `recorder` every `decimate` steps.
    /// The loop is compiled for the best instruction set of this CPU (same bits on all).
    pub fn run(
        &mut self,
        road: &mut dyn RoadSource,
        recorder: Option<Recorder<'_>>,
        decimate: u64,
    ) -> Result<RunReport, SimError> {
        // Semi-active without stops: the dedicated loop (the same bits as the general one).
        if recorder.is_none() && self.pwm_groupable() {
            let (metrics, x) = crate::semiactive::run_one(self, road)?;
            return Ok(RunReport {
                metrics,
                audit: None,
                final_state: State::from(x),
                mode_switches: 0,
            });
        }
        run_dispatched(self, road, recorder, decimate)
    }

    #[inline(always)]
    pub(crate) fn run_impl(
        &mut self,
        road: &mut dyn RoadSource,
        mut recorder: Option<Recorder<'_>>,
        decimate: u64,
    ) -> Result<RunReport, SimError> {
        let sim = self.cfg.sim;
        let dt = sim.dt;
        let mut x = State::zeros();
        x[ZR] = road.initial_height();
        let mut mode = Mode::Free;
        let mut slot = 0usize;
        let active = self.controller.is_active();
        let mut acc = Accumulator::new((!active).then(|| self.entry(Mode::Free, 0).share));
        if !active {
            let e = self.entry(Mode::Free, 0);
            acc.passive_setting = (e.duty, e.sys.c_s);
        }
        let mut audit = sim.energy_audit.then(EnergyAudit::default);
        let stored0 = self.stored(&x, mode, slot);
        let lower = self.plant.damper_lower_end();
        let lower_v = 3 + lower;
        let period = self.controller.period_steps().max(1) as u64;
        let mut until_control = 0u64;
        // Duty levels of a semi-active run without stops, taken out of the engine for the loop
        // (put back at the end; a failed run only loses the cache).
        let mut levels = std::mem::take(&mut self.levels);
        let mut family = self.use_family;
        let has_node = self.cfg.kind == Kind::Hvrs;
        let mut switches = 0u64;
        let decimate = decimate.max(1);
        let mut xa: [f64; 7] = x.into();
        let mut cur = self.current(mode, slot);
        for n in 0..sim.steps {
            let t = n as f64 * dt;
            let w = road.next_input();
            if active && until_control == 0 {
                until_control = period;
                let new_slot = self.controller.level(xa[VS], xa[lower_v]) as usize + 1;
                if new_slot != slot && n > 0 {
                    acc.switches += 1;
                }
                slot = new_slot;
            }
            if self.has_events && near_event(&cur.events, &xa, w, false) {
                x = State::from(xa);
                switches += self.settle(&mut x, &mut mode, slot, w, &mut acc)? as u64;
                xa = x.into();
            }
            until_control = until_control.saturating_sub(1);
            if family && slot > 0 && levels.get(slot).is_none() {
                // No converged family: every level is built exactly instead.
                family = levels.build(slot, |first, chunk| self.family_chunk(first, chunk));
            }
            let level = if family && slot > 0 {
                levels.get(slot)
            } else {
                None
            };
            if level.is_none() && (mode, slot) != (cur.mode, cur.slot) {
                cur = self.current(mode, slot);
            }
            let (cols, c_s, share, duty) = match level {
                Some(l) => (l.cols, l.c_s, l.share, l.duty),
                None => (&*cur.cols, cur.c_s, cur.share, cur.duty),
            };
            let before = xa;
            let y = kernel::step_one(cols, &mut xa, w);
            if n >= sim.warmup_steps {
                acc.n += 1;
                kernel::accumulate(&mut acc.sums, &before, &y, lower, c_s, has_node);
                acc.at_stop += mode.at_stop() as u64;
                if active {
                    acc.add_setting(before[lower_v] - before[VS], c_s, share, duty);
                }
            }
            if let Some(rec) = recorder.as_mut() {
                if n % decimate == 0 {
                    let xb = State::from(before);
                    let z = augment(&xb, w);
                    let vd = before[lower_v] - before[VS];
                    let p = c_s * vd * vd;
                    let zr_dot = self.entry(mode, 0).sys.abar.row(ZR).transpose().dot(&z);
                    rec(&Sample {
                        t,
                        x: xb,
                        road_velocity: zr_dot,
                        body_acc: y[0],
                        tyre_load: y[1],
                        inertial_force: y[2],
                        damper_velocity: vd,
                        c_s,
                        duty,
                        power: p,
                        recoverable_power: p * share,
                        mode,
                    })
                    .map_err(SimError::Output)?;
                }
            }
            // The full step is taken unless an event fires inside it, or another method or the
            // audit needs the dyadic machinery.
            let full_ok = audit.is_none() && !near_event(&cur.events, &xa, w, true);
            if full_ok {
                if self.has_events {
                    x = State::from(xa);
                    self.snap(&mut x, mode);
                    xa = x.into();
                }
            } else {
                x = State::from(before);
                let series =
                    audit.is_none() && sim.method == Method::Exact && self.series_ready(slot);
                switches += if series {
                    self.advance_series(&mut x, &mut mode, slot, w, t, &mut acc)?
                } else {
                    self.advance(&mut x, &mut mode, slot, w, t, &mut acc, audit.as_mut())?
                } as u64;
                xa = x.into();
            }
            // Checked every 8 steps (and at the end): a diverging state stays non-finite or
            // large, and the check is a serial chain the step itself does not need.
            if n & 7 == 7 || n + 1 == sim.steps {
                let size: f64 = xa.iter().map(|v| v * v).sum();
                if size.is_nan() || size >= 1e12 {
                    return Err(SimError::Diverged { t: t + dt });
                }
            }
        }
        self.levels = levels;
        let x = State::from(xa);
        if let Some(a) = audit.as_mut() {
            a.stored_change = self.stored(&x, mode, slot) - stored0;
            a.impact_loss = acc.impact_energy;
            a.residual = a.road_work - a.stored_change - a.dissipated - a.impact_loss;
        }
        Ok(RunReport {
            metrics: acc.finish(self.g_j, dt),
            audit,
            final_state: x,
            mode_switches: switches,
        })
    }

    /// What the step loop needs of the current mode and duty level (shared, not copied).
    pub(crate) fn current(&mut self, mode: Mode, slot: usize) -> Current {
        let e = self.entry(mode, slot);
        Current {
            mode,
            slot,
            cols: e.cols.clone(),
            events: e.event_rows.clone(),
            c_s: e.sys.c_s,
            share: e.share,
            duty: e.duty,
        }
    }

    /// Builds the damping family over the PWM range, once.
    fn ensure_family(&mut self) {
        if self.family.is_none() {
            let (lo, hi) = self.controller.c_range();
            let dt = self.cfg.sim.dt;
            let plant = &self.plant;
            let mut exact = |c: f64| {
                let sys = plant.mode_system(Mode::Free, c);
                kernel_cols(&expm1(&sys.abar, dt), &sys)
            };
            self.family = Some(DampingFamily::new(lo, hi, &mut exact));
        }
    }

    /// Fills `chunk` with the levels of the duty slots from `first` on, from the damping family
    /// (built on first use); false when the family does not converge for this configuration.
    /// The kernel is taken at c_s clamped to the family's range (the commanded levels lie in it;
    /// the clamp only guards rounding); slot 0 and slots past the last are never commanded.
    pub(crate) fn family_chunk(&mut self, first: usize, chunk: &mut LevelChunk) -> bool {
        self.ensure_family();
        let Some(Some(family)) = &self.family else {
            return false;
        };
        let (lo, hi) = self.controller.c_range();
        let mut c = [lo; crate::semiactive::CHUNK];
        for (l, cl) in c.iter_mut().enumerate() {
            let slot = first + l;
            if slot == 0 || slot >= self.slots {
                continue;
            }
            let (c_s, r_d, duty) = self.slot_c_s(slot);
            *cl = c_s.clamp(lo, hi);
            chunk.c_s[l] = c_s;
            chunk.duty[l] = duty;
            chunk.share[l] =
                hvrs_model::config::Absorber::recoverable_share(r_d, self.cfg.absorber.r_m);
        }
        family.eval8_dispatched(&c, &mut chunk.cols);
        true
    }

    fn stored(&mut self, x: &State, mode: Mode, slot: usize) -> f64 {
        let z = augment(x, 0.0);
        let e = self.entry(mode, slot);
        (z.transpose() * e.sys.energy.stored * z)[(0, 0)]
    }

    /// Resolves what must happen at an instant: an impact when the node meets a stop moving
    /// outward, a release when the contact force would have to pull. Returns switches made.
    pub(crate) fn settle(
        &mut self,
        x: &mut State,
        mode: &mut Mode,
        slot: usize,
        w: f64,
        acc: &mut Accumulator,
    ) -> Result<u32, SimError> {
        let mut count = 0;
        'outer: for _ in 0..8 {
            let z = augment(x, w);
            let e = self.entry(*mode, slot);
            for ev in &e.sys.events {
                let g = ev.row.dot(&z);
                if g < 0.0 {
                    continue;
                }
                // Only on or past the switching surface is the rate needed.
                let gdot = ev.row.dot(&(e.sys.abar * z));
                let fire = if ev.impact {
                    gdot > 0.0
                } else {
                    g > 0.0 || gdot > 0.0
                };
                if fire {
                    let (next, impact, mass) = (ev.next, ev.impact, e.sys.mass);
                    self.switch(x, next, impact, &mass, acc);
                    *mode = next;
                    count += 1;
                    continue 'outer;
                }
            }
            return Ok(count);
        }
        Ok(count)
    }

    /// Applies a mode switch at the current state: plastic impact through the coupled mass
    /// matrix when entering a rigid lock (momentum conserved, sprung mass jumps via the inerter).
    fn switch(&self, x: &mut State, next: Mode, impact: bool, mass: &Mat3, acc: &mut Accumulator) {
        if impact {
            let (v2, p, loss) = plastic_impact(mass, &Vector3::new(x[VS], x[VH], x[VU]));
            x[VS] = v2[0];
            x[VH] = v2[1];
            x[VU] = v2[2];
            acc.impacts += 1;
            acc.impulse += p.abs();
            acc.impact_energy += loss;
        }
        self.snap(x, next);
    }

    /// Keeps a locked node exactly on its stop.
    #[inline]
    pub(crate) fn snap(&self, x: &mut State, mode: Mode) {
        if matches!(mode, Mode::LockedUpper | Mode::LockedLower) {
            x[VH] = x[VU];
            x[ZH] = x[ZU] + mode.side() * self.plant.l_h;
        }
    }

    /// Advances one step in which an event fires, by segments: the in-step series of the current
    /// mode gives each event function as a polynomial in τ, the earliest upward crossing is the
    /// event (to rounding of τ), the switch is applied there and the rest of the step continues
    /// in the new mode. Needs [`Engine::series_ready`] for this slot.
    pub(crate) fn advance_series(
        &mut self,
        x: &mut State,
        mode: &mut Mode,
        slot: usize,
        w: f64,
        t: f64,
        acc: &mut Accumulator,
    ) -> Result<u32, SimError> {
        let dt = self.cfg.sim.dt;
        let mut tau = 0.0;
        let mut events = 0u32;
        loop {
            let h = dt - tau;
            let z = augment(x, w);
            let e = self.entry(*mode, slot);
            let Some(Some(flow)) = &e.flow else {
                return Err(SimError::Internal(
                    "event series used before it was built".into(),
                ));
            };
            let seg = flow.segment(&z);
            let mut first: Option<(f64, hvrs_model::plant::Event)> = None;
            for ev in &e.sys.events {
                if let Some(te) = seg.event_poly(&ev.row, w).first_crossing(h) {
                    if first.is_none_or(|(t0, _)| te < t0) {
                        first = Some((te, *ev));
                    }
                }
            }
            let mass = e.sys.mass;
            let Some((mut te, ev)) = first else {
                *x = seg.state(h);
                self.snap(x, *mode);
                return Ok(events);
            };
            *x = seg.state(te);
            // The switch happens on the far side of the surface, as the state gives it (not
            // only the polynomial): otherwise the new mode would see its own exit event at
            // once and switch back, over and over.
            let mut nudge = f64::EPSILON * h;
            while ev.row.dot(&augment(x, w)) <= 0.0 && te < h {
                te = (te + nudge).min(h);
                nudge *= 2.0;
                *x = seg.state(te);
            }
            self.snap(x, *mode);
            self.switch(x, ev.next, ev.impact, &mass, acc);
            *mode = ev.next;
            events += 1 + self.settle(x, mode, slot, w, acc)?;
            tau += te;
            if events > MAX_EVENTS_PER_STEP {
                return Err(SimError::Chatter {
                    t: t + tau,
                    count: events,
                });
            }
            if tau >= dt {
                return Ok(events);
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn advance(
        &mut self,
        x: &mut State,
        mode: &mut Mode,
        slot: usize,
        w: f64,
        t: f64,
        acc: &mut Accumulator,
        mut audit: Option<&mut EnergyAudit>,
    ) -> Result<u32, SimError> {
        let total: u64 = 1 << LEVELS;
        let dt = self.cfg.sim.dt;
        let mut p = 0u64;
        let mut refine = 0u32;
        let mut events = 0u32;
        while p < total {
            let align = if p == 0 {
                0
            } else {
                LEVELS - p.trailing_zeros()
            };
            let lvl = align.max(refine);
            let chunk = total >> lvl;
            let z = augment(x, w);
            let e = self.with_table(*mode, slot);
            let xn = *x + e.table[lvl as usize] * z;
            let fired = if e.sys.events.is_empty() {
                None
            } else {
                let zn = augment(&xn, w);
                // An impact needs the node moving outward: a release leaves s on the stop to
                // rounding, and that alone must not count as a new contact.
                e.sys
                    .events
                    .iter()
                    .find(|ev| {
                        ev.row.dot(&zn) > 0.0
                            && (!ev.impact || ev.row.dot(&(e.sys.abar * zn)) > 0.0)
                    })
                    .copied()
            };
            if fired.is_some() && lvl < LEVELS {
                refine = lvl + 1;
                continue;
            }
            if let Some(a) = audit.as_deref_mut() {
                let wt = &e.energy[lvl as usize];
                a.road_work += (z.transpose() * wt[0] * z)[(0, 0)];
                a.dissipated += (z.transpose() * wt[1] * z)[(0, 0)];
                a.damper += (z.transpose() * wt[2] * z)[(0, 0)];
            }
            let mass = e.sys.mass;
            *x = xn;
            self.snap(x, *mode);
            p += chunk;
            if let Some(ev) = fired {
                self.switch(x, ev.next, ev.impact, &mass, acc);
                *mode = ev.next;
                events += 1 + self.settle(x, mode, slot, w, acc)?;
                refine = 0;
                if events > MAX_EVENTS_PER_STEP {
                    return Err(SimError::Chatter {
                        t: t + dt * p as f64 / total as f64,
                        count: events,
                    });
                }
            }
        }
        Ok(events)
    }
}

/// Kernel columns of a mode: top rows of the full step Φ(dt) − I (zero for RK4's T₄ − I as
/// given) and the output rows z̈_s, F_d, F_r over z.
fn kernel_cols(full_step: &Mat9, sys: &ModeSystem) -> Cols<f64> {
    let mut cols: Cols<f64> = [[0.0; KR]; 9];
    for (j, col) in cols.iter_mut().enumerate() {
        for r in 0..7 {
            col[r] = full_step[(r, j)];
        }
        col[7] = sys.body_acc[j];
        col[8] = sys.tyre_load[j];
        col[9] = sys.inertial_force[j];
    }
    cols
}

crate::simd_dispatch! {
    fn run_dispatched(engine: &mut Engine, road: &mut dyn RoadSource, recorder: Option<Recorder<'_>>, decimate: u64) -> Result<RunReport, SimError> => Engine::run_impl
}

/// Plastic impact of the node on its stop (SPEC §2): the impulse P along J = (0, 1, −1) that
/// stops the relative velocity, through the full inerter-coupled mass matrix, so the sprung mass
/// jumps too. Returns (velocities after, impulse P in N·s, kinetic energy lost in J).
pub fn plastic_impact(mass: &Mat3, v: &Vector3<f64>) -> (Vector3<f64>, f64, f64) {
    let j = Vector3::new(0.0, 1.0, -1.0);
    let minv = mass.try_inverse().unwrap_or_else(Mat3::identity);
    let mj = minv * j;
    let jmj = j.dot(&mj);
    let jv = j.dot(v);
    let p = -jv / jmj;
    (v + mj * p, p, 0.5 * jv * jv / jmj)
}

/// Convenience: validate-free run of a configuration on its own road.
pub fn simulate(cfg: &Config) -> Result<RunReport, SimError> {
    let mut engine = Engine::new(cfg)?;
    let mut road = hvrs_model::road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
    engine.run(road.as_mut(), None, 1)
}

/// A road source over a precomputed slice of inputs (shared noise in sweeps).
pub struct SliceRoad<'a> {
    inputs: &'a [f64],
    z0: f64,
    n: usize,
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
        let w = self.inputs.get(self.n).copied().unwrap_or(0.0);
        self.n += 1;
        w
    }
}
