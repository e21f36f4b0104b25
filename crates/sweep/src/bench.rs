//! Throughput measurements shared by `hvrs bench` and the criterion benchmarks: config-steps/s
//! of each model and method, configurations/s of the exact stationary RMS.

use std::time::Instant;

use hvrs_integrator::{Engine, LinearKernel, Metrics, SimError, WkBasis};
use hvrs_model::{presets, Config, RawConfig};
use rayon::prelude::*;

use crate::rows::SharedRoad;
use hvrs_integrator::batch::{run_batch, LANES};

/// One measured figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// What was measured.
    pub name: String,
    /// Units per second.
    pub rate: f64,
    /// "config-steps/s" or "configs/s".
    pub unit: &'static str,
    /// Threads used.
    pub threads: usize,
}

/// `n` variants of a preset (k_h and c_h spread so that no two are equal).
pub fn variants(preset: &str, sets: &[(&str, &str)], n: usize) -> Vec<Config> {
    (0..n)
        .map(|i| {
            let mut raw: RawConfig = presets::preset(preset).expect("preset");
            for (k, v) in sets {
                raw.set_str(k, v).expect("set");
            }
            raw.set_f64("k_h", 20000.0 + 10.0 * i as f64).expect("k_h");
            raw.set_f64("c_h", 200.0 + (i % 97) as f64).expect("c_h");
            Config::from_raw(&raw).expect("valid")
        })
        .collect()
}

/// Best of three: throughput figures on a shared machine vary by ±10 % run to run.
fn best_of_three(mut f: impl FnMut() -> f64) -> f64 {
    (0..3).map(|_| f()).fold(0.0, f64::max)
}

/// A throughput measurement with its set-up done: `run` does the measured work once (what the
/// criterion benchmarks time), `units` says how many config-steps or configurations that is.
pub trait Workload: Sync {
    /// The measured work, once.
    fn run(&self);
    /// Config-steps (or configurations) in one `run`.
    fn units(&self) -> u64;
    /// Units per second of one timed `run`.
    fn rate(&self) -> f64 {
        let t = Instant::now();
        self.run();
        self.units() as f64 / t.elapsed().as_secs_f64()
    }
}

/// Linear passive configurations batched across SIMD lanes (exact or RK4).
pub struct LinearBatched {
    kernels: Vec<LinearKernel>,
    road: SharedRoad,
    dt: f64,
}

impl LinearBatched {
    /// Kernels of `configs` (all linear, passive, one road).
    pub fn new(configs: &[Config]) -> LinearBatched {
        let kernels = configs
            .iter()
            .map(|c| {
                Engine::new(c)
                    .expect("engine")
                    .linear_kernel()
                    .expect("linear")
            })
            .collect();
        LinearBatched {
            kernels,
            road: SharedRoad::new(&configs[0]).expect("road"),
            dt: configs[0].sim.dt,
        }
    }
}

/// The road's W_k responses for a workload's run, made within the timed work as a sweep makes
/// them: only when some configuration takes the comfort metrics.
fn road_basis(
    (w, z0): (&[f64], f64),
    dt: f64,
    method: hvrs_model::config::Method,
    comfort: bool,
) -> Option<WkBasis> {
    comfort
        .then(|| WkBasis::new(w, dt, method, z0 != 0.0))
        .flatten()
}

impl Workload for LinearBatched {
    fn run(&self) {
        let (w, z0) = self.road.inputs();
        let comfort = self.kernels.iter().any(|k| k.wk.is_some());
        let basis = road_basis((w, z0), self.dt, self.kernels[0].method, comfort);
        let bases: Vec<_> = basis.iter().collect();
        self.kernels.par_chunks(LANES).for_each(|part| {
            std::hint::black_box(run_batch(part, w, z0, 0, self.dt, &bases));
        });
    }
    fn units(&self) -> u64 {
        (self.kernels.len() * self.road.inputs().0.len()) as u64
    }
}

/// How a group of engines is run: [`hvrs_integrator::stops::run_batch`] or
/// [`hvrs_integrator::semiactive::run_group`].
pub type GroupRun = fn(&mut [Engine], &[f64], f64, &[&WkBasis]) -> Vec<Result<Metrics, SimError>>;

/// Configurations run in groups as a sweep groups them, engines built fresh each run (so a
/// semi-active run also builds its damping family and duty levels): stroke-limited
/// configurations in SIMD lanes, semi-active ones interleaved.
pub struct EngineGroups {
    configs: Vec<Config>,
    road: SharedRoad,
    size: usize,
    run: GroupRun,
}

impl EngineGroups {
    /// Groups of `size` of `configs` on the road of the first, each run by `run`.
    pub fn new(configs: &[Config], size: usize, run: GroupRun) -> EngineGroups {
        EngineGroups {
            configs: configs.to_vec(),
            road: SharedRoad::new(&configs[0]).expect("road"),
            size,
            run,
        }
    }
}

impl Workload for EngineGroups {
    fn run(&self) {
        let (w, z0) = self.road.inputs();
        let (cfg, comfort) = (&self.configs[0], self.configs.iter().any(|c| c.sim.comfort));
        let basis = road_basis((w, z0), cfg.sim.dt, cfg.sim.method, comfort);
        let bases: Vec<_> = basis.iter().collect();
        self.configs.par_chunks(self.size).for_each(|part| {
            let mut engines: Vec<Engine> = part
                .iter()
                .map(|c| Engine::new(c).expect("engine"))
                .collect();
            std::hint::black_box((self.run)(&mut engines, w, z0, &bases));
        });
    }
    fn units(&self) -> u64 {
        self.configs.iter().map(|c| c.sim.steps).sum()
    }
}

/// Exact stationary RMS of `n` free HVRS configurations over k_h, each configuration built and
/// validated from the sweep spec as a sweep does.
pub struct Stationary {
    sweep: crate::Sweep,
}

impl Stationary {
    /// A stationary sweep of `n` configurations.
    pub fn new(n: usize) -> Stationary {
        let sweep = crate::Sweep::from_toml(&format!(
            "analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[[axis]]\nparam = \"k_h\"\nstart = 10000.0\nstop = 100000.0\ncount = {n}\n"
        ))
        .expect("spec");
        Stationary { sweep }
    }
}

impl Workload for Stationary {
    fn run(&self) {
        (0..self.sweep.count as usize)
            .into_par_iter()
            .with_min_len(256)
            .for_each(|i| {
                let cfg = self.sweep.config_at(i as u64).expect("cfg");
                std::hint::black_box(hvrs_integrator::lyapunov::stationary_rms(&cfg).expect("rms"));
            });
    }
    fn units(&self) -> u64 {
        self.sweep.count
    }
}

/// The workloads behind every figure: (name, unit, workload) with `n` configurations each
/// (20 s at 1 ms unless `t_end` is set). `hvrs bench` and the criterion benchmarks use these.
pub fn workloads(n: usize, t_end: &str) -> Vec<(&'static str, &'static str, Box<dyn Workload>)> {
    let free = [("l_h", "inf"), ("t_end", t_end)];
    vec![
        (
            "HVRS passive, exact, batched lanes",
            "config-steps/s",
            Box::new(LinearBatched::new(&variants("paper-bench", &free, n))),
        ),
        (
            "HVRS passive, exact, batched lanes, comfort metrics off",
            "config-steps/s",
            Box::new(LinearBatched::new(&variants(
                "paper-bench",
                &[("l_h", "inf"), ("comfort", "false"), ("t_end", t_end)],
                n,
            ))),
        ),
        (
            "traditional passive, exact, batched lanes",
            "config-steps/s",
            Box::new(LinearBatched::new(&variants(
                "paper-bench-traditional",
                &[("t_end", t_end)],
                n,
            ))),
        ),
        (
            "HVRS passive, RK4, batched lanes",
            "config-steps/s",
            Box::new(LinearBatched::new(&variants(
                "paper-bench",
                &[("l_h", "inf"), ("method", "rk4"), ("t_end", t_end)],
                n,
            ))),
        ),
        (
            "HVRS stroke-limited L_h = 10 mm, exact, batched lanes",
            "config-steps/s",
            Box::new(EngineGroups::new(
                &variants("paper-bench", &[("t_end", t_end)], n / 4),
                hvrs_integrator::stops::LANES,
                hvrs_integrator::stops::run_batch,
            )),
        ),
        (
            "HVRS unilateral tyre (lift-off), class E at 100 km/h, exact, batched lanes",
            "config-steps/s",
            Box::new(EngineGroups::new(
                &variants(
                    "paper-bench",
                    &[
                        ("l_h", "inf"),
                        ("tyre", "unilateral"),
                        ("class", "E"),
                        ("speed_kmh", "100"),
                        ("t_end", t_end),
                    ],
                    n / 4,
                ),
                hvrs_integrator::stops::LANES,
                hvrs_integrator::stops::run_batch,
            )),
        ),
        (
            "HVRS skyhook (PWM), exact, interleaved groups",
            "config-steps/s",
            Box::new(EngineGroups::new(
                &variants(
                    "paper-bench-skyhook",
                    &[("l_h", "inf"), ("t_end", t_end)],
                    n / 4,
                ),
                hvrs_integrator::semiactive::GROUP,
                |e, w, z0, _| hvrs_integrator::semiactive::run_group(e, w, z0),
            )),
        ),
        (
            "exact stationary RMS",
            "configs/s",
            Box::new(Stationary::new(n * 20)),
        ),
    ]
}

/// All figures of `hvrs bench` with `n` configurations each (20 s at 1 ms unless `t_end` set),
/// best of three timed runs each.
pub fn all(n: usize, t_end: &str) -> Vec<Figure> {
    let threads = rayon::current_num_threads();
    workloads(n, t_end)
        .into_iter()
        .map(|(name, unit, w)| Figure {
            name: name.into(),
            rate: best_of_three(|| w.rate()),
            unit,
            threads,
        })
        .collect()
}
