//! Limits that must reproduce simpler models: L_h = ∞, L_h → 0, the locked mode, the textbook quarter car.

use crate::common::*;

#[test]
fn unlimited_stroke_gives_the_free_hvrs_run_to_the_bit() {
    let free = simulate(&cfg("paper-bench", &[("l_h", "inf")])).expect("free");
    let far = simulate(&cfg("paper-bench", &[("l_h", "10")])).expect("far stop");
    assert_eq!(free.metrics, far.metrics);
    assert_eq!(free.final_state, far.final_state);
    assert_eq!(far.metrics.impacts, 0);
}

#[test]
fn vanishing_stroke_approaches_traditional_with_node_mass_on_the_wheel() {
    let m_u = 43.5 + 0.261;
    let trad = simulate(&cfg(
        "paper-bench-traditional",
        &[("m_u", &m_u.to_string())],
    ))
    .expect("trad")
    .metrics;
    let locked = simulate(&cfg("paper-bench", &[("l_h", "1e-6")]))
        .expect("locked")
        .metrics;
    for (a, b, name) in [
        (locked.rms_body_acc, trad.rms_body_acc, "acc"),
        (
            locked.rms_rel_dynamic_load,
            trad.rms_rel_dynamic_load,
            "load",
        ),
        (
            locked.rms_suspension_deflection,
            trad.rms_suspension_deflection,
            "defl",
        ),
    ] {
        assert!(
            (a - b).abs() / b < 0.01,
            "{name}: L_h → 0 {a} vs traditional {b}"
        );
    }
    assert!(
        locked.stop_time_fraction > 0.9,
        "{}",
        locked.stop_time_fraction
    );
}

#[test]
fn locked_mode_dynamics_equal_traditional_with_summed_wheel_mass() {
    let h = Plant::new(&cfg("paper-bench", &[]));
    let m_u = (43.5 + 0.261).to_string();
    let t = Plant::new(&cfg("paper-bench-traditional", &[("m_u", &m_u)]));
    let lock = h.mode_system(Mode::LockedUpper, 1274.7);
    let trad = t.mode_system(Mode::Free, 1274.7);
    // A state on the stop: z_h = z_u + L_h, ż_h = ż_u.
    let mut z = nalgebra::SVector::<f64, 9>::from_column_slice(&[
        0.013, 0.0, -0.004, 0.31, 0.0, -0.52, 0.007, 0.8, 1.0,
    ]);
    let mut zt = z;
    z[1] = z[2] + 0.01;
    z[4] = z[5];
    zt[1] = 0.0;
    zt[4] = 0.0;
    let (a, b) = (lock.abar * z, trad.abar * zt);
    for i in [3, 5] {
        assert!(
            (a[i] - b[i]).abs() < 1e-9 * b[i].abs().max(1.0),
            "row {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
    assert!((a[4] - a[5]).abs() < 1e-9, "node must move with the wheel");
}

#[test]
fn no_inerter_no_hvrs_is_the_classic_quarter_car() {
    let qc = ClassicQuarterCar::new(&[]);
    let form = Plant::new(&qc.config).matrix_form(Mode::Free, qc.c_s());
    for f in [0.5, 1.13, 3.0, 7.2, 15.0] {
        let want = qc.transmissibility(f);
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f);
        let dynm: Matrix3<Complex<f64>> = form.m.map(|v| Complex::new(v, 0.0)) * (s * s)
            + form.c.map(|v| Complex::new(v, 0.0)) * s
            + form.k.map(|v| Complex::new(v, 0.0));
        let rhs: Vector3<Complex<f64>> = form.k_road.map(|v| Complex::new(v, 0.0))
            + form.c_road.map(|v| Complex::new(v, 0.0)) * s;
        let x = dynm.lu().solve(&rhs).expect("solve");
        assert!(
            (x[0] - want).norm() < 1e-10 * want.norm(),
            "f = {f}: {} vs {}",
            x[0],
            want
        );
    }
    // And in time: the steady 1 Hz sine response has the textbook amplitude.
    let run = ClassicQuarterCar::new(&[
        ("road.kind", "sine"),
        ("amplitude", "0.01"),
        ("frequency", "1"),
        ("t_end", "30"),
        ("t_warmup", "20"),
        ("dt", "0.0005"),
    ]);
    let acc_amp = 0.01 * run.transmissibility(1.0).norm() * (2.0 * std::f64::consts::PI).powi(2);
    let m = simulate(&run.config).expect("run").metrics;
    assert!(
        (m.rms_body_acc * 2f64.sqrt() - acc_amp).abs() / acc_amp < 0.005,
        "{} vs {}",
        m.rms_body_acc * 2f64.sqrt(),
        acc_amp
    );
}
