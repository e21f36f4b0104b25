//! Contacts stiffer than the step: a buffer, bump stop or tyre that rings faster than dt can
//! sample must still enter and leave contact where it does. The held road input is piecewise
//! constant in time, so a run over the same input at a step many times finer is the same exact
//! trajectory, whose contacts the end-of-step check of the fine run resolves.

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
    let cases: [Case; 3] = [
        // A buffer of 2e10 N/m rings at about 4.7 kHz: ~110 µs contacts, 30 rad per 1 ms step.
        (
            "stiff buffer",
            vec![
                ("end_stop", "compliant"),
                ("k_stop", "2e10"),
                ("l_h", "0.002"),
            ],
            "0.5",
        ),
        // Bump stops of 5e9 N/m at 30 mm on class E: ~270 µs contacts, 11 rad per step.
        (
            "stiff bump stops",
            vec![
                ("bump_stops", "true"),
                ("l_s", "0.03"),
                ("k_bump", "5e9"),
                ("road.class", "E"),
            ],
            "0.5",
        ),
        // A tyre of 1e8 N/m that lifts off on class E at 100 km/h: 1.5 rad per step, where
        // the in-step series still converges.
        (
            "stiff unilateral tyre",
            vec![
                ("tyre", "unilateral"),
                ("k_u", "1e8"),
                ("l_h", "inf"),
                ("road.class", "E"),
                ("road.speed_kmh", "100"),
            ],
            "1",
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
    // 2e15 N/m (the stiffest spring a configuration may have) rings at about 1.5e6 Hz: more
    // than 2^16 checks per 5 ms step.
    let c = cfg(
        "paper-bench",
        &[
            ("end_stop", "compliant"),
            ("k_stop", "2e15"),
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
