//! Contacts stiffer than the step. A buffer, bump stop or tyre too fast for the end-of-step
//! check alone, but so damped that it does not ring, must still enter and leave contact where
//! it does. The held road input is piecewise constant in time, so a run over the same input at
//! a step many times finer is the same exact trajectory, whose contacts the end-of-step check
//! of the fine run resolves. One that rings faster than the samples can read is refused.

use crate::common::*;

/// Runs `c` over inputs `w` held for dt / `split` each (every input repeated), one second.
fn run_split(c: &Config, w: &[f64], split: usize) -> hvrs_integrator::RunReport {
    let mut fine = c.clone();
    fine.sim.dt = c.sim.dt / split as f64;
    fine.sim.steps = c.sim.steps * split as u64;
    let held: Vec<f64> = w
        .iter()
        .flat_map(|&v| std::iter::repeat_n(v, split))
        .collect();
    let mut e = Engine::new(&fine).expect("engine");
    e.run(&mut hvrs_integrator::SliceRoad::new(&held, 0.0), None, 1)
        .expect("run")
}

/// A named case: its settings and its duration, s.
type Case = (
    &'static str,
    Vec<(&'static str, &'static str)>,
    &'static str,
);

#[test]
fn contacts_shorter_than_a_step_are_left_where_they_end() {
    // (case, settings, duration in s: up to the rattling that follows, where a run's
    // sensitivity to rounding grows to 1e-4 of the state between any two steps).
    let cases: [Case; 2] = [
        // A buffer of 2e10 N/m, undamped 4.7 kHz (30 rad per 1 ms step), overdamped by
        // 2e6 N·s/m (ζ ≈ 1.5 against the node's 23 kg of inertance).
        (
            "stiff buffer",
            vec![
                ("end_stop", "compliant"),
                ("k_stop", "2e10"),
                ("c_stop", "2e6"),
                ("l_h", "0.002"),
            ],
            "0.5",
        ),
        // Bump stops of 5e9 N/m at 30 mm on class E (11 rad per step undamped), overdamped by
        // 1.5e6 N·s/m (ζ ≈ 1.6 against the wheel).
        (
            "stiff bump stops",
            vec![
                ("bump_stops", "true"),
                ("l_s", "0.03"),
                ("k_bump", "5e9"),
                ("c_bump", "1.5e6"),
                ("road.class", "E"),
            ],
            "0.5",
        ),
    ];
    for (name, sets, t_end) in cases {
        let mut sets = sets;
        sets.push(("t_end", t_end));
        let c = cfg("paper-bench", &sets);
        let w = road_inputs(&c);
        let coarse = run_split(&c, &w, 1);
        // 256 times finer: at most 0.12 rad of the contact's ringing per step, which the
        // end-of-step check resolves alone.
        let fine = run_split(&c, &w, 256);
        assert!(
            fine.mode_switches >= 15,
            "{name}: {} switches",
            fine.mode_switches
        );
        assert_eq!(coarse.mode_switches, fine.mode_switches, "{name}: switches");
        for i in 0..7 {
            let (a, b) = (coarse.final_state[i], fine.final_state[i]);
            let scale = fine.final_state.iter().map(|v| v.abs()).fold(0.0, f64::max);
            assert!((a - b).abs() <= 1e-6 * scale, "{name}: x[{i}] {a} vs {b}");
        }
        // The audit's dyadic path checks as often.
        let mut audited = c.clone();
        audited.sim.energy_audit = true;
        let a = run_split(&audited, &w, 1);
        assert_eq!(
            a.mode_switches, fine.mode_switches,
            "{name}: audited switches"
        );
        let audit = a.audit.expect("audit");
        assert!(
            audit.residual.abs() < 1e-8 * audit.road_work,
            "{name}: {audit:?}"
        );
    }
}

#[test]
fn a_contact_too_fast_for_any_check_names_the_step_that_follows_it() {
    // 2e15 N/m (the stiffest spring a configuration may have), undamped 1.5e6 Hz: more than
    // 2^16 checks per 5 ms step. Overdamped by 1e9 N·s/m, it does not ring, so the samples
    // read it at any step.
    let c = cfg(
        "paper-bench",
        &[
            ("end_stop", "compliant"),
            ("k_stop", "2e15"),
            ("c_stop", "1e9"),
            ("dt", "0.005"),
            ("t_end", "0.01"),
        ],
    );
    let limit = match Engine::new(&c) {
        Err(SimError::TooFastForStep {
            limit,
            hz,
            mode,
            dt,
        }) => {
            assert_eq!(dt, 5e-3);
            assert!(mode.starts_with("contact-"), "{mode}");
            assert!(hz > 1e6 && hz < 1e8, "{hz} Hz");
            let msg = Engine::new(&c)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(msg.starts_with("sim.dt = 0.005 s is too long"), "{msg}");
            limit
        }
        other => panic!("{:?}", other.map(|_| ())),
    };
    // The step it names, as the message prints it, is accepted.
    assert!(msg_limit(&c).ends_with(&format!("dt ≤ {limit:.3e} s")));
    let mut ok = c.clone();
    ok.sim.dt = format!("{limit:.3e}").parse().expect("printed limit");
    ok.sim.steps = 100;
    assert!(Engine::new(&ok).is_ok());
    let mut short = ok.clone();
    short.sim.dt = 1.01 * limit;
    assert!(Engine::new(&short).is_err());
}

/// The refusal's message for `c`.
fn msg_limit(c: &Config) -> String {
    Engine::new(c)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default()
}

#[test]
fn a_contact_ringing_faster_than_the_samples_is_refused_and_read_at_the_step_it_names() {
    // A 50 mm cosine bump drives the HVRS into a 1e8 N/m buffer 2 mm away: its contact rings
    // at 330 Hz, 2.1 rad per 1 ms step. Accepted, σ z̈_s came out 2.5 % and the peak 8 % low.
    let c = cfg(
        "paper-bench",
        &[
            ("end_stop", "compliant"),
            ("k_stop", "1e8"),
            ("l_h", "0.002"),
            ("road.kind", "bump"),
            ("road.height", "0.05"),
            ("road.length", "0.5"),
            ("road.start", "1"),
            ("t_end", "1"),
        ],
    );
    let limit = match Engine::new(&c) {
        Err(SimError::UnsampledRinging {
            dt,
            limit,
            hz,
            angle,
            mode,
        }) => {
            assert_eq!(dt, 1e-3);
            assert!(mode.starts_with("contact-"), "{mode}");
            assert!((hz - 330.5).abs() < 0.1, "{hz} Hz");
            assert!((angle - hz * std::f64::consts::TAU * dt).abs() < 1e-9);
            limit
        }
        other => panic!("{:?}", other.map(|_| ())),
    };
    let msg = msg_limit(&c);
    assert!(
        msg.ends_with(&format!(
            "use dt ≤ {limit:.3e} s (at most 0.5 rad per step) or a softer hvrs.k_stop"
        )),
        "{msg}"
    );
    // The step it names reads the bump's peaks and RMS as a step 16 times finer does.
    let at = |dt: f64| {
        let mut c = c.clone();
        c.sim.dt = dt;
        c.sim.steps = (1.0 / dt).round() as u64;
        run_split(&c, &road_inputs(&c), 1)
    };
    let (named, fine) = (at(limit), at(limit / 16.0));
    assert!(named.mode_switches >= 4, "{} contacts", named.mode_switches);
    assert_eq!(named.mode_switches, fine.mode_switches);
    let (named, fine) = (named.metrics, fine.metrics);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let (s, sf) = (named.rms_body_acc, fine.rms_body_acc);
    assert!(rel(s, sf) < 2e-3, "σ {s} vs {sf}");
    let (p, pf) = (named.peak_body_acc, fine.peak_body_acc);
    assert!(rel(p, pf) < 1e-2, "peak {p} vs {pf}");
    // Just beyond it, refused.
    let mut beyond = c.clone();
    beyond.sim.dt = 1.01 * limit;
    assert!(matches!(
        Engine::new(&beyond),
        Err(SimError::UnsampledRinging { .. })
    ));
}

#[test]
fn dyadic_bisection_places_a_damped_landing_where_the_series_does() {
    // A stiff tyre damped at 1.6e5 N·s/m (overdamped, so it does not ring) bounces 15 times in
    // 1 s on class E at 100 km/h, each landing a force jump c_u δ̇ of about 5e5 N. The energy
    // audit brackets events by dyadic bisection, the plain run by the in-step series. Switched
    // at the end of the finest chunk (dt/2^24), each landing left the wheel 1e-6 m/s off, and
    // the bounces grew that into a final state 2 % off the series'; placed inside the chunk
    // where the event function crosses, they agree to 1e-9 of the state's scale.
    let c = cfg(
        "paper-bench",
        &[
            ("tyre", "unilateral"),
            ("k_u", "1e8"),
            ("c_u", "1.6e5"),
            ("l_h", "inf"),
            ("road.class", "E"),
            ("road.speed_kmh", "100"),
            ("t_end", "1"),
        ],
    );
    let w = road_inputs(&c);
    let series = run_split(&c, &w, 1);
    let mut audited = c.clone();
    audited.sim.energy_audit = true;
    let dyadic = run_split(&audited, &w, 1);
    assert!(series.mode_switches >= 15, "{}", series.mode_switches);
    assert_eq!(series.mode_switches, dyadic.mode_switches);
    let scale = series
        .final_state
        .iter()
        .map(|v| v.abs())
        .fold(0.0, f64::max);
    let off = |a: &hvrs_integrator::RunReport, b: &hvrs_integrator::RunReport| {
        (0..7)
            .map(|i| (a.final_state[i] - b.final_state[i]).abs())
            .fold(0.0, f64::max)
            / scale
    };
    assert!(
        off(&dyadic, &series) <= 1e-6,
        "dyadic {:e}",
        off(&dyadic, &series)
    );
    // The series is the exact trajectory: a run 256 times finer gives it.
    let fine = run_split(&c, &w, 256);
    assert!(
        off(&series, &fine) <= 1e-6,
        "series {:e}",
        off(&series, &fine)
    );
    // And the audit still balances.
    let audit = dyadic.audit.expect("audit");
    assert!(audit.residual.abs() < 1e-8 * audit.road_work, "{audit:?}");
}
