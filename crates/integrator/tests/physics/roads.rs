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
