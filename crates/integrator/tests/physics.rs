//! Physics checks a reviewer would ask for: stationary RMS against Lyapunov, convergence order,
//! limits that reproduce simpler models, energy balance, impacts, the ISO road spectrum.

mod common;

use common::{cfg, road_inputs, welch};
use hvrs_integrator::engine::plastic_impact;
use hvrs_integrator::lyapunov::{continuous_covariance, output_rms, stationary_rms};
use hvrs_integrator::{simulate, Engine, SimError};
use hvrs_model::config::RoadSpec;
use hvrs_model::plant::{Mode, Plant, Row9, ZS, ZU};
use hvrs_model::road;
use nalgebra::{Complex, Matrix3, Vector3};

/// Mean and standard error over independent runs of a metric.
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

fn final_state(preset: &str, sets: &[(&str, &str)]) -> nalgebra::SVector<f64, 7> {
    simulate(&cfg(preset, sets)).expect("run").final_state
}

#[test]
fn rk4_converges_at_fourth_order_to_the_exact_discretisation() {
    // Same held inputs at each dt, so RK4 − exact is RK4's truncation error alone.
    let mut errs = vec![];
    for dt in ["0.002", "0.001", "0.0005"] {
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
fn unlimited_stroke_gives_the_free_hvrs_run_to_the_bit() {
    let free = simulate(&cfg("paper-bench", &[("l_h", "inf")])).expect("free");
    let far = simulate(&cfg("paper-bench", &[("l_h", "10")])).expect("far stop");
    assert_eq!(free.metrics, far.metrics);
    assert_eq!(free.final_state, far.final_state);
    assert_eq!(far.metrics.impacts, 0);
}

#[test]
fn vanishing_stroke_approaches_traditional_with_node_mass_on_the_wheel() {
    let m_u = 43.5 + 0.261;
    let trad = simulate(&cfg(
        "paper-bench-traditional",
        &[("m_u", &m_u.to_string())],
    ))
    .expect("trad")
    .metrics;
    let locked = simulate(&cfg("paper-bench", &[("l_h", "1e-6")]))
        .expect("locked")
        .metrics;
    for (a, b, name) in [
        (locked.rms_body_acc, trad.rms_body_acc, "acc"),
        (
            locked.rms_rel_dynamic_load,
            trad.rms_rel_dynamic_load,
            "load",
        ),
        (
            locked.rms_suspension_deflection,
            trad.rms_suspension_deflection,
            "defl",
        ),
    ] {
        assert!(
            (a - b).abs() / b < 0.01,
            "{name}: L_h → 0 {a} vs traditional {b}"
        );
    }
    assert!(
        locked.stop_time_fraction > 0.9,
        "{}",
        locked.stop_time_fraction
    );
}

#[test]
fn locked_mode_dynamics_equal_traditional_with_summed_wheel_mass() {
    let h = Plant::new(&cfg("paper-bench", &[]));
    let m_u = (43.5 + 0.261).to_string();
    let t = Plant::new(&cfg("paper-bench-traditional", &[("m_u", &m_u)]));
    let lock = h.mode_system(Mode::LockedUpper, 1274.7);
    let trad = t.mode_system(Mode::Free, 1274.7);
    // A state on the stop: z_h = z_u + L_h, ż_h = ż_u.
    let mut z = nalgebra::SVector::<f64, 9>::from_column_slice(&[
        0.013, 0.0, -0.004, 0.31, 0.0, -0.52, 0.007, 0.8, 1.0,
    ]);
    let mut zt = z;
    z[1] = z[2] + 0.01;
    z[4] = z[5];
    zt[1] = 0.0;
    zt[4] = 0.0;
    let (a, b) = (lock.abar * z, trad.abar * zt);
    for i in [3, 5] {
        assert!(
            (a[i] - b[i]).abs() < 1e-9 * b[i].abs().max(1.0),
            "row {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
    assert!((a[4] - a[5]).abs() < 1e-9, "node must move with the wheel");
}

#[test]
fn no_inerter_no_hvrs_is_the_classic_quarter_car() {
    // Textbook transmissibility with c_u = 0: Z_s/Z_r = k_u (cs+k) / [(m_s s²+cs+k)(m_u s²+cs+k+k_u) − (cs+k)²].
    let c = cfg(
        "paper-bench-traditional",
        &[("m_r", "0"), ("c_u", "0"), ("c_s", "1500")],
    );
    let form = Plant::new(&c).matrix_form(Mode::Free, 1500.0);
    let (ms, mu, ks, ku, cs) = (312.5, 43.5, 20000.0, 180000.0, 1500.0);
    for f in [0.5, 1.13, 3.0, 7.2, 15.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        let s = Complex::new(0.0, w);
        let want = ku * (cs * s + ks)
            / ((ms * s * s + cs * s + ks) * (mu * s * s + cs * s + ks + ku)
                - (cs * s + ks) * (cs * s + ks));
        let dynm: Matrix3<Complex<f64>> = form.m.map(|v| Complex::new(v, 0.0)) * (s * s)
            + form.c.map(|v| Complex::new(v, 0.0)) * s
            + form.k.map(|v| Complex::new(v, 0.0));
        let rhs: Vector3<Complex<f64>> = form.k_road.map(|v| Complex::new(v, 0.0))
            + form.c_road.map(|v| Complex::new(v, 0.0)) * s;
        let x = dynm.lu().solve(&rhs).expect("solve");
        assert!(
            (x[0] - want).norm() < 1e-10 * want.norm(),
            "f = {f}: {} vs {}",
            x[0],
            want
        );
    }
    // And in time: the steady 1 Hz sine response has the textbook amplitude.
    let run = cfg(
        "paper-bench-traditional",
        &[
            ("m_r", "0"),
            ("c_u", "0"),
            ("c_s", "1500"),
            ("road.kind", "sine"),
            ("amplitude", "0.01"),
            ("frequency", "1"),
            ("t_end", "30"),
            ("t_warmup", "20"),
            ("dt", "0.0005"),
        ],
    );
    let s = Complex::new(0.0, 2.0 * std::f64::consts::PI);
    let h = ku * (cs * s + ks)
        / ((ms * s * s + cs * s + ks) * (mu * s * s + cs * s + ks + ku)
            - (cs * s + ks) * (cs * s + ks));
    let acc_amp = 0.01 * h.norm() * (2.0 * std::f64::consts::PI).powi(2);
    let m = simulate(&run).expect("run").metrics;
    assert!(
        (m.rms_body_acc * 2f64.sqrt() - acc_amp).abs() / acc_amp < 0.005,
        "{} vs {}",
        m.rms_body_acc * 2f64.sqrt(),
        acc_amp
    );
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
    for dt in ["0.002", "0.001", "0.0005"] {
        let sets = [
            ("l_h", "inf"),
            ("energy_audit", "true"),
            ("method", "rk4"),
            ("dt", dt),
            ("t_end", "2"),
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

fn band_check(
    heights: &[f64],
    dt: f64,
    speed: f64,
    class: hvrs_model::config::RoadClass,
    factor: f64,
) {
    let (f, p) = welch(heights, 1.0 / dt, 1 << 15);
    // Third-octave bands between 0.05 and 2 cycle/m: band power vs the ISO integral.
    let mut lo = 0.05;
    while lo < 2.0 {
        let hi = lo * 2f64.powf(1.0 / 3.0);
        let df = f[1] - f[0];
        let got: f64 = f
            .iter()
            .zip(&p)
            .filter(|(fi, _)| **fi / speed >= lo && **fi / speed < hi)
            .map(|(_, pi)| pi * df)
            .sum();
        let want = factor * class.g_d_n0() * 0.01 * (1.0 / lo - 1.0 / hi); // ∫ G0 n0² n⁻² dn
        assert!(
            (got / want - 1.0).abs() < 0.10,
            "band {lo:.3}–{hi:.3} cycle/m: {got:.3e} vs {want:.3e}"
        );
        lo = hi;
    }
}

#[test]
fn harmonic_road_has_the_iso_spectrum() {
    let c = cfg(
        "paper-bench",
        &[
            ("road.kind", "iso-harmonic"),
            ("harmonics", "2000"),
            ("t_end", "600"),
        ],
    );
    let speed = 60.0 / 3.6;
    let z = road::heights(&c.road, c.sim.dt, c.sim.steps).expect("heights");
    if let RoadSpec::IsoHarmonic { class, .. } = c.road {
        band_check(&z, c.sim.dt, speed, class, 1.0);
    }
}

#[test]
fn filtered_road_with_iso_intensity_has_the_iso_spectrum_above_n00() {
    let c = cfg(
        "paper-bench",
        &[("intensity", "iso"), ("t_end", "1200"), ("n00", "0.001")],
    );
    let z = road::heights(&c.road, c.sim.dt, c.sim.steps).expect("heights");
    if let RoadSpec::IsoFiltered { class, .. } = c.road {
        band_check(&z, c.sim.dt, 60.0 / 3.6, class, 1.0);
    }
}

#[test]
fn same_seed_same_bits_other_seed_other_road() {
    let a = simulate(&cfg("paper-bench", &[])).expect("a");
    let b = simulate(&cfg("paper-bench", &[])).expect("b");
    let c = simulate(&cfg("paper-bench", &[("seed", "2")])).expect("c");
    assert_eq!(a, b);
    assert_ne!(a.metrics.rms_body_acc, c.metrics.rms_body_acc);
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
        ],
    ))
    .expect("stiff")
    .metrics;
    assert!(stiff.rms_hvrs_deflection < r.metrics.rms_hvrs_deflection);
}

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
fn modal_frequencies_match_the_spec() {
    let modes = |preset: &str, sets: &[(&str, &str)]| -> Vec<f64> {
        let p = Plant::new(&cfg(preset, sets));
        let mut f: Vec<f64> =
            hvrs_integrator::stability::eigenvalues(&p.mode_system(Mode::Free, 1274.7).abar)
                .iter()
                .filter(|l| l.im > 1e-6)
                .map(|l| l.norm() / (2.0 * std::f64::consts::PI))
                .collect();
        f.sort_by(f64::total_cmp);
        f
    };
    let t = modes("paper-bench-traditional", &[]);
    let h = modes("paper-bench", &[("l_h", "inf")]);
    for (got, want) in t
        .iter()
        .zip([1.13, 7.23])
        .chain(h.iter().zip([1.21, 3.32, 11.6]))
    {
        assert!(
            (got - want).abs() / want < 0.02,
            "mode {got:.3} Hz vs SPEC {want} Hz (t {t:?}, h {h:?})"
        );
    }
    // m_r = 0: the node's real eigenvalue near −(c_s + c_h)/m_h ≈ −5900 1/s.
    let p = Plant::new(&cfg("paper-bench", &[("m_r", "0")]));
    let fast = hvrs_integrator::stability::eigenvalues(&p.mode_system(Mode::Free, 1274.7).abar)
        .iter()
        .map(|l| l.re)
        .fold(0.0, f64::min);
    assert!((fast + 5900.0).abs() < 100.0, "{fast}");
}

#[test]
fn frequency_response_integrates_to_the_lyapunov_variance() {
    use hvrs_integrator::freq::{log_grid, response};
    for preset in ["paper-bench-traditional", "paper-bench"] {
        let c = cfg(preset, &[("l_h", "inf")]);
        let (a, b) = c.road.filter();
        let f = log_grid(1e-3, 2e3, 40_000);
        let r = response(&c, &f);
        let sd = r.channel("suspension_deflection").expect("channel");
        // Unit two-sided intensity: one-sided PSD of b·w is 2 b²; the filter passes ω²/(ω²+a²).
        let mut var = 0.0;
        for i in 1..f.len() {
            let s = |k: usize| {
                let w = 2.0 * std::f64::consts::PI * f[k];
                sd[k] * sd[k] * 2.0 * b * b * w * w / (w * w + a * a)
            };
            var += 0.5 * (s(i) + s(i - 1)) * (f[i] - f[i - 1]);
        }
        let p = continuous_covariance(&Plant::new(&c), c.absorber.c_s(), 1.0).expect("lyap");
        let mut row = Row9::zeros();
        row[ZS] = 1.0;
        row[ZU] = -1.0;
        let want = output_rms(&p, &row, 0.0);
        assert!(
            (var.sqrt() - want).abs() / want < 2e-3,
            "{preset}: ∫|H|²S = {} vs Lyapunov {want}",
            var.sqrt()
        );
    }
}

#[test]
fn stroke_limited_response_weights_between_hvrs_and_traditional() {
    use hvrs_integrator::freq::{crossings, log_grid, peaks, response, stroke_limited};
    let f = log_grid(0.1, 100.0, 2000);
    let h = cfg("paper-bench", &[]);
    let (lim, p) = stroke_limited(&h, &f, 0.1);
    let free = response(&h, &f);
    let t = response(&cfg("paper-bench-traditional", &[]), &f);
    assert!(p.iter().all(|&x| (0.0..=1.0).contains(&x)) && p.iter().any(|&x| x < 1.0));
    let acc = |r: &hvrs_integrator::freq::Response| r.channel("body_acc").expect("ch").to_vec();
    for i in 0..f.len() {
        let (lo, hi) = (acc(&free)[i].min(acc(&t)[i]), acc(&free)[i].max(acc(&t)[i]));
        assert!(acc(&lim)[i] >= lo * (1.0 - 1e-12) && acc(&lim)[i] <= hi * (1.0 + 1e-12));
    }
    let unlimited = stroke_limited(&cfg("paper-bench", &[("l_h", "inf")]), &f, 0.1).0;
    assert_eq!(unlimited, free);
    // The traditional body-acceleration response peaks at its two main frequencies.
    let pk = peaks(&f, &acc(&t));
    assert!(
        pk.len() >= 2 && (pk[0].0 - 1.1).abs() < 0.2 && (pk[1].0 - 7.0).abs() < 1.0,
        "{pk:?}"
    );
    assert!(!crossings(&f, &acc(&free), &acc(&t)).is_empty());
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

#[test]
fn dyno_without_backlash_gives_the_linear_damper_force() {
    use hvrs_integrator::dyno::{run, DynoSpec};
    let sp = DynoSpec {
        c_s: 1274.7,
        m_r: 58.78,
        hvrs: None,
        amplitude: 0.05,
        frequency: 1.0,
        backlash: 0.0,
        contact_stiffness: 1e8,
        dt: 2e-5,
        settle_cycles: 3,
    };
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
    let with = run(&DynoSpec {
        hvrs: Some((0.261, 30000.0, 268.0)),
        ..fast
    });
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
    let slow = run(&DynoSpec {
        hvrs: Some((0.261, 30000.0, 268.0)),
        ..sp
    });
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
fn stop_event_batches_give_the_bits_of_single_runs() {
    use hvrs_integrator::stops::run_batch;
    use hvrs_integrator::SliceRoad;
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
    let single: Vec<_> = configs
        .iter()
        .map(|c| {
            let mut e = Engine::new(c).expect("engine");
            e.run(&mut SliceRoad::new(&w, 0.0), None, 1)
                .expect("run")
                .metrics
        })
        .collect();
    assert!(single[0].impacts > 100 && single[1].impacts > single[0].impacts);
    for take in [configs.len(), 2] {
        let mut engines: Vec<Engine> = configs[..take]
            .iter()
            .map(|c| Engine::new(c).expect("engine"))
            .collect();
        assert!(engines.iter_mut().all(|e| e.stops_batchable()));
        let batch = run_batch(&mut engines, &w, 0.0);
        for (k, (b, s)) in batch.iter().zip(&single).enumerate() {
            assert_eq!(
                b.as_ref().expect("batched"),
                s,
                "configuration {k} of {take}"
            );
        }
    }
    // RK4, the audit and a free HVRS are not batched here.
    for sets in [
        vec![("method", "rk4")],
        vec![("energy_audit", "true")],
        vec![("l_h", "inf")],
    ] {
        let mut e = Engine::new(&cfg("paper-bench", &sets)).expect("engine");
        assert!(!e.stops_batchable(), "{sets:?}");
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
