//! The kernels of the duty levels a semi-active run visits: built from the damping family a
//! chunk of neighbouring duty slots at a time, when a run first reaches one of them, and found
//! by slot through a small index.

use crate::comfort::WkLevel;
use crate::kernel::Cols;

/// Duty levels built together, one per lane of [`DampingFamily::eval8`]: eight consecutive
/// duty slots, whose kernels a run at neighbouring duties soon needs anyway.
///
/// [`DampingFamily::eval8`]: crate::damping::DampingFamily::eval8
pub(crate) const CHUNK: usize = crate::damping::LANES;

/// One slot's level: its kernel columns, setting and W_k factors together, on whole cache lines
/// (15). A level change fetches a level from memory (a run visits about a thousand, more
/// than the second-level cache holds), so each line less per level is time.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct SlotLevel {
    /// The kernel's columns (Φ(dt) − I and the output rows, as the step takes them).
    pub(crate) cols: Cols<f64>,
    /// Damping, N·s/m.
    pub(crate) c_s: f64,
    /// Recoverable share R_d/(R_d+R_m).
    pub(crate) share: f64,
    /// PWM duty.
    pub(crate) duty: f64,
    /// The W_k filter's X (rank-one form).
    pub(crate) wk: WkLevel,
}

const _: () = assert!(std::mem::size_of::<SlotLevel>() == 15 * 64);

impl SlotLevel {
    const ZERO: SlotLevel = SlotLevel {
        cols: [[0.0; crate::kernel::KR]; 9],
        c_s: 0.0,
        share: 0.0,
        duty: 0.0,
        wk: WkLevel::ZERO,
    };
}

/// The levels of [`CHUNK`] consecutive duty slots.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LevelChunk {
    pub(crate) slots: [SlotLevel; CHUNK],
}

/// One duty level as the step loop uses it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Level<'a> {
    pub(crate) cols: &'a Cols<f64>,
    pub(crate) wk: &'a WkLevel,
    pub(crate) c_s: f64,
    pub(crate) share: f64,
    pub(crate) duty: f64,
}

/// The duty levels a run has visited, built a chunk of consecutive slots at a time, found by
/// slot through a small index. The chunks' memory is recycled through a per-thread spare list:
/// a sweep builds hundreds of levels per configuration, and fresh memory each time costs more
/// in page faults than the levels cost to compute.
#[derive(Debug, Default)]
pub(crate) struct LevelTable {
    /// Per chunk of slots: position in `chunks`, or `MISSING`.
    index: Vec<u32>,
    /// The built chunks first, then (from `built` on) recycled ones whose contents are stale:
    /// a build overwrites every field, so a recycled chunk is not cleared first.
    chunks: Vec<LevelChunk>,
    built: usize,
}

const MISSING: u32 = u32::MAX;

/// Chunk stores kept per thread for reuse (a group's worth and then some).
/// Semi-active runs interleaved in one loop (see [`crate::semiactive`]): enough to cover the
/// step chain's latency with independent work.
pub const GROUP: usize = 3;

const SPARES: usize = 2 * GROUP;

thread_local! {
    static SPARE: std::cell::RefCell<Vec<Vec<LevelChunk>>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Drop for LevelTable {
    fn drop(&mut self) {
        let chunks = std::mem::take(&mut self.chunks);
        if chunks.capacity() == 0 {
            return;
        }
        // During thread teardown the spare list may be gone; the memory is then just freed.
        let _ = SPARE.try_with(|s| {
            if let Ok(mut s) = s.try_borrow_mut() {
                if s.len() < SPARES {
                    s.push(chunks);
                }
            }
        });
    }
}

impl LevelTable {
    /// An empty table over `slots` duty slots.
    pub(crate) fn new(slots: usize) -> Self {
        LevelTable {
            index: vec![MISSING; slots.div_ceil(CHUNK)],
            chunks: Vec::new(),
            built: 0,
        }
    }

    /// The level of `slot`, if its chunk is built.
    #[inline(always)]
    pub(crate) fn get(&self, slot: usize) -> Option<Level<'_>> {
        let at = *self.index.get(slot / CHUNK)?;
        let c = self.chunks[..self.built].get(at as usize)?;
        let s = &c.slots[slot % CHUNK];
        Some(Level {
            cols: &s.cols,
            wk: &s.wk,
            c_s: s.c_s,
            share: s.share,
            duty: s.duty,
        })
    }

    /// Asks for the memory of `slot`'s level, if built, in the first-level cache: a hint that
    /// lets a loop fetch a level while it works on something else (no effect on any value).
    #[inline(always)]
    pub(crate) fn prefetch(&self, slot: usize) {
        let Some(&at) = self.index.get(slot / CHUNK) else {
            return;
        };
        if let Some(c) = self.chunks[..self.built].get(at as usize) {
            prefetch(&c.slots[slot % CHUNK]);
        }
    }

    /// Builds the chunk holding `slot` with `build(first slot of the chunk, chunk)`; false if
    /// `build` cannot (no converged family).
    pub(crate) fn build(
        &mut self,
        slot: usize,
        build: impl FnOnce(usize, &mut LevelChunk) -> bool,
    ) -> bool {
        let ci = slot / CHUNK;
        // The chunks' store comes from the spares when the run first needs it (a sweep builds
        // many engines before it runs them, a group at a time).
        if self.chunks.capacity() == 0 {
            if let Some(spare) = SPARE
                .try_with(|s| s.try_borrow_mut().ok().and_then(|mut s| s.pop()))
                .ok()
                .flatten()
            {
                self.chunks = spare;
            } else {
                self.chunks.reserve_exact(self.index.len().max(ci + 1));
            }
        }
        if ci >= self.index.len() {
            self.index.resize(ci + 1, MISSING);
        }
        let at = self.built;
        if at == self.chunks.len() {
            self.chunks.push(LevelChunk {
                slots: [SlotLevel::ZERO; CHUNK],
            });
        }
        if !build(ci * CHUNK, &mut self.chunks[at]) {
            return false;
        }
        self.built += 1;
        self.index[ci] = at as u32;
        true
    }
}

/// Asks for `v`'s memory in the first-level cache, line by line (a hint: no effect on any
/// value).
#[inline(always)]
fn prefetch<T>(v: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (v as *const T).cast::<i8>();
        for line in (0..std::mem::size_of::<T>()).step_by(64) {
            // SAFETY: a prefetch never faults, and `line` stays inside `v`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(line)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = v;
}
