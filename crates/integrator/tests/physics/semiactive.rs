//! Semi-active control: PWM duty quantisation, duty levels from the damping family, interleaved groups.

use crate::common::*;

#[test]
fn skyhook_commands_quantised_duty_within_its_range() {
    let r = simulate(&cfg(
        "paper-bench-skyhook",
        &[
            ("l_h", "inf"),
            ("pwm_levels", "50"),
            ("duty_min", "0.1"),
            ("period", "0.002"),
        ],
    ))
    .expect("run")
    .metrics;
    assert!(r.duty_mean >= 0.1 && r.duty_mean <= 1.0, "{}", r.duty_mean);
    assert!(r.duty_switches > 100 && r.duty_std > 0.0);
}

#[test]
fn skyhook_levels_from_the_damping_family_equal_exact_levels() {
    // Without stops, duty levels come from the Chebyshev family in c_s; the audit builds every
    // level by its own matrix exponential. The runs agree to rounding, switch for switch.
    let sets = [("l_h", "inf")];
    let family = simulate(&cfg("paper-bench-skyhook", &sets))
        .expect("family")
        .metrics;
    let exact = simulate(&cfg(
        "paper-bench-skyhook",
        &[("l_h", "inf"), ("energy_audit", "true")],
    ))
    .expect("exact")
    .metrics;
    assert_eq!(family.duty_switches, exact.duty_switches);
    assert!(family.duty_switches > 1000);
    for (name, a, b) in [
        ("σ z̈_s", family.rms_body_acc, exact.rms_body_acc),
        (
            "σ F_d",
            family.rms_rel_dynamic_load,
            exact.rms_rel_dynamic_load,
        ),
        (
            "power",
            family.mean_recoverable_power,
            exact.mean_recoverable_power,
        ),
        ("duty", family.duty_mean, exact.duty_mean),
    ] {
        assert!((a - b).abs() <= 1e-11 * b.abs(), "{name}: {a} vs {b}");
    }
}

#[test]
fn semi_active_groups_give_the_bits_of_single_and_recorded_runs() {
    use hvrs_integrator::semiactive::{run_group, GROUP};
    use hvrs_integrator::SliceRoad;
    // Skyhook, groundhook and hybrid laws, a coarse PWM, a slower control period and a
    // warm-up: interleaved, alone (the dedicated loop) and recorded (the general loop).
    let sets: Vec<Vec<(&str, &str)>> = vec![
        vec![("l_h", "inf")],
        vec![
            ("l_h", "inf"),
            ("control.law", "groundhook"),
            ("control.c_ground", "1500"),
        ],
        vec![
            ("l_h", "inf"),
            ("control.law", "hybrid"),
            ("control.c_ground", "800"),
        ],
        vec![
            ("l_h", "inf"),
            ("control.pwm_levels", "16"),
            ("k_h", "45000"),
        ],
        vec![
            ("l_h", "inf"),
            ("control.period", "0.003"),
            ("sim.t_warmup", "0.5"),
        ],
        // Without the HVRS node: a group of mixed damper layouts and warm-ups sums each run
        // apart, as it would alone.
        vec![("kind", "traditional"), ("c_h", "300")],
        vec![("l_h", "inf"), ("k_h", "25000")],
    ];
    let configs: Vec<_> = sets.iter().map(|s| cfg("paper-bench-skyhook", s)).collect();
    let c0 = &configs[0];
    let w = road_inputs(c0);
    let single: Vec<_> = configs
        .iter()
        .map(|c| {
            let mut e = Engine::new(c).expect("engine");
            assert!(e.pwm_groupable());
            let alone = e.run(&mut SliceRoad::new(&w, 0.0), None, 1).expect("run");
            // A recorder sends the run through the general loop; a second run of the same
            // engine reuses its duty levels.
            let mut samples = 0u64;
            let mut rec = |_: &hvrs_integrator::Sample| {
                samples += 1;
                Ok(())
            };
            let recorded = e
                .run(&mut SliceRoad::new(&w, 0.0), Some(&mut rec), 1)
                .expect("recorded");
            assert_eq!(alone.metrics, recorded.metrics, "{:?}", c.control);
            assert_eq!(alone.final_state, recorded.final_state);
            assert_eq!(samples, c.sim.steps);
            alone.metrics
        })
        .collect();
    assert!(single.iter().all(|m| m.duty_switches > 100));
    assert!(
        single[3].duty_switches < single[0].duty_switches,
        "16 levels switch less"
    );
    for start in 0..configs.len() {
        let end = (start + GROUP).min(configs.len());
        let mut engines: Vec<Engine> = configs[start..end]
            .iter()
            .map(|c| Engine::new(c).expect("engine"))
            .collect();
        for (k, r) in run_group(&mut engines, &w, 0.0).iter().enumerate() {
            assert_eq!(
                r.as_ref().expect("grouped"),
                &single[start + k],
                "{start}+{k}"
            );
        }
    }
    // Too many, stops, the audit or RK4 are refused as a group, with a reason per engine.
    let mut too_many: Vec<Engine> = (0..=GROUP)
        .map(|_| Engine::new(c0).expect("engine"))
        .collect();
    assert!(run_group(&mut too_many, &w, 0.0).iter().all(|r| r.is_err()));
    for sets in [
        vec![],
        vec![("l_h", "inf"), ("energy_audit", "true")],
        vec![("l_h", "inf"), ("method", "rk4")],
    ] {
        let mut e = Engine::new(&cfg("paper-bench-skyhook", &sets)).expect("engine");
        assert!(!e.pwm_groupable(), "{sets:?}");
    }
}

#[test]
fn recycled_duty_levels_carry_nothing_from_an_earlier_configuration() {
    // Level stores are recycled per thread without being cleared: a run on a thread that has
    // just run another configuration (other levels, layout and comfort) must get the bits of
    // the same run on a fresh thread. Compared by their printed form, which tells every
    // value apart and NaN (comfort off) equal to itself.
    let hvrs = cfg(
        "paper-bench-skyhook",
        &[("l_h", "inf"), ("t_end", "2"), ("k_h", "61000")],
    );
    let traditional = cfg(
        "paper-bench-skyhook",
        &[
            ("kind", "traditional"),
            ("t_end", "2"),
            ("pwm_levels", "900"),
            ("comfort", "false"),
        ],
    );
    for (wanted, other) in [(&hvrs, &traditional), (&traditional, &hvrs)] {
        let run = |c: &hvrs_model::Config| format!("{:?}", simulate(c).expect("run").metrics);
        let fresh = std::thread::scope(|s| s.spawn(|| run(wanted)).join().expect("thread"));
        let recycled = std::thread::scope(|s| {
            s.spawn(|| {
                for _ in 0..3 {
                    run(other);
                }
                run(wanted)
            })
            .join()
            .expect("thread")
        });
        assert_eq!(fresh, recycled);
    }
}
