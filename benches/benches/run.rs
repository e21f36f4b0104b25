//! One 20 s run of the Table 5 configurations at dt = 1 ms, per method and model
//! (`cargo bench -p hvrs-benches --bench run`). Throughput is reported per time step.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hvrs_benches::config;
use hvrs_integrator::{Engine, SliceRoad};

/// (benchmark name, preset, overrides)
type Case = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

fn bench_runs(c: &mut Criterion) {
    let cases: &[Case] = &[
        ("hvrs-free/exact", "paper-bench", &[("l_h", "inf")]),
        (
            "hvrs-free/rk4",
            "paper-bench",
            &[("l_h", "inf"), ("method", "rk4")],
        ),
        ("hvrs-stroke-limited/exact", "paper-bench", &[]),
        (
            "hvrs-stroke-limited/rk4",
            "paper-bench",
            &[("method", "rk4")],
        ),
        (
            "hvrs-compliant-stop/exact",
            "paper-bench",
            &[("end_stop", "compliant")],
        ),
        (
            "hvrs-skyhook/exact",
            "paper-bench-skyhook",
            &[("l_h", "inf")],
        ),
        ("traditional/exact", "paper-bench-traditional", &[]),
        (
            "traditional/rk4",
            "paper-bench-traditional",
            &[("method", "rk4")],
        ),
    ];
    let mut g = c.benchmark_group("run-20s-dt1ms");
    for (name, preset, sets) in cases {
        let cfg = config(preset, sets);
        let mut road =
            hvrs_model::road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps).expect("road");
        let w: Vec<f64> = (0..cfg.sim.steps).map(|_| road.next_input()).collect();
        let mut engine = Engine::new(&cfg).expect("engine");
        g.throughput(Throughput::Elements(cfg.sim.steps));
        g.bench_function(*name, |b| {
            b.iter(|| {
                engine
                    .run(&mut SliceRoad::new(&w, 0.0), None, 1)
                    .expect("run")
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = bench_runs
}
criterion_main!(benches);
