//! The running window behind the MTVV (ISO 2631-1 §6.3.1): the last τ = 1 s of a_w² samples,
//! for single runs (f64) and SIMD lanes alike.

use crate::lanes::Lane;

/// Integration time of the running RMS (ISO 2631-1: τ = 1 s for the MTVV), s.
pub const MTVV_TAU: f64 = 1.0;

/// The last τ = 1 s of a_w² samples, for the running RMS behind the MTVV (ISO 2631-1
/// §6.3.1, linear integration): one slot per step, zero before the run's first sample.
#[derive(Debug, Clone)]
pub struct Window<L> {
    buf: Vec<L>,
    pos: usize,
}

impl<L: Lane> Window<L> {
    /// A window of τ = 1 s at step dt.
    pub fn new(dt: f64) -> Self {
        let n = window_samples(dt);
        Window {
            buf: vec![L::splat(0.0); n],
            pos: 0,
        }
    }

    /// The slots the next pushes go to, in order, up to the buffer's end (at least one).
    #[inline(always)]
    pub fn ahead(&mut self) -> &mut [L] {
        &mut self.buf[self.pos..]
    }

    /// Marks the first `m` slots of [`Window::ahead`] as pushed.
    #[inline(always)]
    pub fn pushed(&mut self, m: usize) {
        self.pos += m;
        if self.pos >= self.buf.len() {
            self.pos = 0;
        }
    }
}

/// Most samples a window holds: 10⁷ (80 MB per run, 640 MB per eight lanes).
const MAX_SAMPLES: f64 = 1e7;

/// Samples in the MTVV's window (τ = 1 s) at step dt, at most 10⁷ (see [`window_fits`]).
pub fn window_samples(dt: f64) -> usize {
    ((MTVV_TAU / dt).round().clamp(1.0, MAX_SAMPLES)) as usize
}

/// True when the whole τ = 1 s fits the window at step dt (dt ≥ 10⁻⁷ s); below, the window
/// would be shorter than the standard's, and a run has no MTVV rather than another quantity's.
pub fn window_fits(dt: f64) -> bool {
    (MTVV_TAU / dt).round() <= MAX_SAMPLES
}
