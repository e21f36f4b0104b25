//! One row per configuration: validated, run in the time domain (batched where linear) and/or
//! solved exactly for its stationary RMS. A configuration that is invalid, refused or diverges
//! is a row with a status and a reason; the sweep carries on.

use std::ops::Range;

use hvrs_integrator::lyapunov::{stationary_rms, StationaryRms};
use hvrs_integrator::{Engine, LinearKernel, Metrics, SimError, SliceRoad};
use hvrs_model::config::{Config, RoadSpec};
use hvrs_model::road;

use crate::batch::{run_batch, LANES};
use crate::spec::{Analysis, Sweep};

/// A configuration's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Stable index in the sweep.
    pub index: u64,
    /// `ok`, or `invalid: …`, `refused: …`, `diverged: …`, `failed: …`.
    pub status: String,
    /// Time-domain metrics.
    pub time: Option<Metrics>,
    /// Exact stationary RMS of the linear system.
    pub stationary: Option<StationaryRms>,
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
}

impl SharedRoad {
    /// Generates the inputs of a configuration's road.
    pub fn new(cfg: &Config) -> Result<SharedRoad, hvrs_model::ModelError> {
        let mut src = road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
        let z0 = src.initial_height();
        let inputs = (0..cfg.sim.steps).map(|_| src.next_input()).collect();
        Ok(SharedRoad {
            spec: cfg.road.clone(),
            dt: cfg.sim.dt,
            steps: cfg.sim.steps,
            inputs,
            z0,
        })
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

fn status_of(e: &SimError) -> String {
    match e {
        SimError::Model(m) => format!("invalid: {m}"),
        SimError::UnstableStep { .. } => format!("refused: {e}"),
        SimError::Diverged { .. } | SimError::Chatter { .. } => format!("diverged: {e}"),
        SimError::Output(_) | SimError::Internal(_) => format!("failed: {e}"),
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
    let time = matches!(sweep.analysis, Analysis::Time | Analysis::Both);
    let stat = matches!(sweep.analysis, Analysis::Stationary | Analysis::Both);
    let mut rows: Vec<Row> = Vec::with_capacity((range.end - range.start) as usize);
    let grid = crate::freqsum::grid();
    let reference_acc = match (sweep.frequencies, Config::from_raw(&sweep.reference)) {
        (true, Ok(r)) => Some(crate::freqsum::body_acc(&r, &grid)),
        _ => None,
    };
    // Linear passive configurations on the shared road wait here to be batched.
    let mut pending: Vec<(usize, LinearKernel, u64, f64)> = Vec::new();
    // Stroke-limited passive configurations wait to be batched too, keyed by what a batch must
    // share: (damper lower end, HVRS layout, warm-up).
    let mut stops: Vec<(usize, (usize, bool, u64), Engine)> = Vec::new();
    // Semi-active configurations without stops wait to be run in interleaved groups.
    let mut pwm: Vec<(usize, Engine)> = Vec::new();
    for index in range {
        let mut row = Row {
            index,
            status: "ok".into(),
            time: None,
            stationary: None,
            freq: None,
        };
        let cfg = match sweep.config_at(index) {
            Ok(c) => c,
            Err(e) => {
                row.status = format!("invalid: {e}");
                rows.push(row);
                continue;
            }
        };
        if let Some(r) = &reference_acc {
            row.freq = Some(crate::freqsum::summary(
                &grid,
                &crate::freqsum::body_acc(&cfg, &grid),
                r,
            ));
        }
        if stat {
            match stationary_rms(&cfg) {
                Ok(s) => row.stationary = Some(s),
                Err(e) if !time => row.status = status_of(&e),
                Err(_) => {}
            }
        }
        if time {
            match Engine::new(&cfg) {
                Err(e) => row.status = status_of(&e),
                Ok(mut engine) => {
                    let batchable = shared.filter(|s| s.fits(&cfg)).is_some();
                    if batchable && engine.pwm_groupable() {
                        pwm.push((rows.len(), engine));
                        rows.push(row);
                        continue;
                    }
                    if batchable && engine.stops_batchable() {
                        let key = (
                            engine.plant().damper_lower_end(),
                            engine.plant().has_node(),
                            cfg.sim.warmup_steps,
                        );
                        stops.push((rows.len(), key, engine));
                        rows.push(row);
                        continue;
                    }
                    match engine.linear_kernel().filter(|_| batchable) {
                        Some(k) => pending.push((rows.len(), k, cfg.sim.warmup_steps, cfg.sim.dt)),
                        None => match run_single(&cfg, shared) {
                            Ok(m) => row.time = Some(m),
                            Err(e) => row.status = status_of(&e),
                        },
                    }
                }
            }
        }
        rows.push(row);
    }
    if let Some(s) = shared {
        // The shared road fixes the step count, so any configurations group together.
        let mut queue = pwm.into_iter().peekable();
        while queue.peek().is_some() {
            let (at, mut engines): (Vec<usize>, Vec<Engine>) = queue
                .by_ref()
                .take(hvrs_integrator::semiactive::GROUP)
                .unzip();
            let results = hvrs_integrator::semiactive::run_group(&mut engines, &s.inputs, s.z0);
            for (pos, res) in at.into_iter().zip(results) {
                match res {
                    Ok(m) => rows[pos].time = Some(m),
                    Err(e) => rows[pos].status = status_of(&e),
                }
            }
        }
        stops.sort_by_key(|(pos, key, _)| (*key, *pos));
        let mut queue = stops.into_iter().peekable();
        while let Some((pos, key, engine)) = queue.next() {
            let (mut at, mut engines) = (vec![pos], vec![engine]);
            while engines.len() < hvrs_integrator::stops::LANES {
                let Some((p, _, e)) = queue.next_if(|n| n.1 == key) else {
                    break;
                };
                at.push(p);
                engines.push(e);
            }
            let results = hvrs_integrator::stops::run_batch(&mut engines, &s.inputs, s.z0);
            for (pos, res) in at.into_iter().zip(results) {
                match res {
                    Ok(m) => rows[pos].time = Some(m),
                    Err(e) => rows[pos].status = status_of(&e),
                }
            }
        }
        // Group by what a batch must share: damper layout and warm-up.
        pending.sort_by_key(|(pos, k, warm, _)| (k.lower, *warm, *pos));
        for group in pending.chunk_by(|a, b| a.1.lower == b.1.lower && a.2 == b.2) {
            for part in group.chunks(LANES) {
                let kernels: Vec<LinearKernel> = part.iter().map(|p| p.1).collect();
                let results = run_batch(&kernels, &s.inputs, s.z0, part[0].2, part[0].3);
                for ((pos, _, _, _), res) in part.iter().zip(results) {
                    match res {
                        Some((m, _)) => rows[*pos].time = Some(m),
                        None => {
                            rows[*pos].status = format!(
                                "diverged: {}",
                                SimError::Diverged {
                                    t: s.dt * s.steps as f64
                                }
                            )
                        }
                    }
                }
            }
        }
    }
    rows
}

/// The reference configuration's metrics (time and stationary), for the relative changes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Time-domain metrics.
    pub time: Option<Metrics>,
    /// Stationary RMS.
    pub stationary: Option<StationaryRms>,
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
