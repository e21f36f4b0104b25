//! The HVRS end stop: plastic impacts, the paper's stop statistics, the compliant buffer, event location, batched lanes.

use crate::common::*;

#[test]
fn plastic_impact_conserves_momentum_and_loses_the_relative_energy() {
    let h = Plant::new(&cfg("paper-bench", &[]));
    let m = h.matrix_form(Mode::Free, 1274.7).m;
    let v = Vector3::new(0.2, 1.5, -0.3);
    let (v2, p, loss) = plastic_impact(&m, &v);
    assert!(
        (v2[1] - v2[2]).abs() < 1e-12,
        "node and wheel move together"
    );
    // Momentum of the whole system (row sums of M·v) is unchanged: the impulse is internal.
    let (mom, mom2) = ((m * v).sum(), (m * v2).sum());
    assert!((mom - mom2).abs() < 1e-10, "{mom} vs {mom2}");
    let ke = |v: &Vector3<f64>| 0.5 * (v.transpose() * m * v)[(0, 0)];
    assert!((ke(&v) - ke(&v2) - loss).abs() < 1e-10 * loss);
    assert!(p < 0.0, "the stop pushes the node back");
    assert!(
        (v2[0] - v[0]).abs() > 1e-3,
        "the inerter makes the sprung mass jump"
    );
}

#[test]
fn stroke_limited_paper_run_matches_the_reference_statistics() {
    // SPEC §2: on the paper's road with L_h = 10 mm a careful reference sees ~290 impacts in
    // 20 s, ~8 % of the time locked, impact losses of the order of the damper's.
    let r = simulate(&cfg("paper-bench", &[("energy_audit", "true")])).expect("run");
    let m = r.metrics;
    assert!((150..450).contains(&m.impacts), "impacts {}", m.impacts);
    assert!(
        (0.04..0.15).contains(&m.stop_time_fraction),
        "locked {}",
        m.stop_time_fraction
    );
    let damper = r.audit.expect("audit").damper;
    assert!(m.impact_energy > 0.3 * damper && m.impact_energy < 3.0 * damper);
}

#[test]
fn compliant_stop_limits_and_energy_balance() {
    // A very soft buffer barely acts: the run tends to the free HVRS.
    let free = simulate(&cfg("paper-bench", &[("l_h", "inf")]))
        .expect("free")
        .metrics;
    let soft = simulate(&cfg(
        "paper-bench",
        &[("end_stop", "compliant"), ("k_stop", "1"), ("c_stop", "0")],
    ))
    .expect("soft")
    .metrics;
    assert!((soft.rms_body_acc - free.rms_body_acc).abs() < 1e-3 * free.rms_body_acc);
    // A real rubber buffer: contact without impacts, and every joule accounted for.
    let r = simulate(&cfg(
        "paper-bench",
        &[
            ("end_stop", "compliant"),
            ("k_stop", "2e6"),
            ("c_stop", "200"),
            ("energy_audit", "true"),
        ],
    ))
    .expect("buffer");
    let a = r.audit.expect("audit");
    assert_eq!(r.metrics.impacts, 0);
    assert!(r.metrics.stop_time_fraction > 0.0 && r.metrics.stop_time_fraction < 0.5);
    assert!(a.residual.abs() < 1e-9 * a.road_work, "{a:?}");
    // Stiffer buffers allow less penetration: the HVRS deformation RMS falls with k_stop.
    let stiff = simulate(&cfg(
        "paper-bench",
        &[
            ("end_stop", "compliant"),
            ("k_stop", "2e8"),
            ("c_stop", "200"),
            // Its contact rings at 470 Hz: 2.9 rad per 1 ms step, refused; 0.47 at 0.16 ms.
            ("dt", "0.00016"),
        ],
    ))
    .expect("stiff")
    .metrics;
    assert!(stiff.rms_hvrs_deflection < r.metrics.rms_hvrs_deflection);
}

#[test]
fn series_event_location_agrees_with_dyadic_bisection() {
    // The energy audit runs the dyadic bisection (events to dt/2^24); without it, events are
    // located by the in-step Taylor series to rounding. A wrong root, a wrong state at the
    // event or a lost switch would move these statistics far more than the tolerances.
    let series = simulate(&cfg("paper-bench", &[])).expect("series").metrics;
    let dyadic = simulate(&cfg("paper-bench", &[("energy_audit", "true")]))
        .expect("dyadic")
        .metrics;
    for (name, a, b) in [
        ("σ z̈_s", series.rms_body_acc, dyadic.rms_body_acc),
        (
            "σ F_d",
            series.rms_rel_dynamic_load,
            dyadic.rms_rel_dynamic_load,
        ),
        (
            "σ s_d",
            series.rms_suspension_deflection,
            dyadic.rms_suspension_deflection,
        ),
        ("impulse", series.impact_impulse, dyadic.impact_impulse),
        (
            "stop time",
            series.stop_time_fraction,
            dyadic.stop_time_fraction,
        ),
        (
            "power",
            series.mean_recoverable_power,
            dyadic.mean_recoverable_power,
        ),
    ] {
        assert!((a - b).abs() <= 2e-3 * b.abs(), "{name}: {a} vs {b}");
    }
    assert!(series.impacts > 200);
    assert!(series.impacts.abs_diff(dyadic.impacts) * 50 <= dyadic.impacts);
}

#[test]
fn stop_event_batches_give_the_bits_of_single_runs() {
    use hvrs_integrator::stops::run_batch;
    // Rigid stops of several widths and stiffnesses, a compliant stop, side by side; and a
    // partial batch.
    let sets: Vec<Vec<(&str, &str)>> = vec![
        vec![],
        vec![("l_h", "0.004")],
        vec![("l_h", "0.02"), ("k_h", "30000")],
        vec![("c_h", "900"), ("m_h", "2.5")],
        vec![
            ("end_stop", "compliant"),
            ("k_stop", "2e6"),
            ("c_stop", "200"),
        ],
    ];
    let configs: Vec<_> = sets.iter().map(|s| cfg("paper-bench", s)).collect();
    let c0 = &configs[0];
    let w = road_inputs(c0);
    let single: Vec<_> = configs.iter().map(|c| run_alone(c, &w, 0.0)).collect();
    assert!(single[0].impacts > 100 && single[1].impacts > single[0].impacts);
    for take in [configs.len(), 2] {
        let mut engines: Vec<Engine> = configs[..take]
            .iter()
            .map(|c| Engine::new(c).expect("engine"))
            .collect();
        assert!(engines.iter_mut().all(|e| e.stops_batchable()));
        let batch = run_batch(&mut engines, &w, 0.0, &[]);
        for (k, (b, s)) in batch.iter().zip(&single).enumerate() {
            assert_eq!(
                b.as_ref().expect("batched"),
                s,
                "configuration {k} of {take}"
            );
        }
    }
    // RK4, the audit, a free HVRS and a buffer changing faster than the lanes' end-of-step
    // screen can follow (overdamped: it would ring too fast to sample) are not batched here.
    for sets in [
        vec![("method", "rk4")],
        vec![("energy_audit", "true")],
        vec![("l_h", "inf")],
        vec![
            ("end_stop", "compliant"),
            ("k_stop", "1e8"),
            ("c_stop", "1e5"),
        ],
    ] {
        let mut e = Engine::new(&cfg("paper-bench", &sets)).expect("engine");
        assert!(!e.stops_batchable(), "{sets:?}");
    }
}
