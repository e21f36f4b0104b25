//! ISO 2631-1 weighting inside runs: the stationary a_w against long weighted runs and against
//! an independent solve of the augmented Lyapunov equation; the weighted signal against the
//! filter's direct form; the comfort metrics' definitions on recorded samples.

use crate::common::*;
use hvrs_integrator::comfort::{coupling, WkStep};
use hvrs_model::comfort::{WkFilter, NF};
use hvrs_model::config::Method;
use nalgebra::{DMatrix, DVector};

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// a_w of a free run by the direct form of the augmented system: the filter's own state f
/// from rest, driven by the recorded vehicle states and the road inputs `w`.
fn direct_a_w(c: &Config, samples: &[hvrs_integrator::Sample], w: &[f64]) -> Vec<f64> {
    let p = Plant::new(c);
    let sys = p.mode_system(Mode::Free, c.absorber.c_s());
    let filter = WkFilter::new();
    let g = coupling(&sys.abar, &sys.body_acc, &filter, c.sim.dt, Method::Exact);
    let step = WkStep::new(&filter, c.sim.dt, Method::Exact);
    let mut f = [0.0; NF];
    samples
        .iter()
        .zip(w)
        .map(|(s, &wn)| {
            let a = step.output(&f);
            let x: [f64; 7] = std::array::from_fn(|i| s.x[i]);
            step.direct(&g, &mut f, &x, wn);
            a
        })
        .collect()
}

/// The largest gap between a direct a_w series and the recorded one.
fn worst_gap(direct: &[f64], samples: &[hvrs_integrator::Sample]) -> f64 {
    direct
        .iter()
        .zip(samples)
        .fold(0.0f64, |m, (a, s)| m.max((a - s.body_acc_wk).abs()))
}

#[test]
fn long_weighted_runs_reproduce_the_stationary_a_w() {
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let base = [("l_h", "inf"), ("t_end", "120"), ("t_warmup", "10")];
        let exact = stationary_rms(&cfg(preset, &base)).expect("stationary");
        assert!(exact.rms_body_acc_wk > 0.1 * exact.rms_body_acc);
        let mut aw = vec![];
        for seed in 0..16u64 {
            let s = seed.to_string();
            let mut sets = base.to_vec();
            sets.push(("seed", &s));
            aw.push(
                simulate(&cfg(preset, &sets))
                    .expect("run")
                    .metrics
                    .rms_body_acc_wk
                    .powi(2),
            );
        }
        let (m, se) = mean_se(&aw);
        let want = exact.rms_body_acc_wk.powi(2);
        assert!(
            (m - want).abs() < 4.0 * se,
            "{preset}: simulated a_w² {m:.6e} ± {se:.2e} vs stationary {want:.6e}"
        );
        assert!(
            se < 0.0125 * want,
            "{preset}: statistical error too large to judge"
        );
        // Weighting lowers the RMS: W_k < 1.05 everywhere and ≈ 0.5 at the body mode.
        assert!(exact.rms_body_acc_wk < exact.rms_body_acc);
    }
}

#[test]
fn the_block_solve_equals_doubling_on_the_augmented_system() {
    // Independent: the 15-state discrete system [x; f] with the direct coupling G of the
    // augmented exponential, its covariance summed by doubling.
    use hvrs_integrator::propagator::expm1;
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let c = cfg(preset, &[("l_h", "inf")]);
        let want = stationary_rms(&c).expect("stationary").rms_body_acc_wk;
        let p = Plant::new(&c);
        let sys = p.mode_system(Mode::Free, c.absorber.c_s());
        let dt = c.sim.dt;
        let e = expm1(&sys.abar, dt);
        let filter = WkFilter::new();
        let g = coupling(&sys.abar, &sys.body_acc, &filter, dt, Method::Exact);
        let step = WkStep::new(&filter, dt, Method::Exact);
        let n = 7 + NF;
        let mut phi = DMatrix::<f64>::zeros(n, n);
        let mut gam = DVector::<f64>::zeros(n);
        for i in 0..7 {
            for j in 0..7 {
                phi[(i, j)] = e[(i, j)] + if i == j { 1.0 } else { 0.0 };
            }
            gam[i] = e[(i, 7)];
        }
        for i in 0..NF {
            for j in 0..7 {
                phi[(7 + i, j)] = g[j][i];
            }
            gam[7 + i] = g[7][i];
            let b = 2 * (i / 2);
            phi[(7 + i, 7 + i)] = 1.0;
            phi[(7 + i, 7 + b)] += step.e[i][0];
            phi[(7 + i, 7 + b + 1)] += step.e[i][1];
        }
        let var_w = c.road.intensity() / dt;
        let mut pm = &gam * gam.transpose() * var_w;
        let mut a = phi.clone();
        for _ in 0..60 {
            let inc = &a * &pm * a.transpose();
            pm += &inc;
            if inc.amax() <= 1e-17 * pm.amax() {
                break;
            }
            a = &a * &a;
        }
        let cf = DVector::from_fn(n, |i, _| if i >= 7 { filter.c[i - 7] } else { 0.0 });
        let got = (cf.transpose() * &pm * &cf)[(0, 0)].sqrt();
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "{preset}: doubling {got} vs block solve {want}"
        );
    }
}

#[test]
fn recorded_a_w_follows_the_filter_direct_form_and_its_metrics_their_definitions() {
    // A stroke-limited run with impacts: the recorded a_w against the direct form driven by
    // the recorded state is only possible without impacts, so this is the free HVRS; the
    // metrics are then recomputed from the recorded samples.
    let c = cfg(
        "paper-bench",
        &[("l_h", "inf"), ("t_end", "5"), ("t_warmup", "0")],
    );
    let mut e = Engine::new(&c).expect("engine");
    let mut road = road::source(&c.road, c.sim.dt, c.sim.steps).expect("road");
    let mut samples = vec![];
    let mut rec = |s: &hvrs_integrator::Sample| {
        samples.push(*s);
        Ok(())
    };
    let report = e.run(road.as_mut(), Some(&mut rec), 1).expect("run");
    let m = report.metrics;
    let direct = direct_a_w(&c, &samples, &road_inputs(&c));
    let size = direct.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let worst = worst_gap(&direct, &samples);
    assert!(worst <= 1e-10 * size, "a_w: {worst:e} of {size:e}");
    let a: Vec<f64> = samples.iter().map(|s| s.body_acc_wk).collect();
    let n = a.len() as f64;
    let rms = (a.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    let vdv = (a.iter().map(|v| v.powi(4)).sum::<f64>() * c.sim.dt).powf(0.25);
    let peak = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The 1 s running RMS by its definition, window by window.
    let w = (1.0 / c.sim.dt).round() as usize;
    let run_max = (0..a.len())
        .map(|k| {
            a[k.saturating_sub(w - 1)..=k]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                / w as f64
        })
        .fold(0.0f64, f64::max);
    for (name, got, want) in [
        ("a_w", m.rms_body_acc_wk, rms),
        ("VDV", m.vdv_wk, vdv),
        ("MTVV", m.mtvv_wk, run_max.sqrt()),
        ("crest factor", m.crest_factor_wk, peak / rms),
    ] {
        assert!((got - want).abs() <= 1e-9 * want, "{name}: {got} vs {want}");
    }
    // A 5 s run: VDV is about a_w · T^¼ for a stationary signal.
    assert!((m.vdv_wk / (m.rms_body_acc_wk * 5f64.powf(0.25)) - 1.0).abs() < 0.5);
}

#[test]
fn impacts_reach_the_weighted_acceleration_as_shocks() {
    // The same road with and without the HVRS stroke limit: the impacts' velocity jumps raise
    // the crest factor and the VDV far more than a_w.
    let free = simulate(&cfg("paper-bench", &[("l_h", "inf")]))
        .expect("free")
        .metrics;
    let hit = simulate(&cfg("paper-bench", &[])).expect("limited").metrics;
    assert!(hit.impacts > 50, "{} impacts", hit.impacts);
    assert!(
        hit.crest_factor_wk > free.crest_factor_wk,
        "{} vs {}",
        hit.crest_factor_wk,
        free.crest_factor_wk
    );
    assert!(hit.vdv_wk > free.vdv_wk);
    // Dyadic location (the energy audit, events to dt/2^24) and the series agree on the
    // weighted metrics (the stop statistics agree to 2e-3, see the stops tests).
    let audit = simulate(&cfg("paper-bench", &[("energy_audit", "true")]))
        .expect("audit")
        .metrics;
    for (name, a, b) in [
        ("a_w", audit.rms_body_acc_wk, hit.rms_body_acc_wk),
        ("VDV", audit.vdv_wk, hit.vdv_wk),
    ] {
        assert!(
            (a - b).abs() <= 1e-4 * b,
            "{name}: dyadic {a} vs series {b}"
        );
    }
}

#[test]
fn comfort_off_reports_no_number() {
    let m = simulate(&cfg("paper-bench", &[("comfort", "false"), ("t_end", "2")]))
        .expect("run")
        .metrics;
    assert!(m.rms_body_acc_wk.is_nan() && m.vdv_wk.is_nan());
    let on = simulate(&cfg("paper-bench", &[("t_end", "2")]))
        .expect("run")
        .metrics;
    // The other metrics have the same bits either way.
    assert_eq!(m.rms_body_acc.to_bits(), on.rms_body_acc.to_bits());
    assert_eq!(m.impacts, on.impacts);
}

#[test]
fn a_w_by_superposition_follows_the_direct_form_from_a_raised_road_and_batches_to_its_bits() {
    // A linear run's a_w is the superposition of the road's unit responses: R through the
    // input column and, from a road that starts off zero, Q from the rest state g₀ = −X z₀
    // (the vehicle starts at rest on the raised road, so g₀ is rounding: the filter sees no
    // motion from the start itself). The direct form of the augmented system (f at rest,
    // driven by the recorded state) checks the sum, the raised start's first steps included.
    let c = cfg(
        "paper-bench",
        &[("l_h", "inf"), ("t_end", "3"), ("t_warmup", "0")],
    );
    let w = road_inputs(&c);
    let z0 = 0.05;
    let mut e = Engine::new(&c).expect("engine");
    let mut samples = vec![];
    let mut rec = |s: &hvrs_integrator::Sample| {
        samples.push(*s);
        Ok(())
    };
    let mut road = hvrs_integrator::SliceRoad::new(&w, z0);
    let single = e.run(&mut road, Some(&mut rec), 1).expect("run").metrics;
    let direct = direct_a_w(&c, &samples, &w);
    let peak = |a: &[f64]| a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (size, early) = (peak(&direct), peak(&direct[..200]));
    let worst = worst_gap(&direct, &samples);
    assert!(worst <= 1e-10 * size, "a_w: {worst:e} of {size:e}");
    assert!(
        early > 1e-3 * size,
        "the first 0.2 s must carry a_w to check: {early:e}"
    );
    // The batch takes the same superposition, with the road's shared series or its own.
    // Lane 0 is the run above; the others differ in k_h.
    let mut engines: Vec<Engine> = (0..3)
        .map(|i| {
            let k_h = format!("{}", 20000.0 + 5000.0 * i as f64);
            let mut sets = vec![("l_h", "inf"), ("t_end", "3"), ("t_warmup", "0")];
            if i > 0 {
                sets.push(("k_h", &k_h));
            }
            Engine::new(&cfg("paper-bench", &sets)).expect("engine")
        })
        .collect();
    let kernels: Vec<_> = engines
        .iter_mut()
        .map(|e| e.linear_kernel().expect("linear"))
        .collect();
    let basis = hvrs_integrator::WkBasis::new(&w, c.sim.dt, Method::Exact, true).expect("fits");
    let dt = c.sim.dt;
    let shared = hvrs_integrator::batch::run_batch(&kernels, &w, z0, 0, dt, &[&basis]);
    let own = hvrs_integrator::batch::run_batch(&kernels, &w, z0, 0, dt, &[]);
    for (l, e) in engines.iter_mut().enumerate() {
        let mut road = hvrs_integrator::SliceRoad::new(&w, z0);
        let alone = e.run(&mut road, None, 1).expect("run").metrics;
        let (a, b) = (shared[l].expect("finite").0, own[l].expect("finite").0);
        assert_eq!(a, alone, "lane {l}, shared series");
        assert_eq!(b, alone, "lane {l}, the batch's own series");
    }
    assert_eq!(shared[0].expect("finite").0, single);
}
