//! Rough per-step timing of the presets (the criterion benchmarks are the reference).
use hvrs_integrator::{Engine, SliceRoad};
use hvrs_model::road::RoadSource;
use hvrs_model::{presets, Config};
fn main() {
    for (name, lh) in [
        ("paper-bench-traditional", "inf"),
        ("paper-bench", "inf"),
        ("paper-bench", "0.01"),
        ("paper-bench-skyhook", "0.01"),
    ] {
        let mut raw = presets::preset(name).expect("preset");
        raw.set_str("l_h", lh).expect("set");
        let cfg = Config::from_raw(&raw).expect("cfg");
        let mut road =
            hvrs_model::road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps).expect("road");
        let w: Vec<f64> = (0..cfg.sim.steps).map(|_| road.next_input()).collect();
        let mut e = Engine::new(&cfg).expect("engine");
        let _ = e.run(&mut SliceRoad::new(&w, 0.0), None, 1);
        let reps = 50;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            let _ = e.run(&mut SliceRoad::new(&w, 0.0), None, 1).expect("run");
        }
        let ns = t.elapsed().as_nanos() as f64 / (reps as f64 * cfg.sim.steps as f64);
        let t = std::time::Instant::now();
        let _ = hvrs_integrator::simulate(&cfg).expect("run");
        println!(
            "{name} l_h={lh}: {ns:.1} ns/step warm; cold run incl. setup+noise {:?}",
            t.elapsed()
        );
    }
}
