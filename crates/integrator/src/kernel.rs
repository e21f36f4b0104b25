//! The exact-discretisation step, written once over a lane type ([`crate::lanes`]): `f64` for
//! one configuration, [`Lanes<N>`] for N side by side. Every row is one chain of fused
//! multiply-adds in a fixed order, so a configuration gets the same bits alone or batched, on
//! any instruction set; the single-run step is also spelled out per instruction set.

// Index loops over lanes and rows are the clearest way to show the element-wise structure.
#![allow(clippy::needless_range_loop)]

use crate::lanes::{Lane, Lanes};

/// Rows of a kernel column: 7 state increments, then z̈_s, F_d, F_r and the vehicle's share
/// of the weighted acceleration a_w (r·z, [`crate::comfort::WkMode::output_row`]).
pub const KR: usize = 11;

/// What a step puts out over z at its start: z̈_s (m/s²), F_d (N), F_r (N), r·z (m/s²).
pub type Outputs<L> = [L; 4];

/// Column-major step matrix over z = (x, w, 1): `cols[j][r]`.
pub type Cols<L> = [[L; KR]; 9];

/// Outputs at z and the state after a full step: `x ← x + E₀ z`, y = (z̈_s, F_d, F_r, r·z).
///
/// Every row is one fused chain: the constant column, then the eight z columns in order. All
/// eleven rows follow this one pattern, so a single run can take them in SIMD registers
/// ([`step_one`], [`PaddedStep`]) with the same bits as a batch lane.
#[inline(always)]
pub fn step<L: Lane>(cols: &Cols<L>, x: &mut [L; 7], w: L) -> Outputs<L> {
    step_rows::<L, KR>(cols, x, w)
}

/// [`step`] over the first `R` rows only (`R` = KR − 1 leaves out r·z, which is then zero):
/// a batch without the comfort metrics does not pay for the row.
#[inline(always)]
pub fn step_rows<L: Lane, const R: usize>(cols: &Cols<L>, x: &mut [L; 7], w: L) -> Outputs<L> {
    step_blocked::<L, R>(cols, x, w, KR)
}

/// [`step_rows`] taking `block` rows at a time: each row is the same chain over the columns in
/// the same order, so the bits do not depend on `block`; the block only decides how many
/// accumulators are live at once (see [`PaddedStep::ROWS_TOGETHER`]). `block` must be a
/// constant where this is inlined, so that the loops unroll.
#[inline(always)]
pub fn step_blocked<L: Lane, const R: usize>(
    cols: &Cols<L>,
    x: &mut [L; 7],
    w: L,
    block: usize,
) -> Outputs<L> {
    let acc = increments::<L, R>(cols, x, w, block);
    for r in 0..7 {
        x[r] = x[r] + acc[r];
    }
    [acc[7], acc[8], acc[9], acc[10]]
}

/// [`step_blocked`] from the state `x` at the step's start into `next`, `x` kept: the same
/// chains and bits. A loop that needs the start state after the step (the stroke-limited
/// lanes' events and sums) swaps two buffers instead of copying eight lanes' state each step.
#[inline(always)]
pub fn step_blocked_into<L: Lane, const R: usize>(
    cols: &Cols<L>,
    x: &[L; 7],
    next: &mut [L; 7],
    w: L,
    block: usize,
) -> Outputs<L> {
    let acc = increments::<L, R>(cols, x, w, block);
    for r in 0..7 {
        next[r] = x[r] + acc[r];
    }
    [acc[7], acc[8], acc[9], acc[10]]
}

/// The step's rows over z = (x, w, 1): the seven state increments, then the outputs (rows
/// from `R` on stay zero), `block` rows at a time.
#[inline(always)]
fn increments<L: Lane, const R: usize>(cols: &Cols<L>, x: &[L; 7], w: L, block: usize) -> [L; KR] {
    let z = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w];
    let mut acc = [L::splat(0.0); KR];
    let mut first = 0;
    while first < R {
        let end = (first + block.max(1)).min(R);
        acc[first..end].copy_from_slice(&cols[8][first..end]);
        for j in 0..8 {
            for r in first..end {
                acc[r] = cols[j][r].fma(z[j], acc[r]);
            }
        }
        first = end;
    }
    acc
}

/// [`step`] for one configuration with the rows in SIMD registers: rows 0–7 (state and z̈_s)
/// in one 8-wide register, F_d, F_r and r·z in a narrower one. Each lane does what [`step`]
/// does for its row, in the same order, so the bits are the same.
#[inline(always)]
pub fn step_one(cols: &Cols<f64>, x: &mut [f64; 7], w: f64) -> Outputs<f64> {
    let mut xe = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], 0.0];
    let [f_d, f_r, rz] = step_padded(cols, &mut xe, w);
    x.copy_from_slice(&xe[..7]);
    [xe[7], f_d, f_r, rz]
}

/// [`step_one`] on a state padded to 8 entries, kept so by a caller's loop: `xe[..7]` is the
/// state, `xe[7]` (ignored on entry) receives z̈_s; returns (F_d, F_r, r·z). Whole-register
/// loads and stores let the compiler keep the rows in one 8-wide register.
#[inline(always)]
pub fn step_padded(cols: &Cols<f64>, xe: &mut [f64; 8], w: f64) -> [f64; 3] {
    let head = |j: usize| {
        let mut v = Lanes([0.0; 8]);
        v.0.copy_from_slice(&cols[j][..8]);
        v
    };
    let tail = |j: usize| Lanes([cols[j][8], cols[j][9], cols[j][10]]);
    let mut z = *xe;
    z[7] = w;
    let mut acc = head(8);
    let mut acc2 = tail(8);
    for j in 0..8 {
        acc = head(j).fma(Lanes::splat(z[j]), acc);
        acc2 = tail(j).fma(Lanes::splat(z[j]), acc2);
    }
    for r in 0..7 {
        xe[r] += acc.0[r];
    }
    xe[7] = acc.0[7];
    acc2.0
}

/// The padded single-run step, [`step_padded`], as one instruction set computes it. Compilers
/// split an 8-row step into uneven pieces once it is inlined into a large loop; these spell the
/// registers out. Every variant does [`step`]'s operations per row, so all give the same bits.
pub trait PaddedStep {
    /// [`step_padded`].
    ///
    /// # Safety
    /// The CPU must have the variant's instruction set (see [`PaddedStep::available`]), and
    /// the caller should be compiled with it, or the intrinsics are not inlined.
    unsafe fn step(cols: &Cols<f64>, xe: &mut [f64; 8], w: f64) -> [f64; 3];
    /// True when this CPU can run the variant.
    fn available() -> bool;
    /// Eight lanes take two of this instruction set's sixteen registers (AVX2), so loops over
    /// `Lanes<8>` keep fewer values live at once: spills cost more than the lost overlap.
    const NARROW: bool;
    /// Kernel rows a batch step ([`step_blocked`] over `Lanes<8>`) takes together on this
    /// instruction set: as many as keep their accumulators and z in registers (measured: four
    /// at a time is 10–25 % faster on AVX2's passive batch than all eleven). With 32
    /// registers, six: all eleven in one block (88 FMAs) stay a rolled loop that stores z and
    /// reloads it every column, and the passive batch with the comfort metrics ran 1.1–1.4×
    /// slower that way (AVX-512, Zen 4); six rows are still more chains than the FMA latency needs.
    const ROWS_TOGETHER: usize = if Self::NARROW { 4 } else { 6 };
}

/// Any CPU: [`step_padded`] as written.
pub struct PortableStep;

impl PaddedStep for PortableStep {
    const NARROW: bool = false;
    #[inline(always)]
    unsafe fn step(cols: &Cols<f64>, xe: &mut [f64; 8], w: f64) -> [f64; 3] {
        step_padded(cols, xe, w)
    }
    fn available() -> bool {
        true
    }
}

/// AVX-512: rows 0–7 in one 512-bit register, rows 7–10 (z̈_s again, F_d, F_r and r·z) in a
/// 256-bit one: a whole load that stays inside the column, where rows 8–11 would need a mask
/// (the last column's rows end the kernel).
#[cfg(target_arch = "x86_64")]
pub struct Avx512Step;

#[cfg(target_arch = "x86_64")]
impl PaddedStep for Avx512Step {
    // 32 registers, one per eight lanes: a step's eleven accumulators and eight z fit at once.
    const NARROW: bool = false;
    #[inline(always)]
    unsafe fn step(cols: &Cols<f64>, xe: &mut [f64; 8], w: f64) -> [f64; 3] {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees AVX-512F/VL and FMA; `cols` holds 9 × KR contiguous
        // f64, so every column's rows 0..8 and 7..11 are in bounds.
        unsafe {
            let c = cols.as_ptr() as *const f64;
            let head = |j: usize| _mm512_loadu_pd(c.add(j * KR));
            let tail = |j: usize| _mm256_loadu_pd(c.add(j * KR + 7));
            let mut acc = head(8);
            let mut acc2 = tail(8);
            for j in 0..8 {
                let zj = if j < 7 { xe[j] } else { w };
                acc = _mm512_fmadd_pd(head(j), _mm512_set1_pd(zj), acc);
                acc2 = _mm256_fmadd_pd(tail(j), _mm256_set1_pd(zj), acc2);
            }
            // x + acc on the state lanes; the output lane takes acc as it is.
            let x = _mm512_loadu_pd(xe.as_ptr());
            let sum = _mm512_mask_add_pd(acc, 0x7f, x, acc);
            _mm512_storeu_pd(xe.as_mut_ptr(), sum);
            // Lane 0 repeats z̈_s (the same chain as the head's lane 7), unused.
            let mut out = [0.0; 4];
            _mm256_storeu_pd(out.as_mut_ptr(), acc2);
            [out[1], out[2], out[3]]
        }
    }
    fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("fma")
    }
}

/// AVX2: rows 0–3 and 4–7 in two 256-bit registers, rows 7–10 (z̈_s again, then F_d, F_r and
/// r·z) in a third: whole loads inside each column, which fold into the multiply-adds, where
/// rows 8–11 would need masked loads.
#[cfg(target_arch = "x86_64")]
pub struct Avx2Step;

#[cfg(target_arch = "x86_64")]
impl PaddedStep for Avx2Step {
    const NARROW: bool = true;
    #[inline(always)]
    unsafe fn step(cols: &Cols<f64>, xe: &mut [f64; 8], w: f64) -> [f64; 3] {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees AVX2 and FMA; every load is inside `cols` (rows 0..4,
        // 4..8 and 7..11 of a column of KR = 11) or `xe`.
        unsafe {
            let c = cols.as_ptr() as *const f64;
            let lo = |j: usize| _mm256_loadu_pd(c.add(j * KR));
            let hi = |j: usize| _mm256_loadu_pd(c.add(j * KR + 4));
            let tail = |j: usize| _mm256_loadu_pd(c.add(j * KR + 7));
            let (mut a0, mut a1, mut a2) = (lo(8), hi(8), tail(8));
            for j in 0..8 {
                let zj = if j < 7 { xe[j] } else { w };
                let z = _mm256_set1_pd(zj);
                a0 = _mm256_fmadd_pd(lo(j), z, a0);
                a1 = _mm256_fmadd_pd(hi(j), z, a1);
                a2 = _mm256_fmadd_pd(tail(j), z, a2);
            }
            let x0 = _mm256_loadu_pd(xe.as_ptr());
            let x1 = _mm256_loadu_pd(xe.as_ptr().add(4));
            // x + acc on the state lanes; the output lane (7) takes acc as it is.
            let s1 = _mm256_blend_pd(_mm256_add_pd(x1, a1), a1, 0b1000);
            _mm256_storeu_pd(xe.as_mut_ptr(), _mm256_add_pd(x0, a0));
            _mm256_storeu_pd(xe.as_mut_ptr().add(4), s1);
            // Lane 0 repeats z̈_s (the same chain as a1's lane 3), unused.
            let mut out = [0.0; 4];
            _mm256_storeu_pd(out.as_mut_ptr(), a2);
            [out[1], out[2], out[3]]
        }
    }
    fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
}

// The SIMD steps above read rows 7..11 of each column: eleven rows, the outputs last.
const _: () = assert!(KR == 11);

/// Which instruction set the run-time dispatch picked.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx512";
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return "avx2+fma";
        }
        "sse2 (software fma)"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "portable"
    }
}

/// Defines `fn $name(args) -> ret` that calls the `#[inline(always)]` function `$inner` from a
/// copy compiled for AVX-512 or AVX2+FMA when the CPU has them (detected at run time), so that
/// the fused multiply-adds are single instructions; results are the same bits on every path.
/// With `, with step` the inner function also takes the [`PaddedStep`] variant of that copy's
/// instruction set as a last argument.
#[macro_export]
macro_rules! simd_dispatch {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) -> $ret:ty => $inner:path) => {
        $crate::simd_dispatch!(@copies [$(#[$m])*] $vis $name ($($arg: $ty),*) $ret, $inner, [], [], []);
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) -> $ret:ty => $inner:path, with step) => {
        $crate::simd_dispatch!(@copies [$(#[$m])*] $vis $name ($($arg: $ty),*) $ret, $inner,
            [$crate::kernel::Avx512Step], [$crate::kernel::Avx2Step], [$crate::kernel::PortableStep]);
    };
    (@copies [$($m:tt)*] $vis:vis $name:ident ($($arg:ident : $ty:ty),*) $ret:ty, $inner:path,
        [$($e512:tt)*], [$($e256:tt)*], [$($eany:tt)*]) => {
        $($m)*
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                unsafe fn v512($($arg: $ty),*) -> $ret {
                    $inner($($arg,)* $($e512)*)
                }
                #[target_feature(enable = "avx2,fma")]
                unsafe fn v256($($arg: $ty),*) -> $ret {
                    $inner($($arg,)* $($e256)*)
                }
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: the features were detected on this CPU just above.
                    return unsafe { v512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: as above.
                    return unsafe { v256($($arg),*) };
                }
            }
            $inner($($arg,)* $($eany)*)
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::xorshift::Xorshift;

    /// Numbers spread over many magnitudes and both signs, reproducibly.
    fn numbers(rng: &mut Xorshift) -> f64 {
        let b = rng.bits();
        Xorshift::centred(b) * 10f64.powi((b % 7) as i32 - 3)
    }

    #[test]
    fn one_run_in_registers_and_batch_lanes_give_the_step_bits() {
        let mut rng = Xorshift(0x2545_f491_4f6c_dd1d);
        for _ in 0..200 {
            let mut cols: Cols<f64> = [[0.0; KR]; 9];
            for c in cols.iter_mut().flatten() {
                *c = numbers(&mut rng);
            }
            let x0: [f64; 7] = std::array::from_fn(|_| numbers(&mut rng));
            let w = numbers(&mut rng);
            let (mut xa, mut xb) = (x0, x0);
            let ya = step(&cols, &mut xa, w);
            let yb = step_one(&cols, &mut xb, w);
            assert_eq!(xa.map(f64::to_bits), xb.map(f64::to_bits));
            assert_eq!(ya.map(f64::to_bits), yb.map(f64::to_bits));
            // Lane 3 of a batch holds this configuration; the others hold noise.
            let mut lc: Cols<Lanes<8>> = [[Lanes::splat(0.0); KR]; 9];
            for j in 0..9 {
                for r in 0..KR {
                    for l in 0..8 {
                        lc[j][r].0[l] = if l == 3 {
                            cols[j][r]
                        } else {
                            numbers(&mut rng)
                        };
                    }
                }
            }
            let mut lx: [Lanes<8>; 7] = std::array::from_fn(|i| {
                let mut v = Lanes::splat(numbers(&mut rng));
                v.0[3] = x0[i];
                v
            });
            let lx0 = lx;
            let ly = step(&lc, &mut lx, Lanes::splat(w));
            assert_eq!(
                xa.map(f64::to_bits),
                std::array::from_fn(|i| lx[i].0[3].to_bits())
            );
            assert_eq!(ya.map(f64::to_bits), ly.map(|v| v.0[3].to_bits()));
            // Rows taken a few at a time: every lane's bits, whatever the block.
            for block in 1..=KR {
                let mut bx = lx0;
                let by = step_blocked::<_, KR>(&lc, &mut bx, Lanes::splat(w), block);
                assert_eq!(bx, lx, "block {block}");
                assert_eq!(by, ly, "block {block}");
                let (mut sx, mut fx) = (lx0, lx0);
                let sy = step_blocked::<_, { KR - 1 }>(&lc, &mut sx, Lanes::splat(w), block);
                let fy = step_rows::<_, { KR - 1 }>(&lc, &mut fx, Lanes::splat(w));
                assert_eq!((sx, sy), (fx, fy), "block {block}, r·z left out");
                assert_eq!(sx, lx, "the state does not depend on the r·z row");
            }
        }
    }

    /// Every instruction-set variant this CPU has against the generic step, bit for bit; says
    /// "skipped" for one the CPU lacks.
    fn variant_matches<K: PaddedStep>(name: &str) {
        if !K::available() {
            eprintln!("skipped: this CPU has no {name}; its step variant is not tested here");
            return;
        }
        let mut rng = Xorshift(0x9e37_79b9_7f4a_7c15);
        for _ in 0..200 {
            let mut cols: Cols<f64> = [[0.0; KR]; 9];
            for c in cols.iter_mut().flatten() {
                *c = numbers(&mut rng);
            }
            let x0: [f64; 7] = std::array::from_fn(|_| numbers(&mut rng));
            let w = numbers(&mut rng);
            let mut xa = x0;
            let ya = step(&cols, &mut xa, w);
            // Whatever the 8th entry holds on entry is ignored.
            let mut xe = [
                x0[0],
                x0[1],
                x0[2],
                x0[3],
                x0[4],
                x0[5],
                x0[6],
                numbers(&mut rng),
            ];
            // SAFETY: `available` said this CPU has the instruction set.
            let [f_d, f_r, rz] = unsafe { K::step(&cols, &mut xe, w) };
            assert_eq!(
                xa.map(f64::to_bits),
                std::array::from_fn(|i| xe[i].to_bits())
            );
            assert_eq!(
                ya.map(f64::to_bits),
                [xe[7], f_d, f_r, rz].map(f64::to_bits)
            );
        }
    }

    #[test]
    fn every_instruction_set_variant_gives_the_step_bits() {
        variant_matches::<PortableStep>("portable");
        #[cfg(target_arch = "x86_64")]
        {
            variant_matches::<Avx512Step>("AVX-512");
            variant_matches::<Avx2Step>("AVX2");
        }
    }

    #[test]
    fn the_step_is_the_matrix_product() {
        // x' = x + E z and y = C z, summed exactly in rationals small enough to be exact.
        let mut cols: Cols<f64> = [[0.0; KR]; 9];
        for (j, col) in cols.iter_mut().enumerate() {
            for (r, c) in col.iter_mut().enumerate() {
                *c = (j as f64 + 1.0) * 0.5 - r as f64 * 0.25;
            }
        }
        let mut x = [1.0, -2.0, 0.5, 4.0, -1.5, 2.0, 0.25];
        let w = -3.0;
        let z = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w, 1.0];
        let want: Vec<f64> = (0..KR)
            .map(|r| (0..9).map(|j| cols[j][r] * z[j]).sum::<f64>())
            .collect();
        let x0 = x;
        let y = step_one(&cols, &mut x, w);
        for r in 0..7 {
            assert_eq!(x[r], x0[r] + want[r], "row {r}");
        }
        assert_eq!(y, [want[7], want[8], want[9], want[10]]);
    }
}
