//! Road inputs: the ISO 8608 spectrum of the harmonic and filtered roads, seeds.

use crate::common::*;

fn band_check(
    heights: &[f64],
    dt: f64,
    speed: f64,
    class: hvrs_model::config::RoadClass,
    factor: f64,
) {
    let (f, p) = welch(heights, 1.0 / dt, 1 << 15);
    // Third-octave bands between 0.05 and 2 cycle/m: band power vs the ISO integral.
    let mut lo = 0.05;
    while lo < 2.0 {
        let hi = lo * 2f64.powf(1.0 / 3.0);
        let df = f[1] - f[0];
        let got: f64 = f
            .iter()
            .zip(&p)
            .filter(|(fi, _)| **fi / speed >= lo && **fi / speed < hi)
            .map(|(_, pi)| pi * df)
            .sum();
        let want = factor * class.g_d_n0() * 0.01 * (1.0 / lo - 1.0 / hi); // ∫ G0 n0² n⁻² dn
        assert!(
            (got / want - 1.0).abs() < 0.10,
            "band {lo:.3}–{hi:.3} cycle/m: {got:.3e} vs {want:.3e}"
        );
        lo = hi;
    }
}

#[test]
fn harmonic_road_has_the_iso_spectrum() {
    let c = cfg(
        "paper-bench",
        &[
            ("road.kind", "iso-harmonic"),
            ("harmonics", "2000"),
            ("t_end", "600"),
        ],
    );
    let speed = 60.0 / 3.6;
    let z = road::heights(&c.road, c.sim.dt, c.sim.steps).expect("heights");
    let RoadSpec::IsoHarmonic { class, .. } = c.road else {
        panic!("a harmonic road: {:?}", c.road)
    };
    band_check(&z, c.sim.dt, speed, class, 1.0);
}

#[test]
fn filtered_road_with_iso_intensity_has_the_iso_spectrum_above_n00() {
    let c = cfg(
        "paper-bench",
        &[("intensity", "iso"), ("t_end", "1200"), ("n00", "0.001")],
    );
    let z = road::heights(&c.road, c.sim.dt, c.sim.steps).expect("heights");
    let RoadSpec::IsoFiltered { class, .. } = c.road else {
        panic!("a filtered road: {:?}", c.road)
    };
    band_check(&z, c.sim.dt, 60.0 / 3.6, class, 1.0);
}

#[test]
fn same_seed_same_bits_other_seed_other_road() {
    let a = simulate(&cfg("paper-bench", &[])).expect("a");
    let b = simulate(&cfg("paper-bench", &[])).expect("b");
    let c = simulate(&cfg("paper-bench", &[("seed", "2")])).expect("c");
    assert_eq!(a, b);
    assert_ne!(a.metrics.rms_body_acc, c.metrics.rms_body_acc);
}

/// Every metric of two runs, equal within rounding of the road's datum (counts exactly).
fn same_run(a: &hvrs_integrator::Metrics, b: &hvrs_integrator::Metrics, what: &str) {
    for d in hvrs_integrator::METRICS.iter() {
        let (x, y) = (a.get(d.id), b.get(d.id));
        let close = (x - y).abs() <= 1e-9 * x.abs().max(y.abs()) + 1e-12;
        assert!(
            close || (x.is_nan() && y.is_nan()),
            "{what}: {} {x} vs {y}",
            d.name
        );
    }
}

#[test]
fn a_road_raised_by_a_constant_gives_the_same_run_in_every_loop() {
    // A road's datum (a measured profile's first height, a harmonic road's phase) must move the
    // vehicle with it: it had started with the tyre deflected by the whole height, so a flat
    // profile at 0.15 m gave σ z̈_s = 3.6 m/s², six impacts and a 30 kN tyre force.
    let z0 = 0.15;
    // Prescribed roads (ż_r = w): the filtered road's z_r is a state of its own filter and
    // starts at 0.
    let given = [("road.kind", "iso-harmonic"), ("t_end", "3")];
    let with = |preset: &str, extra: &[(&'static str, &'static str)]| {
        let mut s = given.to_vec();
        s.extend_from_slice(extra);
        cfg(preset, &s)
    };
    let configs = [
        with("paper-bench", &[("l_h", "inf")]),
        with("paper-bench", &[]),
        with(
            "paper-bench",
            &[
                ("class", "E"),
                ("speed_kmh", "100"),
                ("tyre", "unilateral"),
                ("bump_stops", "true"),
                ("l_s", "0.03"),
            ],
        ),
        with("paper-bench-skyhook", &[("l_h", "inf")]),
    ];
    let w = road_inputs(&configs[2]);
    let single = |c: &Config, z: f64| run_alone(c, &w, z);
    for c in &configs {
        let (low, raised) = (single(c, 0.0), single(c, z0));
        same_run(&low, &raised, &c.describe());
        // A flat road at that height: nothing moves, the tyre carries the static load.
        let flat = run_alone(c, &vec![0.0; w.len()], z0);
        assert!(
            flat.rms_body_acc < 1e-12 && flat.impacts == 0 && flat.liftoffs == 0,
            "{flat:?}"
        );
        assert!((flat.min_tyre_load - flat.peak_tyre_load).abs() < 1e-9 * flat.peak_tyre_load);
    }
    assert!(single(&configs[2], z0).liftoffs > 0 && single(&configs[1], z0).impacts > 0);
    // The batched loops start from the same rest state: the bits of single runs.
    let mut engines: Vec<Engine> = configs[1..3]
        .iter()
        .map(|c| Engine::new(c).expect("e"))
        .collect();
    for (b, c) in hvrs_integrator::stops::run_batch(&mut engines, &w, z0, &[])
        .iter()
        .zip(&configs[1..3])
    {
        assert_eq!(b.as_ref().expect("lanes"), &single(c, z0));
    }
    let mut e = Engine::new(&configs[0]).expect("engine");
    let kernel = e.linear_kernel().expect("linear");
    let dt = configs[0].sim.dt;
    let batch = hvrs_integrator::batch::run_batch(&[kernel], &w, z0, 0, dt, &[]);
    assert_eq!(batch[0].expect("finite").0, single(&configs[0], z0));
    let mut group = vec![Engine::new(&configs[3]).expect("engine")];
    let m = hvrs_integrator::semiactive::run_group(&mut group, &w, z0).remove(0);
    assert_eq!(m.expect("group"), single(&configs[3], z0));
}
