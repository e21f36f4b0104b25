//! The damper rig of Section 5.4.

#[test]
fn dyno_without_backlash_gives_the_linear_damper_force() {
    use hvrs_integrator::dyno::{run, DynoSpec};
    let sp = DynoSpec {
        c_s: 1274.7,
        m_r: 58.78,
        hvrs: None,
        amplitude: 0.05,
        frequency: 1.0,
        backlash: 0.0,
        contact_stiffness: 1e8,
        dt: 2e-5,
        settle_cycles: 3,
    };
    let l = run(&sp);
    // F = c_s v + m_r a: peak inertial force m_r A ω², peak force √((c_s A ω)² + (m_r A ω²)²).
    let w = 2.0 * std::f64::consts::PI;
    let (fi, fd) = (58.78 * 0.05 * w * w, 1274.7 * 0.05 * w);
    assert!(
        (l.peak_inertial() - fi).abs() / fi < 0.01,
        "{} vs {fi}",
        l.peak_inertial()
    );
    assert!((l.peak_force() - (fi * fi + fd * fd).sqrt()).abs() / fd < 0.01);
    // The HVRS filters the 10 Hz inertial force; backlash adds oscillation.
    let fast = DynoSpec {
        frequency: 10.0,
        amplitude: 0.01,
        c_s: 0.0,
        ..sp
    };
    let with = run(&DynoSpec {
        hvrs: Some((0.261, 30000.0, 268.0)),
        ..fast
    });
    let without = run(&fast);
    assert!(
        with.peak_inertial() < 0.5 * without.peak_inertial(),
        "{} vs {}",
        with.peak_inertial(),
        without.peak_inertial()
    );
    assert!(
        with.peak_inertial() > 0.0 && with.peak_inertial().is_finite(),
        "the HVRS run itself must be sound"
    );
    let gap = run(&DynoSpec {
        backlash: 0.0005,
        ..sp
    });
    assert!(
        gap.peak_force() > l.peak_force(),
        "impacts in the dead band raise the peak force"
    );
    // At 1 Hz the HVRS barely changes the damping force (c_s v dominates), with or without backlash.
    let slow = run(&DynoSpec {
        hvrs: Some((0.261, 30000.0, 268.0)),
        ..sp
    });
    assert!(
        (slow.peak_force() - l.peak_force()).abs() < 0.15 * l.peak_force(),
        "{} vs {}",
        slow.peak_force(),
        l.peak_force()
    );
    let slow_gap = run(&DynoSpec {
        hvrs: Some((0.261, 30000.0, 268.0)),
        backlash: 0.0005,
        ..sp
    });
    assert!(
        slow_gap.peak_force() < gap.peak_force(),
        "the HVRS softens the dead-band impacts"
    );
}
