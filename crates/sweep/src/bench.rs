//! Throughput measurements shared by `hvrs bench` and the criterion benchmarks: config-steps/s
//! of each model and method, configurations/s of the exact stationary RMS.

use std::time::Instant;

use hvrs_integrator::{Engine, LinearKernel, SliceRoad};
use hvrs_model::{presets, Config, RawConfig};
use rayon::prelude::*;

use crate::batch::{run_batch, LANES};
use crate::run::SharedRoad;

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

/// Batched steps of linear passive configurations (best of three).
pub fn linear_batched(configs: &[Config]) -> f64 {
    best_of_three(|| linear_batched_once(configs))
}

fn linear_batched_once(configs: &[Config]) -> f64 {
    let road = SharedRoad::new(&configs[0]).expect("road");
    let kernels: Vec<LinearKernel> = configs
        .iter()
        .map(|c| {
            Engine::new(c)
                .expect("engine")
                .linear_kernel()
                .expect("linear")
        })
        .collect();
    let (w, z0) = road.inputs();
    let t = Instant::now();
    kernels.par_chunks(LANES).for_each(|part| {
        std::hint::black_box(run_batch(part, w, z0, 0, configs[0].sim.dt));
    });
    (configs.len() * w.len()) as f64 / t.elapsed().as_secs_f64()
}

/// Scalar engine runs (stroke-limited, semi-active, RK4, ...), in parallel over configurations.
pub fn scalar_runs(configs: &[Config]) -> f64 {
    let road = SharedRoad::new(&configs[0]).expect("road");
    let (w, z0) = road.inputs();
    let mut engines: Vec<Engine> = configs
        .iter()
        .map(|c| Engine::new(c).expect("engine"))
        .collect();
    // Warm the propagator caches: the figure is the step rate, set-up is reported apart.
    let warm: Vec<f64> = w.iter().take(1000).copied().collect();
    engines.par_iter_mut().for_each(|e| {
        let _ = e.run(&mut SliceRoad::new(&warm, z0), None, 1);
    });
    let t = Instant::now();
    engines.par_iter_mut().for_each(|e| {
        std::hint::black_box(e.run(&mut SliceRoad::new(w, z0), None, 1).expect("run"));
    });
    (configs.len() * configs[0].sim.steps as usize) as f64 / t.elapsed().as_secs_f64()
}

/// Exact stationary RMS, configurations per second (configuration built and validated each
/// time; best of three).
pub fn stationary(n: usize) -> f64 {
    best_of_three(|| stationary_once(n))
}

fn stationary_once(n: usize) -> f64 {
    let sweep = crate::Sweep::from_toml(&format!(
        "analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[[axis]]\nparam = \"k_h\"\nstart = 10000.0\nstop = 100000.0\ncount = {n}\n"
    ))
    .expect("spec");
    let t = Instant::now();
    (0..n).into_par_iter().with_min_len(256).for_each(|i| {
        let i = i as u64;
        let cfg = sweep.config_at(i).expect("cfg");
        std::hint::black_box(hvrs_integrator::lyapunov::stationary_rms(&cfg).expect("rms"));
    });
    n as f64 / t.elapsed().as_secs_f64()
}

/// All figures of `hvrs bench` with `n` configurations each (20 s at 1 ms unless `t_end` set).
pub fn all(n: usize, t_end: &str) -> Vec<Figure> {
    let th = rayon::current_num_threads();
    let fig = |name: &str, rate: f64, unit| Figure {
        name: name.into(),
        rate,
        unit,
        threads: th,
    };
    let free = [("l_h", "inf"), ("t_end", t_end)];
    vec![
        fig(
            "HVRS passive, exact, batched lanes",
            linear_batched(&variants("paper-bench", &free, n)),
            "config-steps/s",
        ),
        fig(
            "traditional passive, exact, batched lanes",
            linear_batched(&variants("paper-bench-traditional", &[("t_end", t_end)], n)),
            "config-steps/s",
        ),
        fig(
            "HVRS passive, RK4, batched lanes",
            linear_batched(&variants(
                "paper-bench",
                &[("l_h", "inf"), ("method", "rk4"), ("t_end", t_end)],
                n,
            )),
            "config-steps/s",
        ),
        fig(
            "HVRS stroke-limited L_h = 10 mm, exact",
            scalar_runs(&variants("paper-bench", &[("t_end", t_end)], n / 4)),
            "config-steps/s",
        ),
        fig(
            "HVRS skyhook (PWM), exact",
            scalar_runs(&variants(
                "paper-bench-skyhook",
                &[("l_h", "inf"), ("t_end", t_end)],
                n / 4,
            )),
            "config-steps/s",
        ),
        fig("exact stationary RMS", stationary(n * 20), "configs/s"),
    ]
}
