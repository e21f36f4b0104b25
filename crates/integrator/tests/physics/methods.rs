//! Time stepping: RK4 converges at fourth order to the exact discretisation, the stiff case, the energy balance closed to rounding.

use crate::common::*;

fn final_state(preset: &str, sets: &[(&str, &str)]) -> nalgebra::SVector<f64, 7> {
    simulate(&cfg(preset, sets)).expect("run").final_state
}

#[test]
fn rk4_converges_at_fourth_order_to_the_exact_discretisation() {
    // Same held inputs at each dt, so RK4 − exact is RK4's truncation error alone.
    // The longest step is inside RK4's accuracy limit for the W_k filter (1.69 ms).
    let mut errs = vec![];
    for dt in ["0.0016", "0.0008", "0.0004"] {
        let sets = [
            ("kind", "hvrs"),
            ("l_h", "inf"),
            ("road.kind", "sine"),
            ("amplitude", "0.01"),
            ("frequency", "3"),
            ("t_end", "1"),
            ("dt", dt),
        ];
        let exact = final_state("paper-bench", &sets);
        let mut rk = sets.to_vec();
        rk.push(("method", "rk4"));
        let rk4 = final_state("paper-bench", &rk);
        errs.push((rk4 - exact).amax());
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(
            (3.6..4.6).contains(&order),
            "observed order {order:.2} from {errs:?}"
        );
    }
}

#[test]
fn stiff_case_is_refused_by_rk4_and_solved_by_the_exact_method() {
    // m_r → 0: the HVRS node (0.26 kg) has a real eigenvalue near −(c_s + c_h)/m_h ≈ −5900 1/s.
    let sets = [
        ("m_r", "0"),
        ("l_h", "inf"),
        ("road.kind", "sine"),
        ("amplitude", "0.01"),
        ("frequency", "10"),
        ("t_end", "2"),
    ];
    let mut rk = sets.to_vec();
    rk.push(("method", "rk4"));
    match Engine::new(&cfg("paper-bench", &rk)) {
        Err(SimError::UnstableStep { limit, .. }) => {
            assert!(limit < 0.001 && limit > 1e-5, "limit {limit}")
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("RK4 at 1 ms must be refused for m_r = 0"),
    }
    let exact = simulate(&cfg("paper-bench", &sets)).expect("exact").metrics;
    let mut fine = rk.clone();
    fine.push(("dt", "0.00005"));
    let reference = simulate(&cfg("paper-bench", &fine))
        .expect("rk4 small step")
        .metrics;
    let rel = (exact.rms_body_acc - reference.rms_body_acc).abs() / reference.rms_body_acc;
    assert!(
        rel < 0.01,
        "exact {} vs RK4(50 µs) {}",
        exact.rms_body_acc,
        reference.rms_body_acc
    );
}

#[test]
fn rk4_is_refused_where_it_cannot_step_the_wk_filter_and_its_comfort_metrics_are_finite_below() {
    // RK4 steps the W_k filter with the vehicle: its fastest pole, the 100 Hz band limit
    // (Q = 1/√2), is λ = 2π·100·e^{±3πi/4}. Its stability bound, independently: the largest h
    // with |1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1 at z = λh (bisection).
    let lam = nalgebra::Complex::from_polar(
        2.0 * std::f64::consts::PI * 100.0,
        0.75 * std::f64::consts::PI,
    );
    let amp = |h: f64| {
        let z = lam * h;
        (1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0).norm()
    };
    let (mut lo, mut hi) = (1e-3, 1e-2);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if amp(mid) <= 1.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let sets = |dt: &'static str, comfort: &'static str| {
        cfg(
            "paper-bench",
            &[
                ("method", "rk4"),
                ("dt", dt),
                ("comfort", comfort),
                ("t_end", "5"),
            ],
        )
    };
    match Engine::new(&sets("0.005", "true")) {
        Err(e @ SimError::UnstableStep { limit, .. }) => {
            assert!((limit - lo).abs() < 1e-5 * lo, "limit {limit} against {lo}");
            assert!(e.to_string().contains("W_k filter"), "{e}");
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("RK4 at 5 ms cannot step the W_k filter's 100 Hz pole"),
    }
    // Without the filter the vehicle's own modes allow the step.
    let off = simulate(&sets("0.005", "false"))
        .expect("comfort off")
        .metrics;
    assert!(off.rms_body_acc.is_finite() && off.rms_body_acc_wk.is_nan());
    // Inside the stability bound but beyond the accuracy limit: refused as well. The limit,
    // independently: the largest h with |R(λh) − e^{λh}| ≤ 1e-2 (bisection).
    let off_exact = |h: f64| {
        let z = lam * h;
        (1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0 - z.exp()).norm()
    };
    let (mut lo, mut hi) = (1e-4, 1e-2);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if off_exact(mid) <= 1e-2 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    match Engine::new(&sets("0.004", "true")) {
        Err(e @ SimError::InaccurateStep { limit, .. }) => {
            assert!((limit - lo).abs() < 1e-5 * lo, "limit {limit} against {lo}");
            assert!(e.to_string().contains("W_k filter"), "{e}");
            assert!(e.to_string().contains("comfort = false"), "{e}");
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("RK4 at 4 ms misrepresents the W_k filter's 100 Hz pole"),
    }
    // Just inside the accuracy limit every comfort metric is a number.
    let on = simulate(&sets("0.0016", "true"))
        .expect("comfort on")
        .metrics;
    for v in [
        on.rms_body_acc_wk,
        on.vdv_wk,
        on.mtvv_wk,
        on.crest_factor_wk,
    ] {
        assert!(v.is_finite() && v > 0.0, "{on:?}");
    }
}

#[test]
fn rk4_inside_its_accuracy_limit_gives_the_exact_comfort_metrics_through_plastic_impacts() {
    // Each plastic impact makes z̈_s jump, and the W_k filter's 100 Hz pole then rings at
    // RK4's rate, not its own. At 4 ms (stable) that had given an a_w 88 % off the exact
    // method's, reported as a result; the step is now refused, and inside the accuracy limit
    // (1.69 ms) RK4 agrees with the exact method to a fraction of a per cent.
    let sets = |method: &'static str, dt: &'static str| {
        cfg(
            "paper-bench",
            &[
                ("l_h", "0.01"),
                ("method", method),
                ("dt", dt),
                ("t_end", "20"),
            ],
        )
    };
    assert!(matches!(
        Engine::new(&sets("rk4", "0.004")),
        Err(SimError::InaccurateStep { .. })
    ));
    let exact = simulate(&sets("exact", "0.0016")).expect("exact").metrics;
    let rk4 = simulate(&sets("rk4", "0.0016")).expect("rk4").metrics;
    assert!(exact.impacts > 50, "{exact:?}");
    for (name, a, b) in [
        ("a_w", exact.rms_body_acc_wk, rk4.rms_body_acc_wk),
        ("VDV", exact.vdv_wk, rk4.vdv_wk),
        ("z̈_s", exact.rms_body_acc, rk4.rms_body_acc),
    ] {
        let rel = (a - b).abs() / a;
        assert!(rel < 5e-3, "{name}: exact {a} against RK4 {b} ({rel:.2e})");
    }
}

#[test]
fn energy_balance_closes_to_rounding_for_the_exact_method() {
    for (preset, lh) in [
        ("paper-bench-traditional", "inf"),
        ("paper-bench", "inf"),
        ("paper-bench", "0.01"),
    ] {
        let r = simulate(&cfg(preset, &[("l_h", lh), ("energy_audit", "true")])).expect("run");
        let a = r.audit.expect("audit");
        let tol = if lh == "inf" { 1e-12 } else { 1e-8 };
        assert!(
            a.residual.abs() < tol * a.road_work,
            "{preset} l_h={lh}: {a:?}"
        );
        assert!(a.dissipated > 0.5 * a.road_work, "{a:?}");
        assert!(a.balanced(), "{a:?}");
        if lh != "inf" {
            assert!(a.impact_loss > 0.0 && (a.impact_loss - r.metrics.impact_energy).abs() < 1e-9);
        }
        // The exact damper energy agrees with the sampled mean power.
        let sampled = r.metrics.mean_power * 20.0;
        assert!(
            (a.damper - sampled).abs() < 0.02 * a.damper,
            "{} vs {}",
            a.damper,
            sampled
        );
    }
}

#[test]
fn rk4_energy_residual_shrinks_at_fourth_order() {
    let mut res = vec![];
    for dt in ["0.0015", "0.00075", "0.000375"] {
        let sets = [
            ("l_h", "inf"),
            ("energy_audit", "true"),
            ("method", "rk4"),
            ("dt", dt),
            ("t_end", "1.5"),
            ("road.kind", "sine"),
            ("amplitude", "0.01"),
            ("frequency", "4"),
        ];
        res.push(
            simulate(&cfg("paper-bench", &sets))
                .expect("run")
                .audit
                .expect("audit")
                .residual
                .abs(),
        );
    }
    for w in res.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 3.5, "energy residual order {order:.2} from {res:?}");
    }
}

#[test]
fn an_audit_that_rounding_breaks_says_it_is_not_balanced() {
    // A node damper 1e15 N·s/m: the motion is that of a locked node, but the exact accounting
    // of its dissipation loses every digit (residual ~1e3 × the road's work).
    let r = simulate(&cfg(
        "paper-bench",
        &[
            ("l_h", "inf"),
            ("c_h", "1e15"),
            ("energy_audit", "true"),
            ("t_end", "2"),
        ],
    ))
    .expect("run");
    let a = r.audit.expect("audit");
    assert!(!a.balanced(), "{a:?}");
    assert!(a.relative_residual() > 1e-3, "{a:?}");
    // And a run without energy has a zero relative residual, balanced.
    let none = hvrs_integrator::metrics::EnergyAudit::default();
    assert!(none.balanced() && none.relative_residual() == 0.0);
}
