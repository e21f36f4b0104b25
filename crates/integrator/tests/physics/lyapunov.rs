//! Stationary statistics: long runs against the exact Lyapunov RMS, the discrete equation against the continuous one, two solvers against each other, the paper's Table 6 direction.

use crate::common::*;

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn long_runs_reproduce_lyapunov_rms_for_both_layouts() {
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let base = [("l_h", "inf"), ("t_end", "120"), ("t_warmup", "10")];
        let exact = stationary_rms(&cfg(preset, &base)).expect("stationary");
        let (mut acc, mut load, mut defl, mut pow) = (vec![], vec![], vec![], vec![]);
        for seed in 0..16u64 {
            let s = seed.to_string();
            let mut sets = base.to_vec();
            sets.push(("seed", &s));
            let m = simulate(&cfg(preset, &sets)).expect("run").metrics;
            // Variances are what average without bias across runs.
            acc.push(m.rms_body_acc.powi(2));
            load.push(m.rms_rel_dynamic_load.powi(2));
            defl.push(m.rms_suspension_deflection.powi(2));
            pow.push(m.mean_power);
        }
        for (name, runs, want) in [
            ("body acc", &acc, exact.rms_body_acc.powi(2)),
            ("rel load", &load, exact.rms_rel_dynamic_load.powi(2)),
            ("deflection", &defl, exact.rms_suspension_deflection.powi(2)),
            ("power", &pow, exact.mean_power),
        ] {
            let (m, se) = mean_se(runs);
            assert!(
                (m - want).abs() < 4.0 * se,
                "{preset} {name}: simulated {m:.6e} ± {se:.2e} vs Lyapunov {want:.6e}"
            );
            // The test must be able to fail: a 5 % error would be many standard errors away.
            assert!(
                se < 0.0125 * want,
                "{preset} {name}: statistical error too large to judge"
            );
        }
    }
}

#[test]
fn discrete_lyapunov_tends_to_the_continuous_one() {
    // s_d has no feedthrough: held-noise RMS → continuous RMS as dt → 0, at first order.
    let mut sd = Row9::zeros();
    sd[ZS] = 1.0;
    sd[ZU] = -1.0;
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let c = cfg(preset, &[("l_h", "inf")]);
        let plant = Plant::new(&c);
        let p = continuous_covariance(&plant, c.absorber.c_s(), 1.0).expect("solvable");
        let cont = output_rms(&p, &sd, 0.0);
        let e1 = (stationary_rms(&cfg(preset, &[("l_h", "inf"), ("dt", "0.001")]))
            .expect("rms")
            .rms_suspension_deflection
            - cont)
            .abs();
        let e2 = (stationary_rms(&cfg(preset, &[("l_h", "inf"), ("dt", "0.0005")]))
            .expect("rms")
            .rms_suspension_deflection
            - cont)
            .abs();
        assert!(e1 / cont < 0.01, "{preset}: {e1} vs {cont}");
        assert!(
            e2 < 0.7 * e1,
            "{preset}: error must shrink with dt ({e1} → {e2})"
        );
    }
}

#[test]
fn direct_and_doubling_lyapunov_solutions_agree() {
    use hvrs_integrator::lyapunov::{discrete_covariance, discrete_covariance_direct};
    use hvrs_integrator::propagator::{dyadic_expm1, expm1};
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let c = cfg(preset, &[("l_h", "inf")]);
        let p = Plant::new(&c);
        let sys = p.mode_system(Mode::Free, c.absorber.c_s());
        let (e_fast, e_table) = (expm1(&sys.abar, 1e-3), dyadic_expm1(&sys.abar, 1e-3)[0]);
        assert!(
            (e_fast - e_table).amax() < 1e-13 * e_table.amax().max(1.0),
            "two exponentials agree"
        );
        let phi = nalgebra::SMatrix::<f64, 7, 7>::identity() + e_fast.fixed_view::<7, 7>(0, 0);
        let gamma: nalgebra::SVector<f64, 7> = e_fast.fixed_view::<7, 1>(0, 7).into_owned();
        let active: Vec<usize> = (0..7)
            .filter(|&i| p.has_node() || (i != 1 && i != 4))
            .collect();
        let a = discrete_covariance(&phi, &gamma, 1000.0).expect("doubling");
        let b = discrete_covariance_direct(&phi, &gamma, 1000.0, &active).expect("direct");
        assert!(
            (a - b).amax() < 1e-9 * a.amax(),
            "{preset}: {}",
            (a - b).amax() / a.amax()
        );
    }
}

/// The block solve (road, road–vehicle, vehicle) against the plain Kronecker solve of all 49
/// entries of `P − Φ P Φᵀ = γ γᵀ var_w` (nalgebra's dense LU), over dt and k_h, with the
/// residual of each: a dropped coupling term between the blocks would show at 1e-3 or more.
#[test]
fn block_lyapunov_solve_equals_the_full_kronecker_solve() {
    use hvrs_integrator::lyapunov::discrete_covariance_direct;
    use hvrs_integrator::propagator::expm1;
    use nalgebra::{DMatrix, DVector};
    for preset in ["paper-bench-traditional", "paper-bench"] {
        for (dt, k_h) in [("0.001", "30000"), ("0.0005", "100000"), ("0.002", "5000")] {
            let c = cfg(preset, &[("l_h", "inf"), ("dt", dt), ("k_h", k_h)]);
            let p = Plant::new(&c);
            let sys = p.mode_system(Mode::Free, c.absorber.c_s());
            let e = expm1(&sys.abar, c.sim.dt);
            let active: Vec<usize> = (0..7)
                .filter(|&i| p.has_node() || (i != 1 && i != 4))
                .collect();
            let n = active.len();
            let phi = DMatrix::from_fn(n, n, |i, j| {
                e[(active[i], active[j])] + if i == j { 1.0 } else { 0.0 }
            });
            let gamma = DVector::from_fn(n, |i, _| e[(active[i], 7)]);
            let var_w = 1.0 / c.sim.dt;
            let kron = DMatrix::identity(n * n, n * n) - phi.kronecker(&phi);
            let q = &gamma * gamma.transpose() * var_w;
            let full = kron
                .lu()
                .solve(&DVector::from_column_slice(q.as_slice()))
                .expect("full solve");
            let phi7 = nalgebra::SMatrix::<f64, 7, 7>::identity() + e.fixed_view::<7, 7>(0, 0);
            let gamma7: nalgebra::SVector<f64, 7> = e.fixed_view::<7, 1>(0, 7).into_owned();
            let block = discrete_covariance_direct(&phi7, &gamma7, var_w, &active).expect("block");
            let mut worst: f64 = 0.0;
            for (jj, &j) in active.iter().enumerate() {
                for (ii, &i) in active.iter().enumerate() {
                    let scale = (full[ii * n + ii] * full[jj * n + jj]).sqrt();
                    worst = worst.max((block[(i, j)] - full[jj * n + ii]).abs() / scale);
                }
            }
            assert!(worst < 1e-9, "{preset} dt={dt} k_h={k_h}: {worst:e}");
            let resid =
                block - phi7 * block * phi7.transpose() - gamma7 * gamma7.transpose() * var_w;
            assert!(
                resid.amax() < 1e-12 * block.amax(),
                "{preset}: residual {:e}",
                resid.amax()
            );
        }
    }
}

/// The block solve relies on the road not feeling the vehicle: a Φ whose road row is coupled
/// to the vehicle is refused, not solved wrongly.
#[test]
fn lyapunov_solve_refuses_a_road_row_coupled_to_the_vehicle() {
    use hvrs_integrator::lyapunov::discrete_covariance_direct;
    use hvrs_integrator::propagator::expm1;
    let c = cfg("paper-bench", &[("l_h", "inf")]);
    let p = Plant::new(&c);
    let sys = p.mode_system(Mode::Free, c.absorber.c_s());
    let e = expm1(&sys.abar, 1e-3);
    let mut phi = nalgebra::SMatrix::<f64, 7, 7>::identity() + e.fixed_view::<7, 7>(0, 0);
    let gamma: nalgebra::SVector<f64, 7> = e.fixed_view::<7, 1>(0, 7).into_owned();
    let all: Vec<usize> = (0..7).collect();
    assert!(discrete_covariance_direct(&phi, &gamma, 1000.0, &all).is_some());
    phi[(6, 0)] = 1e-6;
    assert!(discrete_covariance_direct(&phi, &gamma, 1000.0, &all).is_none());
}

#[test]
fn hvrs_lowers_body_acceleration_and_tyre_load_as_the_paper_reports() {
    let t = stationary_rms(&cfg("paper-bench-traditional", &[])).expect("t");
    let h = stationary_rms(&cfg("paper-bench", &[("l_h", "inf")])).expect("h");
    assert!(h.rms_body_acc < 0.75 * t.rms_body_acc);
    assert!(h.rms_rel_dynamic_load < t.rms_rel_dynamic_load);
    // Table 6 accelerations match the unit-intensity stationary values within 0.5 %.
    assert!(
        (t.rms_body_acc - 2.7963).abs() / 2.7963 < 0.005,
        "{}",
        t.rms_body_acc
    );
    assert!(
        (h.rms_body_acc - 1.8912).abs() / 1.8912 < 0.005,
        "{}",
        h.rms_body_acc
    );
}

#[test]
fn iso_intensity_halves_the_variance_of_unit_intensity() {
    let u = stationary_rms(&cfg("paper-bench", &[("l_h", "inf")])).expect("u");
    let i =
        stationary_rms(&cfg("paper-bench", &[("l_h", "inf"), ("intensity", "iso")])).expect("i");
    assert!((u.rms_suspension_deflection / i.rms_suspension_deflection - 2f64.sqrt()).abs() < 1e-9);
}
