//! One row per configuration: validated, run in the time domain (batched where linear) and/or
//! solved exactly for its stationary RMS. A configuration that is invalid, refused or diverges
//! is a row with a status and a reason; the sweep carries on.

use std::ops::Range;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use hvrs_integrator::batch::{run_batch, LANES};
use hvrs_integrator::lyapunov::stationary_rms;
use hvrs_integrator::{Engine, LinearKernel, Metrics, SimError, SliceRoad, WkBasis};
use hvrs_model::config::{Config, Method, RoadSpec};
use hvrs_model::road;

use crate::spec::{Analysis, Sweep};
use crate::status::Status;

/// A configuration's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Stable index in the sweep.
    pub index: u64,
    /// `ok`, or why not.
    pub status: Status,
    /// Time-domain metrics.
    pub time: Option<Metrics>,
    /// Exact stationary RMS of the linear system (the metrics flagged `STAT`).
    pub stationary: Option<Metrics>,
    /// Main frequencies, peaks and crossings with the reference ([`crate::freqsum::FREQ_COLUMNS`]).
    pub freq: Option<[f64; 7]>,
}

/// The baseline's road inputs, shared by every configuration with the same road (paired runs).
pub struct SharedRoad {
    spec: RoadSpec,
    dt: f64,
    steps: u64,
    inputs: Vec<f64>,
    z0: f64,
    /// The W_k filter's unit responses to this road, per method (exact, RK4), made on first
    /// use; None where too long to keep (batches then make their own).
    basis: [OnceLock<Option<WkBasis>>; 2],
}

impl SharedRoad {
    /// Generates the inputs of a configuration's road.
    pub fn new(cfg: &Config) -> Result<SharedRoad, hvrs_model::ModelError> {
        hvrs_model::limits::check_buffer(
            "sim.t_end",
            &hvrs_model::fmt::num(cfg.sim.dt * cfg.sim.steps as f64),
            "the road a sweep shares",
            cfg.sim.steps,
            8,
            "shorten sim.t_end or take a larger sim.dt",
        )?;
        let mut src = road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
        let z0 = src.initial_height();
        let inputs = (0..cfg.sim.steps).map(|_| src.next_input()).collect();
        Ok(SharedRoad {
            spec: cfg.road.clone(),
            dt: cfg.sim.dt,
            steps: cfg.sim.steps,
            inputs,
            z0,
            basis: [OnceLock::new(), OnceLock::new()],
        })
    }

    /// The road's W_k unit responses for `method` (with the free ones when it starts off zero).
    pub fn basis(&self, method: Method) -> Option<&WkBasis> {
        let slot = match method {
            Method::Exact => 0,
            Method::Rk4 => 1,
        };
        self.basis[slot]
            .get_or_init(|| WkBasis::new(&self.inputs, self.dt, method, self.z0 != 0.0))
            .as_ref()
    }

    /// The bases a batch of `kernels` may use.
    pub fn bases_for(&self, kernels: &[LinearKernel]) -> Vec<&WkBasis> {
        let mut out = Vec::new();
        for m in [Method::Exact, Method::Rk4] {
            if kernels.iter().any(|k| k.method == m && k.wk.is_some()) {
                out.extend(self.basis(m));
            }
        }
        out
    }

    /// The held inputs and the initial road height.
    pub fn inputs(&self) -> (&[f64], f64) {
        (&self.inputs, self.z0)
    }

    fn fits(&self, cfg: &Config) -> bool {
        self.spec == cfg.road
            && self.dt.to_bits() == cfg.sim.dt.to_bits()
            && self.steps == cfg.sim.steps
    }
}

/// Runs one configuration in the time domain on its own (or the shared) road.
pub fn run_single(cfg: &Config, shared: Option<&SharedRoad>) -> Result<Metrics, SimError> {
    let mut engine = Engine::new(cfg)?;
    match shared.filter(|s| s.fits(cfg)) {
        Some(s) => Ok(engine
            .run(&mut SliceRoad::new(&s.inputs, s.z0), None, 1)?
            .metrics),
        None => {
            let mut src = road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
            Ok(engine.run(src.as_mut(), None, 1)?.metrics)
        }
    }
}

/// Computes the rows of `range`, in index order.
pub fn compute_rows(sweep: &Sweep, shared: Option<&SharedRoad>, range: Range<u64>) -> Vec<Row> {
    let mut rows = Vec::with_capacity((range.end - range.start) as usize);
    compute_rows_into(sweep, shared, range, &AtomicBool::new(false), &mut |r| {
        rows.push(r)
    });
    rows.sort_by_key(|r| r.index);
    rows
}

/// Computes the rows of `range`, handing each to `emit` as soon as it is finished (batched rows
/// finish together, so the order is not the index order); stops between batches once `cancel`
/// is set.
pub fn compute_rows_into(
    sweep: &Sweep,
    shared: Option<&SharedRoad>,
    range: Range<u64>,
    cancel: &AtomicBool,
    emit: &mut dyn FnMut(Row),
) {
    let time = matches!(sweep.analysis, Analysis::Time | Analysis::Both);
    let grid = crate::freqsum::grid();
    // A semi-active reference has no response to cross: its rows' crossings stay empty.
    let reference_acc = match (sweep.frequencies, Config::from_raw(&sweep.reference)) {
        (true, Ok(r)) => crate::freqsum::body_acc(&r, &grid),
        _ => None,
    };
    let mut batches = Batches::default();
    for index in range {
        let (mut row, cfg) = analyse(sweep, index, &grid, reference_acc.as_deref());
        if let (Some(cfg), true) = (cfg, time) {
            match Engine::new(&cfg) {
                Err(e) => row.status = Status::from(&e),
                Ok(engine) => match batches.queue(row, engine, &cfg, shared) {
                    None => continue,
                    Some(r) => {
                        row = r;
                        match run_single(&cfg, shared) {
                            Ok(m) => row.time = Some(m),
                            Err(e) => row.status = Status::from(&e),
                        }
                    }
                },
            }
        }
        emit(row);
    }
    if let Some(s) = shared {
        batches.run(s, cancel, emit);
    }
}

/// A configuration's row with every analysis but the time-domain run (validation, frequency
/// summary, stationary RMS), and its configuration when it is valid.
fn analyse(
    sweep: &Sweep,
    index: u64,
    grid: &[f64],
    reference_acc: Option<&[f64]>,
) -> (Row, Option<Config>) {
    let time = matches!(sweep.analysis, Analysis::Time | Analysis::Both);
    let stat = matches!(sweep.analysis, Analysis::Stationary | Analysis::Both);
    let mut row = Row {
        index,
        status: Status::Ok,
        time: None,
        stationary: None,
        freq: None,
    };
    let cfg = match sweep.config_at(index) {
        Ok(c) => c,
        Err(e) => {
            row.status = Status::Invalid(e.to_string().replace('\n', " "));
            return (row, None);
        }
    };
    if sweep.frequencies {
        // A semi-active row has no frequency summary: its cells stay empty, as its stationary
        // ones do.
        row.freq = crate::freqsum::body_acc(&cfg, grid)
            .map(|acc| crate::freqsum::summary(grid, &acc, reference_acc));
    }
    if stat {
        match stationary_rms(&cfg) {
            Ok(s) => row.stationary = Some(s),
            // With time-domain runs too, a road without stationary statistics (a sine, a
            // profile) leaves the stationary cells empty; a system without them says so.
            Err(e @ (SimError::Unstable { .. } | SimError::IllConditioned { .. })) => {
                row.status = Status::from(&e)
            }
            Err(e) if !time => row.status = Status::from(&e),
            Err(_) => {}
        }
    }
    (row, Some(cfg))
}

/// What stroke-limited lanes of one batch must share: (damper lower end, HVRS layout, warm-up).
type LaneKey = (usize, bool, u64);

/// Configurations waiting to run together on the shared road, each with its row (by position
/// in `rows`); a finished batch hands its rows out at once.
#[derive(Default)]
struct Batches {
    rows: Vec<Option<Row>>,
    /// Linear passive configurations: (position, kernel, warm-up steps, dt).
    linear: Vec<(usize, LinearKernel, u64, f64)>,
    /// Stroke-limited passive configurations.
    stops: Vec<(usize, LaneKey, Engine)>,
    /// Semi-active configurations without stops, run in interleaved groups.
    pwm: Vec<(usize, Engine)>,
}

impl Batches {
    /// Queues a configuration that can run batched on the shared road; gives the row back
    /// when it cannot (it then runs alone).
    fn queue(
        &mut self,
        row: Row,
        mut engine: Engine,
        cfg: &Config,
        shared: Option<&SharedRoad>,
    ) -> Option<Row> {
        if !shared.is_some_and(|s| s.fits(cfg)) {
            return Some(row);
        }
        let pos = self.rows.len();
        if engine.pwm_groupable() {
            self.pwm.push((pos, engine));
        } else if engine.stops_batchable() {
            let p = engine.plant();
            let key = (p.damper_lower_end(), p.has_node(), cfg.sim.warmup_steps);
            self.stops.push((pos, key, engine));
        } else if let Some(k) = engine.linear_kernel() {
            self.linear.push((pos, k, cfg.sim.warmup_steps, cfg.sim.dt));
        } else {
            return Some(row);
        }
        self.rows.push(Some(row));
        None
    }

    /// Sets a queued row's time-domain result and hands the row out.
    fn settle(&mut self, pos: usize, result: Result<Metrics, SimError>, emit: &mut dyn FnMut(Row)) {
        if let Some(mut r) = self.rows[pos].take() {
            match result {
                Ok(m) => r.time = Some(m),
                Err(e) => r.status = Status::from(&e),
            }
            emit(r);
        }
    }

    /// Runs every queued batch (until `cancel`).
    fn run(mut self, s: &SharedRoad, cancel: &AtomicBool, emit: &mut dyn FnMut(Row)) {
        let go = || !cancel.load(Ordering::Relaxed);
        // The shared road fixes the step count, so any configurations group together.
        let pwm = std::mem::take(&mut self.pwm);
        let mut queue = pwm.into_iter().peekable();
        while queue.peek().is_some() && go() {
            let (at, mut engines): (Vec<usize>, Vec<Engine>) = queue
                .by_ref()
                .take(hvrs_integrator::semiactive::GROUP)
                .unzip();
            let results = hvrs_integrator::semiactive::run_group(&mut engines, &s.inputs, s.z0);
            for (pos, res) in at.into_iter().zip(results) {
                self.settle(pos, res, emit);
            }
        }
        let mut stops = std::mem::take(&mut self.stops);
        stops.sort_by_key(|(pos, key, _)| (*key, *pos));
        let mut queue = stops.into_iter().peekable();
        while let Some((pos, key, engine)) = queue.next().filter(|_| go()) {
            let (mut at, mut engines) = (vec![pos], vec![engine]);
            while engines.len() < hvrs_integrator::stops::LANES {
                let Some((p, _, e)) = queue.next_if(|n| n.1 == key) else {
                    break;
                };
                at.push(p);
                engines.push(e);
            }
            let method = engines[0].config().sim.method;
            let bases: Vec<&WkBasis> = s.basis(method).into_iter().collect();
            let results = hvrs_integrator::stops::run_batch(&mut engines, &s.inputs, s.z0, &bases);
            for (pos, res) in at.into_iter().zip(results) {
                self.settle(pos, res, emit);
            }
        }
        // Linear batches share the damper layout and the warm-up.
        let mut linear = std::mem::take(&mut self.linear);
        linear.sort_by_key(|(pos, k, warm, _)| (k.lower, *warm, *pos));
        for group in linear.chunk_by(|a, b| a.1.lower == b.1.lower && a.2 == b.2) {
            for part in group.chunks(LANES).filter(|_| go()) {
                let kernels: Vec<LinearKernel> = part.iter().map(|p| p.1).collect();
                let bases = s.bases_for(&kernels);
                let results = run_batch(&kernels, &s.inputs, s.z0, part[0].2, part[0].3, &bases);
                for ((pos, _, _, _), res) in part.iter().zip(results) {
                    let t = s.dt * s.steps as f64;
                    let res = res.map(|(m, _)| m).ok_or(SimError::Diverged { t });
                    self.settle(*pos, res, emit);
                }
            }
        }
    }
}

/// The reference configuration's metrics (time and stationary), for the relative changes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Time-domain metrics.
    pub time: Option<Metrics>,
    /// Stationary RMS.
    pub stationary: Option<Metrics>,
}

/// Computes the reference row of a sweep.
pub fn reference(sweep: &Sweep, shared: Option<&SharedRoad>) -> Result<Reference, SimError> {
    let cfg = Config::from_raw(&sweep.reference)?;
    let time = matches!(sweep.analysis, Analysis::Time | Analysis::Both);
    let stat = matches!(sweep.analysis, Analysis::Stationary | Analysis::Both);
    Ok(Reference {
        time: if time {
            Some(run_single(&cfg, shared)?)
        } else {
            None
        },
        stationary: if stat {
            stationary_rms(&cfg).ok()
        } else {
            None
        },
    })
}
