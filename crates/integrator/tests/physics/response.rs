//! Modes and frequency responses: modal frequencies against SPEC, |H|² integrated against Lyapunov, the P(H) weighting.

use crate::common::*;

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
    for PaperModes {
        preset,
        sets,
        hz: want,
    } in paper_modes()
    {
        let got = modes(preset, sets);
        assert_eq!(got.len(), want.len(), "{preset}: {got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - w).abs() / w < 0.02,
                "{preset}: mode {g:.3} Hz vs SPEC {w} Hz ({got:?})"
            );
        }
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
        let r = response(&c, &f).expect("passive");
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
    let (lim, p) = stroke_limited(&h, &f, 0.1).expect("passive");
    let free = response(&h, &f).expect("passive");
    let t = response(&cfg("paper-bench-traditional", &[]), &f).expect("passive");
    assert!(p.iter().all(|&x| (0.0..=1.0).contains(&x)) && p.iter().any(|&x| x < 1.0));
    let acc = |r: &hvrs_integrator::freq::Response| r.channel("body_acc").expect("ch").to_vec();
    for i in 0..f.len() {
        let (lo, hi) = (acc(&free)[i].min(acc(&t)[i]), acc(&free)[i].max(acc(&t)[i]));
        assert!(acc(&lim)[i] >= lo * (1.0 - 1e-12) && acc(&lim)[i] <= hi * (1.0 + 1e-12));
    }
    let unlimited = stroke_limited(&cfg("paper-bench", &[("l_h", "inf")]), &f, 0.1)
        .expect("passive")
        .0;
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
fn the_sweep_rows_body_acceleration_is_the_stroke_limited_channel_bit_for_bit() {
    use hvrs_integrator::freq::{log_grid, stroke_limited, stroke_limited_body_acc};
    let f = log_grid(0.2, 40.0, 400);
    let channel = |c: &hvrs_model::Config| {
        let (r, _) = stroke_limited(c, &f, 0.1).expect("passive");
        r.channel("body_acc").expect("ch").to_vec()
    };
    // Rows of one vehicle share the traditional response kept per thread; a new vehicle, a
    // new grid, the traditional layout itself and an unlimited HVRS must not reuse it.
    let cases = [
        cfg("paper-bench", &[]),
        cfg("paper-bench", &[("k_h", "30000"), ("l_h", "0.004")]),
        cfg("paper-bench", &[("m_s", "450")]),
        cfg("paper-bench", &[("k_s", "30000"), ("c_h", "500")]),
        cfg("paper-bench", &[("l_h", "inf")]),
        cfg("paper-bench-traditional", &[]),
        cfg("paper-bench", &[]),
    ];
    for c in &cases {
        let got = stroke_limited_body_acc(c, &f, 0.1).expect("passive");
        let want = channel(c);
        assert!(
            got.iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits())
                && got.len() == want.len(),
            "{c:?}"
        );
    }
    // Another grid after the cache was filled on this one.
    let g = log_grid(0.5, 20.0, 50);
    let c = &cases[2];
    let (r, _) = stroke_limited(c, &g, 0.1).expect("passive");
    assert_eq!(
        stroke_limited_body_acc(c, &g, 0.1).expect("passive"),
        r.channel("body_acc").expect("ch")
    );
}

#[test]
fn a_semi_active_law_has_no_frequency_response() {
    use hvrs_integrator::freq::{log_grid, response, stroke_limited, stroke_limited_body_acc};
    let f = log_grid(0.2, 40.0, 40);
    for law in ["skyhook", "groundhook", "hybrid"] {
        // The passive setting's linear system describes another damper: refused by name, with
        // and without a stroke limit, in every entry point.
        for l_h in ["0.01", "inf"] {
            let c = cfg("paper-bench", &[("control.law", law), ("l_h", l_h)]);
            let messages = [
                response(&c, &f).err(),
                stroke_limited(&c, &f, 0.1).err(),
                stroke_limited_body_acc(&c, &f, 0.1).err(),
            ];
            for m in messages {
                let m = m.map(|e| e.to_string()).unwrap_or_default();
                assert!(
                    m.contains("control.law")
                        && m.contains(law)
                        && m.contains("frequency response"),
                    "{law}, l_h = {l_h}: {m:?}"
                );
            }
        }
    }
    // The passive law still has one.
    let passive = cfg("paper-bench", &[("control.law", "passive")]);
    assert!(response(&passive, &f).is_ok());
}

#[test]
fn a_configuration_a_hair_from_the_reference_crosses_it_nowhere_not_at_rounding() {
    use hvrs_integrator::freq::{crossings, log_grid, response};
    let f = log_grid(0.1, 100.0, 400);
    let acc = |k_h: &str| {
        response(&cfg("paper-bench", &[("k_h", k_h)]), &f)
            .expect("response")
            .channel("body_acc")
            .expect("channel")
            .to_vec()
    };
    let reference = acc("30000");
    // 3e-14 relative: the curves differ by rounding alone (crossings at 0.20, 0.205 and 0.208
    // Hz had been reported, from the signs of differences of a few ulp).
    assert_eq!(crossings(&f, &reference, &reference), Vec::<f64>::new());
    assert_eq!(
        crossings(&f, &acc("30000.000000001"), &reference),
        Vec::<f64>::new()
    );
    // 3e-8 relative: where d|H|/dk_h changes sign, as for a change a thousand times larger.
    let near = crossings(&f, &acc("30000.001"), &reference);
    let far = crossings(&f, &acc("30001"), &reference);
    assert!(
        near.len() >= 3 && near.len() == far.len(),
        "{near:?} {far:?}"
    );
    for (a, b) in near.iter().zip(&far) {
        assert!((a / b - 1.0).abs() < 1e-3, "{near:?} against {far:?}");
    }
}
