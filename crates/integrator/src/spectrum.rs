//! One-sided power spectral densities by Welch's method (Hann window, 50 % overlap): road
//! spectra against ISO 8608 and Fig. 15-style spectra of run signals.

/// In-place radix-2 FFT (length a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let (tr, ti) = (re[b] * c - im[b] * s, re[b] * s + im[b] * c);
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

/// One-sided Welch PSD (Hann window, 50 % overlap) of samples at rate fs: (freqs, psd).
pub fn welch(x: &[f64], fs: f64, seg: usize) -> (Vec<f64>, Vec<f64>) {
    let win: Vec<f64> = (0..seg)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / seg as f64).cos())
        .collect();
    let u: f64 = win.iter().map(|w| w * w).sum();
    let mut psd = vec![0.0; seg / 2 + 1];
    let mut count = 0;
    let mut start = 0;
    while start + seg <= x.len() {
        let mean = x[start..start + seg].iter().sum::<f64>() / seg as f64;
        let mut re: Vec<f64> = (0..seg).map(|i| (x[start + i] - mean) * win[i]).collect();
        let mut im = vec![0.0; seg];
        fft(&mut re, &mut im);
        for k in 0..=seg / 2 {
            let p = (re[k] * re[k] + im[k] * im[k]) / (fs * u);
            psd[k] += if k == 0 || k == seg / 2 { p } else { 2.0 * p };
        }
        count += 1;
        start += seg / 2;
    }
    let f = (0..=seg / 2).map(|k| k as f64 * fs / seg as f64).collect();
    (
        f,
        psd.into_iter().map(|p| p / count.max(1) as f64).collect(),
    )
}
