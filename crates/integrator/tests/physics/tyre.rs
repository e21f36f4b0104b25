//! The unilateral tyre, bump stops and transient roads: a wheel dropped from rest against its
//! analytic flight, lift-offs located like the stroke stop and batched to the same bits, the
//! energy balance through contact changes, a road that never lifts the wheel giving the linear
//! model's bits, obstacles and their transient metrics.

use crate::common::*;
use hvrs_integrator::stops::run_batch;
use hvrs_model::config::Method;

const HARSH: [(&str, &str); 4] = [
    ("tyre", "unilateral"),
    ("class", "E"),
    ("speed_kmh", "100"),
    ("l_h", "inf"),
];

#[test]
fn a_road_that_never_lifts_the_wheel_gives_the_linear_bits() {
    for (preset, sets) in [
        ("paper-bench", vec![]),
        ("paper-bench-traditional", vec![("class", "B")]),
    ] {
        let linear = simulate(&cfg(preset, &sets)).expect("linear");
        assert!(
            linear.metrics.min_tyre_load > 0.0,
            "{preset}: the road must not lift it"
        );
        let mut u = sets.clone();
        u.push(("tyre", "unilateral"));
        let uni = simulate(&cfg(preset, &u)).expect("unilateral");
        assert_eq!(linear, uni, "{preset}");
        assert_eq!(uni.metrics.liftoffs, 0);
    }
}

#[test]
fn a_wheel_dropped_from_rest_flies_the_analytic_time() {
    // Traditional layout, no inerter, a suspension spring so stiff that body and wheel fall as
    // one mass, no tyre damping: the road drops by h during the first step (road velocity
    // −h/dt), the tyre unloads linearly and lets go at τ = δ_st dt / h, the vehicle having lost
    // the impulse F_st τ/2 (u₀ = g τ/2 downward, d₀ = g τ²/6), then falls freely until the
    // wheel meets the road: d₀ + u₀ t + g t²/2 = h − δ_st.
    let h = 0.1;
    let c = cfg(
        "paper-bench-traditional",
        &[
            ("tyre", "unilateral"),
            ("m_r", "0"),
            ("k_s", "1e10"),
            ("c_u", "0"),
            ("road.kind", "step"),
            ("road.height", &(-h).to_string()),
            ("road.length", "1e-6"),
            ("road.start", "0"),
            // The first flight only (the wheel bounces back off the undamped tyre).
            ("t_end", "0.2"),
            // Body against wheel on k_s rings at 2.6 kHz: a step that samples it.
            ("dt", "2.5e-5"),
        ],
    );
    let m = simulate(&c).expect("drop").metrics;
    let g = hvrs_model::config::G;
    let delta = c.vehicle.static_wheel_load() / c.vehicle.k_u;
    let dt = c.sim.dt;
    let tau = delta * dt / h;
    let (u0, d0) = (g * tau / 2.0, g * tau * tau / 6.0);
    let t_flight = (-u0 + (u0 * u0 + 2.0 * g * (h - delta - d0)).sqrt()) / g;
    assert!(m.liftoffs >= 1);
    assert!(
        (m.longest_flight - t_flight).abs() <= 1e-4 * t_flight,
        "flight {} s vs analytic {t_flight} s",
        m.longest_flight
    );
    assert!(m.min_tyre_load == 0.0 && m.airborne_fraction > 0.5);
}

#[test]
fn lift_offs_are_located_like_the_stroke_stop_and_the_energy_balances() {
    let series = simulate(&cfg("paper-bench", &HARSH))
        .expect("series")
        .metrics;
    let mut audited = HARSH.to_vec();
    audited.push(("energy_audit", "true"));
    let r = simulate(&cfg("paper-bench", &audited)).expect("dyadic");
    let dyadic = r.metrics;
    assert!(series.liftoffs > 100, "{} lift-offs", series.liftoffs);
    assert!(series.liftoffs.abs_diff(dyadic.liftoffs) * 50 <= dyadic.liftoffs);
    for (name, a, b) in [
        (
            "airborne",
            series.airborne_fraction,
            dyadic.airborne_fraction,
        ),
        ("σ z̈_s", series.rms_body_acc, dyadic.rms_body_acc),
        (
            "σ s_d",
            series.rms_suspension_deflection,
            dyadic.rms_suspension_deflection,
        ),
        (
            "longest flight",
            series.longest_flight,
            dyadic.longest_flight,
        ),
    ] {
        assert!((a - b).abs() <= 2e-3 * b.abs(), "{name}: {a} vs {b}");
    }
    let a = r.audit.expect("audit");
    assert!(a.residual.abs() <= 1e-9 * a.road_work, "{a:?}");
    // The damper pulls the tyre off the road while still compressed: that spring energy is
    // the contact loss (none without tyre damping, checked in the next test).
    assert!(a.contact_loss > 0.0);
    assert!(series.min_tyre_load == 0.0 && series.tyre_tension_fraction == 0.0);
}

#[test]
fn without_tyre_damping_contact_changes_exchange_no_energy() {
    let mut sets = HARSH.to_vec();
    sets.extend([("energy_audit", "true"), ("c_u", "0"), ("t_end", "5")]);
    let r = simulate(&cfg("paper-bench", &sets)).expect("run");
    let a = r.audit.expect("audit");
    assert!(r.metrics.liftoffs > 10);
    assert!(a.contact_loss.abs() <= 1e-9 * a.road_work, "{a:?}");
    assert!(a.residual.abs() <= 1e-9 * a.road_work, "{a:?}");
}

#[test]
fn lift_off_runs_are_batched_to_the_bits_of_single_runs() {
    // The last configuration never lifts off (its a_w stays a superposition of the road's
    // unit responses all run, beside lanes that left it); the batch takes the responses from
    // the road's shared series or makes its own; the road starts at zero or raised.
    let sets: Vec<Vec<(&str, &str)>> = vec![
        HARSH.to_vec(),
        vec![("tyre", "unilateral"), ("class", "E"), ("speed_kmh", "100")],
        vec![
            ("tyre", "unilateral"),
            ("class", "D"),
            ("speed_kmh", "100"),
            ("k_h", "50000"),
        ],
        vec![("tyre", "unilateral"), ("class", "A"), ("speed_kmh", "20")],
    ];
    let configs: Vec<_> = sets
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.push(("t_end", "5"));
            cfg("paper-bench", &s)
        })
        .collect();
    let w = road_inputs(&configs[0]);
    for z0 in [0.0, 0.03] {
        let single: Vec<_> = configs.iter().map(|c| run_alone(c, &w, z0)).collect();
        assert!(single[0].liftoffs > 10);
        assert_eq!(single[3].liftoffs, 0);
        let dt = configs[0].sim.dt;
        let basis = hvrs_integrator::WkBasis::new(&w, dt, Method::Exact, z0 != 0.0).expect("fits");
        for bases in [vec![], vec![&basis]] {
            let mut engines: Vec<Engine> = configs
                .iter()
                .map(|c| Engine::new(c).expect("engine"))
                .collect();
            assert!(engines.iter_mut().all(|e| e.stops_batchable()));
            for (k, (b, s)) in run_batch(&mut engines, &w, z0, &bases)
                .iter()
                .zip(&single)
                .enumerate()
            {
                let shared = !bases.is_empty();
                assert_eq!(
                    b.as_ref().expect("batched"),
                    s,
                    "configuration {k}, z0 {z0}, shared {shared}"
                );
            }
        }
    }
}

#[test]
fn batches_of_every_event_row_count_give_the_bits_of_single_runs() {
    // A lane takes only the event rows its batch screens (0, 1, 2, 4 or 8, by the most events
    // any configuration's mode has), and a mode with fewer rows fills the rest with rows that
    // never fire: lanes of 2, 4 and 8 events side by side, each batch checked against single
    // runs.
    let rough = [("class", "E"), ("speed_kmh", "100"), ("t_end", "5")];
    let with = |extra: &[(&'static str, &'static str)]| {
        let mut s = rough.to_vec();
        s.extend_from_slice(extra);
        cfg("paper-bench", &s)
    };
    let all8 = with(&[("tyre", "unilateral"), ("bump_stops", "true")]);
    let tyre2 = with(&[("tyre", "unilateral"), ("l_h", "inf")]);
    let stop2 = with(&[]);
    let bump4 = with(&[("bump_stops", "true"), ("l_h", "inf")]);
    let tyre_stop4 = with(&[("tyre", "unilateral")]);
    let w = road_inputs(&stop2);
    let single = |c: &hvrs_model::config::Config| run_alone(c, &w, 0.0);
    let m8 = single(&all8);
    assert!(
        m8.bump_hits > 0 && m8.liftoffs > 0 && m8.impacts > 0,
        "{m8:?}"
    );
    for batch in [
        vec![&all8, &tyre2, &stop2, &bump4],
        vec![&tyre2, &stop2, &bump4],
        vec![&tyre_stop4, &tyre2],
        vec![&stop2, &tyre2],
    ] {
        let mut engines: Vec<Engine> = batch
            .iter()
            .map(|c| Engine::new(c).expect("engine"))
            .collect();
        assert!(engines.iter_mut().all(|e| e.stops_batchable()));
        let events: Vec<usize> = engines.iter().map(|e| e.plant().max_events()).collect();
        for (k, (b, c)) in run_batch(&mut engines, &w, 0.0, &[])
            .iter()
            .zip(&batch)
            .enumerate()
        {
            assert_eq!(
                b.as_ref().expect("batched"),
                &single(c),
                "configuration {k} of a batch with {events:?} events"
            );
        }
    }
}

#[test]
fn bump_stops_limit_the_stroke_and_their_energy_balances() {
    let base = [
        ("l_h", "inf"),
        ("road.kind", "bump"),
        ("road.height", "0.15"),
        ("road.length", "1.0"),
        ("road.start", "5"),
        ("speed_kmh", "40"),
        ("t_end", "4"),
    ];
    let free = simulate(&cfg("paper-bench", &base)).expect("free").metrics;
    assert!(
        free.peak_suspension_deflection > 0.1,
        "the bump must reach the stops"
    );
    let mut stops = base.to_vec();
    stops.extend([("bump_stops", "true"), ("energy_audit", "true")]);
    let r = simulate(&cfg("paper-bench", &stops)).expect("stops");
    let m = r.metrics;
    assert!(m.bump_hits >= 1 && m.peak_bump_force > 0.0, "{m:?}");
    assert!(m.peak_suspension_deflection < free.peak_suspension_deflection);
    let a = r.audit.expect("audit");
    assert!(
        a.residual.abs() <= 1e-9 * a.road_work.abs().max(a.dissipated),
        "{a:?}"
    );
    // The stop only pushes: wherever a sample is on it, its force k p + c ṗ is not negative.
    let c = cfg("paper-bench", &stops);
    let b = c.vehicle.bump_stops.expect("fitted");
    let mut e = Engine::new(&c).expect("engine");
    let mut road = road::source(&c.road, c.sim.dt, c.sim.steps).expect("road");
    let mut on = 0;
    let mut rec = |s: &hvrs_integrator::Sample| {
        let side = s.mode.bump_side();
        if side != 0.0 {
            on += 1;
            let pen = side * (s.x[0] - s.x[2]) - b.l_s;
            let f = b.k * pen + b.c * side * (s.x[3] - s.x[5]);
            assert!(f >= -1e-9 * b.k * b.l_s, "pulling {f} N at t = {}", s.t);
        }
        Ok(())
    };
    e.run(road.as_mut(), Some(&mut rec), 1).expect("recorded");
    assert!(on > 5, "{on} samples on the stops");
    // A stiff stop holds s_d nearer L_s = 0.1 m: the overshoot falls as 1/√k.
    stops.push(("k_bump", "5e7"));
    // Its contact rings at 182 Hz: a step that samples it.
    stops.push(("dt", "2.5e-4"));
    let stiff = simulate(&cfg("paper-bench", &stops))
        .expect("stiff")
        .metrics;
    let (soft_over, stiff_over) = (
        m.peak_suspension_deflection - 0.1,
        stiff.peak_suspension_deflection - 0.1,
    );
    assert!(soft_over > 0.0 && stiff_over > 0.0);
    assert!(stiff_over < 0.25 * soft_over, "{stiff_over} vs {soft_over}");
}

#[test]
fn a_pothole_is_the_bump_mirrored_and_both_settle() {
    let shape = |kind: &str| {
        cfg(
            "paper-bench",
            &[
                ("l_h", "inf"),
                ("road.kind", kind),
                ("road.height", "0.03"),
                ("road.length", "0.5"),
                ("road.start", "10"),
                ("t_end", "6"),
            ],
        )
    };
    let bump = simulate(&shape("bump")).expect("bump").metrics;
    let hole = simulate(&shape("pothole")).expect("pothole").metrics;
    // A linear system: the pothole's response is the bump's with the sign turned.
    for (name, a, b) in [
        ("peak z̈_s", bump.peak_body_acc, hole.peak_body_acc),
        (
            "peak s_d",
            bump.peak_suspension_deflection,
            hole.peak_suspension_deflection,
        ),
        ("σ z̈_s", bump.rms_body_acc, hole.rms_body_acc),
        ("VDV", bump.vdv_wk, hole.vdv_wk),
        ("settling", bump.settling_time, hole.settling_time),
    ] {
        assert!((a - b).abs() <= 1e-9 * a.abs(), "{name}: {a} vs {b}");
    }
    // The tyre force peaks above F_st on the bump and dips below it in the pothole by as much.
    let f_st = Plant::new(&shape("bump")).static_tyre_force;
    assert!(((bump.peak_tyre_load - f_st) - (f_st - hole.min_tyre_load)).abs() <= 1e-6 * f_st);
    assert!(
        bump.settling_time > 0.1 && bump.settling_time < 5.0,
        "{}",
        bump.settling_time
    );
    // A random road has no settling time.
    assert!(simulate(&cfg("paper-bench", &[]))
        .expect("random")
        .metrics
        .settling_time
        .is_nan());
}

#[test]
fn a_sequence_joins_its_segments() {
    let c = cfg(
        "paper-bench",
        &[
            ("l_h", "inf"),
            ("road.kind", "sequence"),
            ("road.segments", "C:50, flat:20, bump, flat:30"),
            ("road.height", "0.05"),
            ("road.length", "0.6"),
            ("t_end", "6"),
        ],
    );
    let h = hvrs_model::road::heights(&c.road, c.sim.dt, c.sim.steps).expect("heights");
    let speed = 60.0 / 3.6;
    let at = |x: f64| h[(x / speed / c.sim.dt).round() as usize];
    // Flat at the height the random part ended at, the bump on top of it, flat again after.
    let base = at(60.0);
    assert!((at(52.0) - base).abs() < 1e-12 && (at(69.9) - base).abs() < 1e-12);
    assert!((at(70.3) - base - 0.05).abs() < 1e-3, "{}", at(70.3) - base);
    assert!((at(90.0) - base).abs() < 1e-12);
    assert_eq!(c.road.obstacle_time(), Some(70.0 / speed));
    let m = simulate(&c).expect("run").metrics;
    assert!(m.settling_time.is_finite() && m.settling_time > 0.0);
}
