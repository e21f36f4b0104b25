//! The damper rig of Section 5.4.

use hvrs_integrator::dyno::{check, run as try_run, DynoError, DynoLoop, DynoSpec};

/// Runs a rig that must run.
fn run(sp: &DynoSpec) -> DynoLoop {
    try_run(sp).expect("rig run")
}

/// The paper bench's absorber at 1 Hz × 50 mm, without HVRS or backlash.
fn bench() -> DynoSpec {
    DynoSpec {
        c_s: 1274.7,
        m_r: 58.78,
        hvrs: None,
        amplitude: 0.05,
        frequency: 1.0,
        backlash: 0.0,
        contact_stiffness: 1e8,
        dt: 2e-5,
        settle_cycles: 3,
    }
}

/// The paper's HVRS node.
const NODE: Option<(f64, f64, f64)> = Some((0.261, 30000.0, 268.0));

#[test]
fn dyno_without_backlash_gives_the_linear_damper_force() {
    let sp = bench();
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
    let with = run(&DynoSpec { hvrs: NODE, ..fast });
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
    let slow = run(&DynoSpec { hvrs: NODE, ..sp });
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

#[test]
fn a_vanishing_dead_band_reproduces_the_rigid_drive() {
    // The phasor solution and the RK4 contact model with a 1 nm dead band are two routes to
    // the same rigid rig: they agree but for the contact's own ringing (about 200 Hz, ζ = 0.3)
    // where the force reverses and the 1 nm gap opens.
    for (hvrs, frequency) in [(None, 1.0), (NODE, 1.0), (NODE, 10.0)] {
        let rigid = DynoSpec {
            hvrs,
            frequency,
            ..bench()
        };
        let exact = run(&rigid);
        let gap = run(&DynoSpec {
            backlash: 1e-9,
            ..rigid
        });
        assert_eq!(exact.cycles, 0);
        assert!(gap.cycles >= 4);
        assert_eq!(exact.t.len(), gap.t.len(), "one time grid for both");
        let scale = exact.peak_force();
        for k in 0..exact.t.len() {
            assert!(
                (exact.force[k] - gap.force[k]).abs() < 1e-2 * scale,
                "{hvrs:?} at {frequency} Hz, t = {}: {} vs {}",
                exact.t[k],
                exact.force[k],
                gap.force[k]
            );
        }
        // The peak of the samples is the phasor's amplitude.
        let sampled = exact.force.iter().fold(0.0, |m: f64, f| m.max(f.abs()));
        assert!((sampled - scale).abs() < 1e-6 * scale);
    }
    // With HVRS the node and the inertia move as one mass: at the undamped series resonance
    // (k_h = (m_h + m_r)ω², c_h = c_s = 0) the rigid rig has no finite cycle.
    let w2: f64 = 30000.0 / (0.261 + 58.78);
    let res = try_run(&DynoSpec {
        c_s: 0.0,
        hvrs: Some((0.261, 30000.0, 0.0)),
        frequency: w2.sqrt() / std::f64::consts::TAU,
        ..bench()
    });
    assert!(
        match res {
            Err(DynoError::NotFinite { .. }) => true,
            // Rounding leaves a finite but huge response at the resonance itself.
            Ok(l) => l.peak_force() > 1e9,
            Err(_) => false,
        },
        "the undamped resonance"
    );
}

#[test]
fn a_backlash_run_reports_a_repeating_cycle_and_refuses_one_it_cannot_step() {
    // Fig. 13's open-circuit rig with HVRS settles over tens of cycles: the cycle reported
    // repeats (its end equals its start) and more settling cycles do not change it.
    let fig13 = DynoSpec {
        c_s: 0.0,
        hvrs: NODE,
        amplitude: 0.01,
        frequency: 10.0,
        backlash: 0.0005,
        ..bench()
    };
    let l = run(&fig13);
    assert!(l.cycles > 10, "{} cycles", l.cycles);
    let (first, last) = (l.force[0], l.force[l.force.len() - 1]);
    assert!(
        (first - last).abs() < 1e-6 * l.peak_force(),
        "{first} vs {last}"
    );
    let longer = run(&DynoSpec {
        settle_cycles: l.cycles + 20,
        ..fig13
    });
    assert!(
        (longer.peak_inertial() - l.peak_inertial()).abs() < 1e-6 * l.peak_inertial(),
        "{} vs {}",
        longer.peak_inertial(),
        l.peak_inertial()
    );
    // A mass too light to step through a cycle is refused, naming the lightest that runs,
    // and that one runs; a zero mass (the contact would ring infinitely fast) too.
    for (spec, param) in [
        (
            DynoSpec {
                m_r: 1e-6,
                backlash: 0.001,
                ..bench()
            },
            "absorber.m_r",
        ),
        (
            DynoSpec {
                m_r: 0.0,
                backlash: 0.001,
                ..bench()
            },
            "absorber.m_r",
        ),
        (
            DynoSpec {
                hvrs: Some((1e-7, 30000.0, 268.0)),
                backlash: 0.001,
                ..bench()
            },
            "hvrs.m_h",
        ),
        (
            DynoSpec {
                hvrs: Some((0.261, 1e14, 268.0)),
                backlash: 0.001,
                ..bench()
            },
            "hvrs.m_h",
        ),
    ] {
        let min = match try_run(&spec) {
            Err(e @ DynoError::TooLight { .. }) => {
                let msg = e.to_string();
                assert!(msg.starts_with(param), "{msg}");
                assert!(msg.contains("use ") && msg.contains(" kg"), "{msg}");
                match e {
                    DynoError::TooLight { min, param: p, .. } => {
                        assert_eq!(p, param);
                        min
                    }
                    _ => unreachable!(),
                }
            }
            other => panic!("{param}: {:?}", other.map(|l| l.peak_force())),
        };
        let raised = match param {
            "absorber.m_r" => DynoSpec { m_r: min, ..spec },
            _ => {
                let (_, k_h, c_h) = spec.hvrs.expect("node");
                DynoSpec {
                    hvrs: Some((min, k_h, c_h)),
                    ..spec
                }
            }
        };
        assert_eq!(check(&raised), Ok(()), "{param} = {min} is accepted");
    }
}

#[test]
fn a_backlash_cycle_that_never_repeats_is_refused_not_reported() {
    // At 1000 Hz × 10 mm, far above the contact's own 207 Hz, the inertia's impacts through a
    // 0.5 mm dead band do not settle into a cycle that repeats within 2000 cycles (sampled
    // at 1 µs here, so that they run fast; 2e-5 s / 20 000 samples per cycle as the CLI does
    // gives the same refusal).
    let spec = DynoSpec {
        amplitude: 0.01,
        frequency: 1000.0,
        backlash: 0.0005,
        dt: 1e-6,
        ..bench()
    };
    match try_run(&spec) {
        Err(e @ DynoError::NotSettled { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("did not settle into a repeating cycle within 2000 cycles at 1000 Hz"),
                "{msg}"
            );
        }
        other => panic!("{:?}", other.map(|l| (l.cycles, l.peak_force()))),
    }
}
