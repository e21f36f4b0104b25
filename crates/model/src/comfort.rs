//! Ride comfort as ISO 2631-1:1997 reports it (SPEC §8): the frequency weighting W_k
//! (vertical, seated; Annex A) as the standard's analogue filter, realised as eight linear
//! states driven by the sprung-mass acceleration, and the comfort reactions of Annex C.

use std::f64::consts::PI;

use nalgebra::Complex;

/// Band-limiting high pass, Hz, and its Q.
pub const F1: f64 = 0.4;
/// Band-limiting low pass, Hz, and its Q.
pub const F2: f64 = 100.0;
/// Q of both band-limiting sections: 1/√2.
pub const Q12: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Acceleration–velocity transition, Hz (f3 = f4).
pub const F3: f64 = 12.5;
/// Q of the transition.
pub const Q4: f64 = 0.63;
/// Upward step, Hz, and the Q of both its sections.
pub const F5: f64 = 2.37;
/// Upward step, Hz.
pub const F6: f64 = 3.35;
/// Q of the upward step.
pub const Q56: f64 = 0.91;

fn w(f: f64) -> f64 {
    2.0 * PI * f
}

/// The four sections of W_k(s), each as (numerator, monic denominator (a1, a0)) evaluated at s.
fn sections(s: Complex<f64>) -> [(Complex<f64>, f64, f64); 4] {
    let (w1, w2, w3, w4, w5, w6) = (w(F1), w(F2), w(F3), w(F3), w(F5), w(F6));
    [
        // H_h = s² / (s² + ω1 s/Q1 + ω1²)
        (s * s, w1 / Q12, w1 * w1),
        // H_l = ω2² / (s² + ω2 s/Q2 + ω2²)
        (Complex::new(w2 * w2, 0.0), w2 / Q12, w2 * w2),
        // H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²) = ω4² (1 + s/ω3) / (s² + ω4 s/Q4 + ω4²)
        (w4 * w4 * (1.0 + s / w3), w4 / Q4, w4 * w4),
        // H_s = (1 + s/(Q5 ω5) + s²/ω5²)/(1 + s/(Q6 ω6) + s²/ω6²) · ω5²/ω6²
        //     = (s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²)
        (s * s + w5 / Q56 * s + w5 * w5, w6 / Q56, w6 * w6),
    ]
}

/// W_k(s) = H_h H_l H_t H_s at a complex frequency s (rad/s).
pub fn wk(s: Complex<f64>) -> Complex<f64> {
    sections(s)
        .iter()
        .map(|(n, a1, a0)| n / (s * s + a1 * s + a0))
        .product()
}

/// |W_k| at frequency f (Hz): ≈ 0.48 at 1 Hz, ≈ 1.05 near 6 Hz.
pub fn wk_magnitude(f: f64) -> f64 {
    wk(Complex::new(0.0, w(f))).norm()
}

/// The standard's tabulated W_k factors at the nominal 1/3-octave centres 0.5–80 Hz
/// (ISO 2631-1:1997 Table 3, factors ×1000 there): (Hz, factor).
pub const WK_TABLE: [(f64, f64); 23] = [
    (0.5, 0.418),
    (0.63, 0.459),
    (0.8, 0.477),
    (1.0, 0.482),
    (1.25, 0.484),
    (1.6, 0.494),
    (2.0, 0.531),
    (2.5, 0.631),
    (3.15, 0.804),
    (4.0, 0.967),
    (5.0, 1.039),
    (6.3, 1.054),
    (8.0, 1.036),
    (10.0, 0.988),
    (12.5, 0.902),
    (16.0, 0.768),
    (20.0, 0.636),
    (25.0, 0.513),
    (31.5, 0.405),
    (40.0, 0.314),
    (50.0, 0.246),
    (63.0, 0.186),
    (80.0, 0.132),
];

/// Filter states.
pub const NF: usize = 8;

/// W_k as linear states: ḟ = A f + B u, a_w = C f (W_k is strictly proper: no direct term).
/// The realisation is the real modal form of its partial fractions — four 2×2 blocks
/// [[σ, −ω], [ω, σ]], one per pole pair σ ± iω, each driven by u through (1, 0) — so every
/// state has the scale of the input divided by its pole and A is block diagonal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WkFilter {
    /// State matrix, 1/s (block diagonal).
    pub a: [[f64; NF]; NF],
    /// Input column: u = z̈_s, m/s².
    pub b: [f64; NF],
    /// Output row: a_w, m/s².
    pub c: [f64; NF],
}

impl WkFilter {
    /// The realisation of W_k.
    pub fn new() -> WkFilter {
        let mut f = WkFilter {
            a: [[0.0; NF]; NF],
            b: [0.0; NF],
            c: [0.0; NF],
        };
        let secs = sections(Complex::new(0.0, 0.0));
        for (k, &(_, a1, a0)) in secs.iter().enumerate() {
            // The pole of section k in the upper half plane: s² + a1 s + a0 = 0.
            let sigma = -0.5 * a1;
            let omega = (a0 - sigma * sigma).max(0.0).sqrt();
            let p = Complex::new(sigma, omega);
            // Residue: (s − p) W_k(s) at p = W_k without this section's denominator factor.
            let mut r = Complex::new(1.0, 0.0);
            for (j, &(n, b1, b0)) in sections(p).iter().enumerate() {
                if j == k {
                    r *= n / (p - p.conj());
                } else {
                    r *= n / (p * p + b1 * p + b0);
                }
            }
            let i = 2 * k;
            f.a[i][i] = sigma;
            f.a[i][i + 1] = -omega;
            f.a[i + 1][i] = omega;
            f.a[i + 1][i + 1] = sigma;
            f.b[i] = 1.0;
            f.c[i] = 2.0 * r.re;
            f.c[i + 1] = -2.0 * r.im;
        }
        f
    }

    /// The pole p = σ + iω (1/s) of block k: its modal coordinate ζ = f_{2k} + i f_{2k+1}
    /// obeys ζ̇ = p ζ + u.
    pub fn pole(&self, k: usize) -> Complex<f64> {
        Complex::new(self.a[2 * k][2 * k], self.a[2 * k + 1][2 * k])
    }

    /// C (sI − A)⁻¹ B at s (what the realisation transfers; equals [`wk`]).
    pub fn transfer(&self, s: Complex<f64>) -> Complex<f64> {
        let mut h = Complex::new(0.0, 0.0);
        for k in 0..NF / 2 {
            let i = 2 * k;
            // Block: ζ' = p ζ + u with ζ = x1 + i x2, y = 2 Re(R ζ) = c1 x1 + c2 x2.
            let p = self.pole(k);
            let r = Complex::new(0.5 * self.c[i], -0.5 * self.c[i + 1]);
            h += r / (s - p) + r.conj() / (s - p.conj());
        }
        h
    }
}

impl Default for WkFilter {
    fn default() -> Self {
        WkFilter::new()
    }
}

/// The comfort reactions of ISO 2631-1 Annex C, mildest first, each with the a_w (m/s²)
/// below which it applies. The standard's bands overlap; a value in an overlap gets both words.
pub const COMFORT_BANDS: [(f64, &str); 10] = [
    (0.315, "not uncomfortable"),
    (0.5, "a little uncomfortable"),
    (0.63, "a little to fairly uncomfortable"),
    (0.8, "fairly uncomfortable"),
    (1.0, "fairly uncomfortable to uncomfortable"),
    (1.25, "uncomfortable"),
    (1.6, "uncomfortable to very uncomfortable"),
    (2.0, "very uncomfortable"),
    (2.5, "very to extremely uncomfortable"),
    (f64::INFINITY, "extremely uncomfortable"),
];

/// The words of [`COMFORT_BANDS`].
pub const COMFORT_WORDS: [&str; 10] = {
    let mut w = [""; 10];
    let mut i = 0;
    while i < 10 {
        w[i] = COMFORT_BANDS[i].1;
        i += 1;
    }
    w
};

/// The comfort reaction of ISO 2631-1 Annex C to a weighted RMS acceleration a_w (m/s²); ""
/// for NaN (not computed).
pub fn comfort_band(a_w: f64) -> &'static str {
    if a_w.is_nan() {
        return "";
    }
    COMFORT_BANDS
        .iter()
        .find(|(below, _)| a_w < *below)
        .map_or("extremely uncomfortable", |(_, w)| w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_agrees_with_the_standards_table_at_every_third_octave() {
        for (f, want) in WK_TABLE {
            let got = wk_magnitude(f);
            assert!(
                (got / want - 1.0).abs() < 0.015,
                "{f} Hz: |W_k| = {got:.4} vs the table's {want}"
            );
        }
        assert!((wk_magnitude(1.0) - 0.48).abs() < 0.005);
        let peak = (50..80)
            .map(|k| wk_magnitude(k as f64 / 10.0))
            .fold(0.0, f64::max);
        assert!((peak - 1.05).abs() < 0.01, "{peak}");
    }

    #[test]
    fn the_state_space_realisation_transfers_w_k() {
        let filter = WkFilter::new();
        for f in [0.05, 0.4, 1.0, 3.3, 12.5, 100.0, 400.0] {
            let s = Complex::new(0.0, 2.0 * PI * f);
            let (a, b) = (filter.transfer(s), wk(s));
            assert!(
                (a - b).norm() <= 1e-12 * b.norm().max(1e-6),
                "{f} Hz: {a} vs {b}"
            );
        }
        // Every pole is stable and the realisation has no direct term (relative degree 3).
        for k in 0..NF / 2 {
            assert!(filter.a[2 * k][2 * k] < 0.0);
        }
        let big = Complex::new(0.0, 2.0 * PI * 1e5);
        assert!(wk(big).norm() < 1e-5);
    }

    #[test]
    fn comfort_bands_follow_annex_c() {
        assert_eq!(comfort_band(0.2), "not uncomfortable");
        assert_eq!(comfort_band(0.55), "a little to fairly uncomfortable");
        assert_eq!(comfort_band(1.1), "uncomfortable");
        assert_eq!(comfort_band(3.0), "extremely uncomfortable");
    }
}
