//! One criterion benchmark per `hvrs bench` figure, on the same workloads
//! (`cargo bench -p hvrs-benches --bench figures`): batched passive runs (exact, traditional,
//! RK4), stroke-limited and skyhook runs, and the exact stationary RMS. Throughput is in
//! config-steps (configurations for the stationary RMS); 2 s runs keep a sample short.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hvrs_sweep::bench::workloads;

fn bench_figures(c: &mut Criterion) {
    let mut g = c.benchmark_group("figures");
    for (name, _unit, w) in workloads(512, "2") {
        g.throughput(Throughput::Elements(w.units()));
        g.bench_function(name, |b| b.iter(|| w.run()));
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).measurement_time(std::time::Duration::from_secs(3));
    targets = bench_figures
}
criterion_main!(benches);
