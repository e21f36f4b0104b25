//! The kernels of a configuration's linear modes, built lazily and kept: per mode and duty slot
//! the step Φ(dt) − I with the output rows (the kernel a step multiplies by), its event rows,
//! the dyadic bisection table and the in-step series for event location when an event first
//! needs them, and the energy-audit quadratures; for semi-active runs without stops, the
//! damping family the duty levels are evaluated from.

use std::sync::Arc;

use hvrs_model::config::{Absorber, Config, Method, SimSpec};
use hvrs_model::control::Controller;
use hvrs_model::plant::{Mat9, Mode, ModeSystem, Plant, State};

use crate::comfort::{WkDamping, WkLevel, WkMode};
use crate::damping::DampingFamily;
use crate::events::check_level;
use crate::flow::{Flow, SAMPLE_LEVEL};
use crate::kernel::{Cols, KR};
use crate::levels::{LevelChunk, LevelTable, CHUNK};
use crate::propagator::{
    augment, dyadic_expm1, dyadic_quadrature, dyadic_rk4, expm1, rk4_matrix, tops, Top,
};
use crate::stability::ringing;

/// Event rows over z = (x, w, 1) with their impact flags.
pub(crate) type EventRows = Arc<[([f64; 9], bool)]>;

/// One mode at one duty slot.
pub(crate) struct ModeEntry {
    pub(crate) sys: ModeSystem,
    /// Step tables, top rows of Φ(dt/2^j) − I (exact) or T₄(Ā dt/2^j) − I (RK4).
    pub(crate) table: Vec<Top>,
    /// Kernel columns: full exact step (zero for RK4) and outputs (z̈_s, F_d, F_r, r·z).
    pub(crate) cols: Arc<Cols<f64>>,
    /// The W_k filter's X in this mode (zero when the comfort metrics are off).
    pub(crate) wk: Arc<WkMode>,
    /// Event rows, shared with the step loops.
    pub(crate) event_rows: EventRows,
    /// Audit: W tables for road power, dissipation, damper power.
    pub(crate) energy: Vec<[Mat9; 3]>,
    /// R_d/(R_d+R_m) of this damping setting (recoverable share).
    pub(crate) share: f64,
    pub(crate) duty: f64,
    /// The in-step series for event location: None until first needed, then Some(None) when
    /// it does not converge for this mode (the dyadic bisection is used instead).
    pub(crate) flow: Option<Option<Flow>>,
    /// Events are checked every dt/2^check_level ([`check_level`]): 0 when the step's end
    /// alone is enough (no events, or an oscillation slow against the step).
    pub(crate) check_level: u32,
}

/// The current mode's kernel and event rows, kept in a step loop's locals.
pub(crate) struct Current {
    pub(crate) mode: Mode,
    pub(crate) slot: usize,
    pub(crate) cols: Arc<Cols<f64>>,
    pub(crate) wk: Arc<WkMode>,
    pub(crate) events: EventRows,
    pub(crate) c_s: f64,
    pub(crate) share: f64,
    pub(crate) duty: f64,
    /// The step's end alone cannot be checked for events: the mode rings too fast for it
    /// ([`ModeEntry::check_level`] > 0), so every step goes through the event path.
    pub(crate) checked_within: bool,
}

/// The mode kernels of one configuration.
pub(crate) struct ModeCache {
    pub(crate) plant: Plant,
    pub(crate) controller: Controller,
    absorber: Absorber,
    sim: SimSpec,
    /// Duty slots: 0 is the passive setting, k + 1 the PWM level k.
    slots: usize,
    cache: Vec<Option<Box<ModeEntry>>>,
    /// The kernel over c_s in [c_min, c_max]: None until first needed, Some(None) if it does
    /// not converge (each level is then built exactly).
    family: Option<Option<DampingFamily>>,
    /// Per duty slot: whether every mode has a converged in-step series (None: not yet known).
    series: Vec<Option<bool>>,
    /// Per duty slot, from the family, built on first use.
    pub(crate) levels: LevelTable,
    /// Set when a W_k filter pole met an eigenvalue of some mode (X does not exist there).
    pub(crate) wk_failed: bool,
    /// X over the PWM range, with the family.
    pub(crate) wk_damping: Option<WkDamping>,
}

impl ModeCache {
    /// An empty cache for a validated configuration.
    pub(crate) fn new(cfg: &Config) -> ModeCache {
        let plant = Plant::new(cfg);
        let controller = Controller::new(cfg.control, cfg.absorber);
        let slots = if controller.is_active() {
            controller.levels() as usize + 2
        } else {
            1
        };
        ModeCache {
            plant,
            controller,
            absorber: cfg.absorber,
            sim: cfg.sim,
            slots,
            cache: (0..Mode::COUNT).map(|_| None).collect(),
            family: None,
            series: vec![None; slots],
            levels: LevelTable::new(slots),
            wk_failed: false,
            wk_damping: None,
        }
    }

    /// The passive setting's X in the family's rank-one form (a semi-active run on family
    /// levels starts from it).
    pub(crate) fn passive_level(&self) -> Option<crate::comfort::WkLevel> {
        let fam = self.wk_damping.as_ref()?;
        Some(fam.phi(self.slot_setting(0).0))
    }

    /// True when the run keeps the energy audit.
    pub(crate) fn audit(&self) -> bool {
        self.sim.energy_audit
    }

    /// True when the run takes the comfort metrics (the W_k filter states).
    pub(crate) fn comfort(&self) -> bool {
        self.sim.comfort
    }

    /// X of a mode system (zero with the comfort metrics off; zero and `wk_failed` set where
    /// it does not exist).
    fn wk_mode(&mut self, sys: &ModeSystem) -> WkMode {
        if !self.sim.comfort {
            return WkMode::ZERO;
        }
        match WkMode::new(&sys.abar, &sys.body_acc, &crate::comfort::filter()) {
            Some(x) => x,
            None => {
                self.wk_failed = true;
                WkMode::ZERO
            }
        }
    }

    /// (c_s in N·s/m, R_d in Ω, duty) of a duty slot.
    pub(crate) fn slot_setting(&self, slot: usize) -> (f64, f64, f64) {
        let a = &self.absorber;
        if slot == 0 {
            let r_d = a.r_d();
            let duty = if r_d.is_finite() && r_d > 0.0 {
                a.r_r / r_d
            } else {
                0.0
            };
            (a.c_s(), r_d, duty)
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

    /// Where a (mode, slot) entry lives: slot-major, so that a run that only ever uses slot 0
    /// (a semi-active run on the damping family's levels) holds one slot's entries, not a
    /// thousand.
    fn index(&self, mode: Mode, slot: usize) -> usize {
        slot * Mode::COUNT + mode.index()
    }

    /// The entry of a mode at a duty slot, built on first use (full step only; the bisection
    /// levels come with [`ModeCache::with_table`]).
    #[inline]
    pub(crate) fn entry(&mut self, mode: Mode, slot: usize) -> &ModeEntry {
        let idx = self.index(mode, slot);
        if self.cache.get(idx).is_none_or(|e| e.is_none()) {
            self.insert(idx, mode, slot);
        }
        self.cache[idx].as_deref().expect("entry just built")
    }

    /// Builds the entry at `idx` (first use only: kept out of the lookup every event makes).
    #[cold]
    #[inline(never)]
    fn insert(&mut self, idx: usize, mode: Mode, slot: usize) {
        if idx >= self.cache.len() {
            self.cache.resize_with(idx + 1, || None);
        }
        let e = self.build(mode, slot);
        self.cache[idx] = Some(Box::new(e));
    }

    fn build(&mut self, mode: Mode, slot: usize) -> ModeEntry {
        let (c_s, r_d, duty) = self.slot_setting(slot);
        let sys = self.plant.mode_system(mode, c_s);
        let dt = self.sim.dt;
        let audit = self.sim.energy_audit;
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
        let full_step = match self.sim.method {
            Method::Exact => expm1(&sys.abar, dt),
            Method::Rk4 => rk4_matrix(&sys.abar, dt),
        };
        let table = match (audit, self.sim.method) {
            (true, Method::Exact) => tops(&e),
            (true, Method::Rk4) => tops(&dyadic_rk4(&sys.abar, dt)),
            (false, _) => Vec::new(),
        };
        let wk = self.wk_mode(&sys);
        let cols = Arc::new(kernel_cols(&full_step, &sys, &wk));
        let event_rows = sys
            .events
            .iter()
            .map(|ev| (ev.row.into(), ev.impact))
            .collect();
        let check_level = if sys.events.is_empty() {
            0
        } else {
            check_level(ringing(&self.plant.matrix_form(mode, c_s)), dt)
        };
        ModeEntry {
            sys,
            table,
            cols,
            wk: Arc::new(wk),
            event_rows,
            energy,
            share: Absorber::recoverable_share(r_d, self.absorber.r_m),
            duty,
            flow: None,
            check_level,
        }
    }

    /// The entry with its bisection levels, built on first use: level 0 is the full step the
    /// kernel takes (same bits), levels 1.. halve it down to dt/2^LEVELS.
    pub(crate) fn with_table(&mut self, mode: Mode, slot: usize) -> &ModeEntry {
        let idx = self.index(mode, slot);
        self.entry(mode, slot);
        let (dt, method) = (self.sim.dt, self.sim.method);
        if let Some(e) = self.cache[idx].as_deref_mut() {
            if e.table.is_empty() {
                let mut levels = match method {
                    Method::Exact => tops(&dyadic_expm1(&e.sys.abar, dt)),
                    Method::Rk4 => tops(&dyadic_rk4(&e.sys.abar, dt)),
                };
                levels[0] = full_top(&e.cols);
                e.table = levels;
            }
        }
        self.cache[idx].as_deref().expect("entry just built")
    }

    /// True when every mode of this duty slot has a converged in-step series (built here on
    /// first use from the exact step), so events can be located by the series.
    pub(crate) fn series_ready(&mut self, slot: usize) -> bool {
        if let Some(r) = self.series[slot] {
            return r;
        }
        let dt = self.sim.dt;
        let mut ready = true;
        for mode in self.plant.modes() {
            self.entry(mode, slot);
            let idx = self.index(mode, slot);
            if let Some(e) = self.cache[idx].as_deref_mut() {
                if e.flow.is_none() {
                    e.flow = Some(Flow::new(
                        &e.sys.abar,
                        &full_top(&e.cols),
                        dt,
                        &e.sys.events,
                    ));
                }
                // The series' samples must also be close enough for the mode's oscillation.
                ready &= matches!(e.flow, Some(Some(_))) && e.check_level <= SAMPLE_LEVEL;
            }
        }
        self.series[slot] = Some(ready);
        ready
    }

    /// True when no mode of this duty slot rings too fast for its events to be checked at the
    /// step's end alone (every [`ModeEntry::check_level`] is 0).
    pub(crate) fn checked_at_step_ends(&mut self, slot: usize) -> bool {
        self.plant
            .modes()
            .into_iter()
            .all(|mode| self.entry(mode, slot).check_level == 0)
    }

    /// What a step loop needs of a mode at a duty slot (shared, not copied).
    pub(crate) fn current(&mut self, mode: Mode, slot: usize) -> Current {
        let e = self.entry(mode, slot);
        Current {
            mode,
            slot,
            cols: e.cols.clone(),
            wk: e.wk.clone(),
            events: e.event_rows.clone(),
            c_s: e.sys.c_s,
            share: e.share,
            duty: e.duty,
            checked_within: e.check_level > 0,
        }
    }

    /// Builds the damping family over the PWM range, once; true when it converged.
    pub(crate) fn family_ready(&mut self) -> bool {
        if self.family.is_none() {
            let (lo, hi) = self.controller.c_range();
            let dt = self.sim.dt;
            let comfort = self.sim.comfort;
            let plant = &self.plant;
            let filter = crate::comfort::filter();
            let mut exact = |c: f64| {
                let sys = plant.mode_system(Mode::Free, c);
                kernel_cols(&expm1(&sys.abar, dt), &sys, &WkMode::ZERO)
                    .iter()
                    .flatten()
                    .copied()
                    .collect()
            };
            self.family = Some(DampingFamily::new(lo, hi, &mut exact));
            if comfort {
                let (s0, s1) = (
                    plant.mode_system(Mode::Free, lo),
                    plant.mode_system(Mode::Free, hi),
                );
                self.wk_damping = WkDamping::new(
                    (lo, &s0.abar, &s0.body_acc),
                    (hi, &s1.abar, &s1.body_acc),
                    &filter,
                );
                self.wk_failed |= self.wk_damping.is_none();
            }
        }
        matches!(self.family, Some(Some(_)))
    }

    /// Fills `chunk` with the levels of the duty slots from `first` on, from the damping family
    /// (built on first use); false when the family does not converge for this configuration.
    /// The kernel is taken at c_s clamped to the family's range (the commanded levels lie in it;
    /// the clamp only guards rounding); slot 0 and slots past the last are never commanded.
    pub(crate) fn family_chunk(&mut self, first: usize, chunk: &mut LevelChunk) -> bool {
        if !self.family_ready() {
            return false;
        }
        let (lo, hi) = self.controller.c_range();
        let mut c = [lo; CHUNK];
        // Every field of the chunk is written (a recycled chunk holds stale levels).
        for (l, cl) in c.iter_mut().enumerate() {
            let slot = first + l;
            let level = &mut chunk.slots[l];
            if slot == 0 || slot >= self.slots {
                level.c_s = 0.0;
                level.duty = 0.0;
                level.share = 0.0;
                continue;
            }
            let (c_s, r_d, duty) = self.slot_setting(slot);
            *cl = c_s.clamp(lo, hi);
            level.c_s = c_s;
            level.duty = duty;
            level.share = Absorber::recoverable_share(r_d, self.absorber.r_m);
        }
        match &self.family {
            Some(Some(family)) => {
                // The family's entries are a kernel's columns in order: the eight kernels side
                // by side, then each into its slot's lines.
                if family.len() != 9 * KR {
                    return false;
                }
                // The eight kernels straight into their slots' columns.
                family.eval8_dispatched(
                    &c,
                    &mut chunk.slots.each_mut().map(|s| s.cols.as_flattened_mut()),
                );
                let filter = crate::comfort::filter();
                // X at the same clamped damping as the kernel, exactly (not interpolated): the
                // eight levels' factors, then their W_k rows side by side.
                let wk = self.wk_damping.as_ref().map(|wk| {
                    let levels = c.map(|cl| wk.phi(cl));
                    (levels, wk.output_rows8(&levels, &filter))
                });
                for l in 0..CHUNK {
                    let slot_level = &mut chunk.slots[l];
                    let cols = &mut slot_level.cols;
                    match &wk {
                        Some((levels, rows)) => {
                            for (j, col) in cols.iter_mut().enumerate() {
                                col[10] = rows[l][j];
                            }
                            slot_level.wk = levels[l];
                        }
                        None => slot_level.wk = WkLevel::ZERO,
                    }
                }
                true
            }
            _ => false,
        }
    }

    /// Stored energy zᵀ S z of a state in a mode, J.
    pub(crate) fn stored(&mut self, x: &State, mode: Mode, slot: usize) -> f64 {
        let z = augment(x, 0.0);
        let e = self.entry(mode, slot);
        (z.transpose() * e.sys.energy.stored * z)[(0, 0)]
    }
}

/// The top rows of the full step a kernel's columns hold.
fn full_top(cols: &Cols<f64>) -> Top {
    let mut full = Top::zeros();
    for j in 0..9 {
        for r in 0..7 {
            full[(r, j)] = cols[j][r];
        }
    }
    full
}

/// Kernel columns of a mode: top rows of the full step Φ(dt) − I (or RK4's T₄ − I) and the
/// output rows z̈_s, F_d, F_r and the W_k row r = C X over z.
pub(crate) fn kernel_cols(full_step: &Mat9, sys: &ModeSystem, wk: &WkMode) -> Cols<f64> {
    let r = wk.output_row(&crate::comfort::filter());
    let mut cols: Cols<f64> = [[0.0; KR]; 9];
    for (j, col) in cols.iter_mut().enumerate() {
        for r in 0..7 {
            col[r] = full_step[(r, j)];
        }
        col[7] = sys.body_acc[j];
        col[8] = sys.tyre_load[j];
        col[9] = sys.inertial_force[j];
        col[10] = r[j];
    }
    cols
}
