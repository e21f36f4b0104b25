//! The warm-up leaves out events as it leaves out samples: a run's impacts, lift-offs,
//! bump-stop hits and duty switches after t_warmup are those of the whole run less those of
//! its first t_warmup seconds, in single runs, stroke-limited lanes and semi-active groups; the
//! energy audit still accounts every impact.

use crate::common::*;
use hvrs_integrator::metrics::Metrics;

/// 2 s runs split at 0.7 s (700 steps of 1 ms).
const T_END: &str = "2";
const WARMUP: &str = "0.7";

fn with(preset: &str, sets: &[(&str, &str)], t_end: &str, warmup: &str) -> Config {
    let mut s = sets.to_vec();
    s.push(("t_end", t_end));
    s.push(("t_warmup", warmup));
    cfg(preset, &s)
}

fn single(c: &Config, w: &[f64]) -> Metrics {
    run_alone(c, w, 0.0)
}

/// The cases: rigid HVRS stops; a rough road with the unilateral tyre and bump stops (all
/// three kinds of event); skyhook without and with stops.
fn cases() -> Vec<(&'static str, Vec<(&'static str, &'static str)>)> {
    let rough = vec![
        ("class", "E"),
        ("speed_kmh", "100"),
        ("tyre", "unilateral"),
        ("bump_stops", "true"),
        ("l_s", "0.03"),
    ];
    vec![
        ("paper-bench", vec![]),
        ("paper-bench", rough),
        ("paper-bench-skyhook", vec![("l_h", "inf")]),
        ("paper-bench-skyhook", vec![("l_h", "0.01")]),
    ]
}

#[test]
fn events_of_the_warm_up_are_left_out_as_its_samples_are() {
    let mut seen = [0u64; 4];
    for (preset, sets) in cases() {
        let full = with(preset, &sets, T_END, "0");
        let w = road_inputs(&full);
        let whole = single(&full, &w);
        let head = single(&with(preset, &sets, WARMUP, "0"), &w);
        let warm = single(&with(preset, &sets, T_END, WARMUP), &w);
        let counts = |m: &Metrics| [m.impacts, m.liftoffs, m.bump_hits, m.duty_switches];
        let (a, b, c) = (counts(&whole), counts(&head), counts(&warm));
        for k in 0..4 {
            // Counts after the warm-up add up with those of the warm-up alone.
            assert_eq!(
                c[k],
                a[k] - b[k],
                "{preset} {sets:?}: count {k}, {a:?} {b:?} {c:?}"
            );
            seen[k] += b[k].min(c[k]);
        }
        let near = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
        assert!(
            near(
                warm.impact_impulse,
                whole.impact_impulse - head.impact_impulse
            ) && near(warm.impact_energy, whole.impact_energy - head.impact_energy),
            "{preset} {sets:?}: {warm:?}"
        );
        assert!(warm.longest_flight <= whole.longest_flight + 1e-12);
        assert!(
            warm.longest_flight <= 1.3 + 1e-12,
            "{preset}: a flight is counted after the warm-up only"
        );
    }
    // Every kind of event happened both in the warm-up and after it.
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
}

#[test]
fn lanes_and_groups_leave_out_the_warm_up_events_to_the_same_bits() {
    use hvrs_integrator::semiactive::run_group;
    use hvrs_integrator::stops::run_batch;
    let all = cases();
    let stroke: Vec<Config> = all[..2]
        .iter()
        .map(|(p, s)| with(p, s, T_END, WARMUP))
        .collect();
    let w = road_inputs(&stroke[0]);
    let mut engines: Vec<Engine> = stroke
        .iter()
        .map(|c| Engine::new(c).expect("engine"))
        .collect();
    assert!(engines.iter_mut().all(|e| e.stops_batchable()));
    for (b, c) in run_batch(&mut engines, &w, 0.0, &[]).iter().zip(&stroke) {
        assert_eq!(b.as_ref().expect("batched"), &single(c, &w));
    }
    let sky = with(all[2].0, &all[2].1, T_END, WARMUP);
    let mut engines = vec![Engine::new(&sky).expect("engine")];
    assert!(engines[0].pwm_groupable());
    let group = run_group(&mut engines, &w, 0.0);
    let m = group[0].as_ref().expect("group");
    assert_eq!(m, &single(&sky, &w));
    assert!(m.duty_switches > 0);
}

#[test]
fn the_audit_accounts_the_warm_up_impacts() {
    let c = with("paper-bench", &[("energy_audit", "true")], T_END, WARMUP);
    let r = simulate(&c).expect("run");
    let a = r.audit.expect("audit");
    assert!(a.residual.abs() < 1e-8 * a.road_work, "{a:?}");
    // The balance holds the whole run's impact losses, the metric those after the warm-up.
    assert!(
        a.impact_loss > r.metrics.impact_energy && r.metrics.impact_energy > 0.0,
        "{a:?}"
    );
}

#[test]
fn a_run_counted_for_less_than_the_mtvv_window_after_a_warm_up_has_no_mtvv() {
    let mtvv = |t_end: &str, warmup: &str| {
        simulate(&with("paper-bench", &[], t_end, warmup))
            .expect("run")
            .metrics
            .mtvv_wk
    };
    // 0.8 s counted after 0.7 s of warm-up: the window's zeros would stand for 0.2 s of
    // vibration that happened, so there is no MTVV (it had been 0.8 s of squares over 1 s).
    assert!(mtvv("1.5", WARMUP).is_nan());
    assert!(mtvv(T_END, WARMUP) > 0.0);
    // From rest the zeros before the first sample are exact: a short run keeps its MTVV.
    assert!(mtvv("0.5", "0") > 0.0);
}

#[test]
fn a_step_too_fine_for_the_whole_mtvv_window_gives_no_mtvv() {
    // The window holds at most 10⁷ samples: τ = 1 s fits at dt = 1e-7 s, not at 5e-8 s, where
    // it had been a 0.5 s window's running RMS reported as the MTVV.
    let mtvv = |dt: &str| {
        let c = cfg("paper-bench", &[("dt", dt), ("t_end", "0.0002")]);
        let m = simulate(&c).expect("run").metrics;
        assert!(
            m.rms_body_acc_wk > 0.0,
            "a_w is still computed at dt = {dt}"
        );
        m.mtvv_wk
    };
    assert!(mtvv("1e-7") > 0.0);
    assert!(mtvv("5e-8").is_nan());
    assert!(hvrs_integrator::window_fits(1e-7));
    assert!(!hvrs_integrator::window_fits(9.9e-8));
}
