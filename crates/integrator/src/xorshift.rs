//! Reproducible pseudo-random numbers for the tests (xorshift64): the same sequence on every
//! machine, no dependency.

/// A xorshift64 generator; the seed must not be zero.
pub(crate) struct Xorshift(pub(crate) u64);

impl Xorshift {
    /// The next 64 bits.
    pub(crate) fn bits(&mut self) -> u64 {
        let s = &mut self.0;
        *s ^= *s << 13;
        *s ^= *s >> 7;
        *s ^= *s << 17;
        *s
    }

    /// A number in [−½, ½) from the top 53 bits of `b` (a value [`Xorshift::bits`] gave).
    pub(crate) fn centred(b: u64) -> f64 {
        (b >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// The next number in [−½, ½).
    pub(crate) fn uniform(&mut self) -> f64 {
        Self::centred(self.bits())
    }
}
