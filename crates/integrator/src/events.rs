//! Stop events inside a step (SPEC §2): the cheap screen every step runs, and what happens when
//! it fires — the event located in the step (by the in-step series of the mode to rounding of
//! τ, or by dyadic bisection to dt/2^24 with RK4 and the energy audit), the switch applied there
//! (a plastic impact, a release, a buffer contact) and the rest of the step in the new mode.
//! Single runs and batched lanes both come here, so both decide on the same bits.

use hvrs_model::plant::{plastic_impact, Event, Mat3, Mat9, Mode, Row9, State, VH, VS, VU};
use nalgebra::Vector3;

use crate::accumulator::Accumulator;
use crate::error::SimError;
use crate::flow::{Flow, Poly, RowSeries};
use crate::lanes::Lane;
use crate::metrics::EnergyAudit;
use crate::modes::ModeCache;
use crate::propagator::{augment, LEVELS, Z};

/// Most stop events accepted inside one step before the run is declared chattering.
pub const MAX_EVENTS_PER_STEP: u32 = 64;

/// Largest angle, rad, that a mode's fastest oscillation may turn between two checks of its
/// events. A contact left and re-entered between two checks is missed (the contact mode's
/// spring would hold the node as if glued); at half a radian only a graze of under 3 % of the
/// oscillation's amplitude fits between checks (1 − cos ¼).
pub const CHECK_ANGLE: f64 = 0.5;

/// Most halvings of a step that events are checked at (2^16 checks per step); a mode that
/// rings faster needs a smaller step.
pub const MAX_CHECK_LEVEL: u32 = 16;

/// How finely events of a mode whose fastest oscillation is `omega` (rad/s) are checked over
/// a step of `dt` (s): the smallest level whose chunks dt/2^level it turns through at most
/// [`CHECK_ANGLE`]; 0 when the step's end alone is check enough.
pub fn check_level(omega: f64, dt: f64) -> u32 {
    let turns = omega * dt / CHECK_ANGLE;
    if turns <= 1.0 {
        0
    } else if turns.is_finite() {
        turns.log2().ceil() as u32
    } else {
        // Infinite or not a number: no level is fine enough.
        u32::MAX
    }
}

/// An event function r·z at z = (x, w, 1), for one run or for lanes side by side: the single
/// and the batched screens share this, so they decide on the same bits.
#[inline(always)]
pub(crate) fn event_value<L: Lane>(row: &[L; 9], x: &[L; 7], w: L) -> L {
    let mut g = row[8] + row[7] * w;
    for i in 0..7 {
        g = g + row[i] * x[i];
    }
    g
}

/// True when an event function is on or past its surface at (x, w): at the end of a step
/// (`strict`: positive) or at its start (non-negative). Impact events need outward motion,
/// which [`settle`] and the locators check exactly; this is the cheap screen.
#[inline(always)]
pub(crate) fn near_event(events: &[([f64; 9], bool)], x: &[f64; 7], w: f64, strict: bool) -> bool {
    events.iter().any(|(row, _)| {
        let g = event_value(row, x, w);
        if strict {
            g > 0.0
        } else {
            g >= 0.0
        }
    })
}

/// z = (x, w, 1) as an array.
pub(crate) fn z_of(x: &State, w: f64) -> [f64; 9] {
    [x[0], x[1], x[2], x[3], x[4], x[5], x[6], w, 1.0]
}

/// Where a switch happens: the duty slot in force, the held input w, the step's start t and
/// τ, s into the step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct At {
    pub(crate) slot: usize,
    pub(crate) w: f64,
    pub(crate) t: f64,
    pub(crate) tau: f64,
}

/// Applies a mode switch at the current state: a plastic impact through the coupled mass
/// matrix when entering a rigid lock (momentum conserved, sprung mass jumps via the inerter);
/// the W_k filter, if on, is moved to the new mode with the impact's Dirac in z̈_s.
fn switch(
    modes: &mut ModeCache,
    x: &mut State,
    from: Mode,
    ev: &Event,
    mass: &Mat3,
    at: At,
    acc: &mut Accumulator,
) {
    // Events of a warm-up step are left out of the metrics, as its samples are (`at.t` is
    // the step's start, n·dt, and so is `counted_from`).
    let counted = at.t >= acc.info.counted_from;
    acc.add_switch(from, ev.next, at.t + at.tau, counted);
    if modes.audit() {
        // A regime whose stored energy differs where it is entered (the tyre leaving or
        // meeting the road with δ ≠ 0: ½ k_u δ²) exchanges that energy at the switch.
        let (s_from, s_to) = (
            modes.stored(x, from, at.slot),
            modes.stored(x, ev.next, at.slot),
        );
        acc.switch_energy += s_from - s_to;
    }
    let z_minus = z_of(x, at.w);
    let v_s = x[VS];
    if ev.impact {
        let (v2, p, loss) = plastic_impact(mass, &Vector3::new(x[VS], x[VH], x[VU]));
        x[VS] = v2[0];
        x[VH] = v2[1];
        x[VU] = v2[2];
        acc.impact_loss_all += loss;
        if counted {
            acc.impacts += 1;
            acc.impulse += p.abs();
            acc.impact_energy += loss;
        }
    }
    modes.plant.snap(x, ev.next);
    if let Some(wk) = acc.wk.as_deref_mut() {
        let to = &modes.entry(ev.next, at.slot).wk;
        let z_plus = z_of(x, at.w);
        wk.switch(
            to,
            (ev.next, at.slot),
            &z_minus,
            &z_plus,
            x[VS] - v_s,
            at.tau,
        );
    }
}

/// Resolves what must happen at an instant (`at`): an impact when the node meets a stop
/// moving outward, a release when the contact force would have to pull. Returns switches made.
pub(crate) fn settle(
    modes: &mut ModeCache,
    x: &mut State,
    mode: &mut Mode,
    at: At,
    acc: &mut Accumulator,
) -> Result<u32, SimError> {
    let (slot, w) = (at.slot, at.w);
    let mut count = 0;
    'outer: for _ in 0..8 {
        let z = augment(x, w);
        let e = modes.entry(*mode, slot);
        for ev in &e.sys.events {
            let g = ev.row.dot(&z);
            if g < 0.0 {
                continue;
            }
            // Only on or past the switching surface is the rate needed.
            let gdot = ev.row.dot(&(e.sys.abar * z));
            let guarded = ev.guard.is_none_or(|r| r.dot(&z) >= 0.0);
            let fire = guarded
                && if ev.impact {
                    gdot > 0.0
                } else {
                    g > 0.0 || gdot > 0.0
                };
            if fire {
                let (ev, mass) = (*ev, e.sys.mass);
                switch(modes, x, *mode, &ev, &mass, at, acc);
                *mode = ev.next;
                count += 1;
                continue 'outer;
            }
        }
        return Ok(count);
    }
    Ok(count)
}

/// The first crossing of an event's row inside a segment of length h from z₀ where its
/// guard holds (crossings where the guard is negative are passed over, a few at most), the
/// row's polynomial written into `poly`.
#[inline(always)]
fn guarded_crossing(
    flow: &Flow,
    (row, guard): &(RowSeries, Option<RowSeries>),
    z0: &[f64; 9],
    h: f64,
    poly: &mut Poly,
) -> Option<f64> {
    flow.poly_into(row, z0, poly);
    let mut te = poly.first_crossing(h)?;
    let Some(g) = guard else {
        return Some(te);
    };
    let guard = flow.poly(g, z0);
    for _ in 0..8 {
        if guard.value(te) >= 0.0 {
            return Some(te);
        }
        te = poly.crossing_after(te, h)?;
    }
    None
}

crate::simd_dispatch! {
    #[doc = "Advances one step in which an event fires, by segments: the in-step series of the current mode gives each event function as a polynomial in τ, the earliest upward crossing is the event (to rounding of τ), the switch is applied there and the rest of the step continues in the new mode. Needs [`ModeCache::series_ready`] for this slot; `step` is (held input w, t, dt). Returns the switches made."]
    pub(crate) fn advance_series(modes: &mut ModeCache, x: &mut State, mode: &mut Mode, slot: usize, step: (f64, f64, f64), acc: &mut Accumulator) -> Result<u32, SimError> => advance_series_impl
}

/// [`advance_series`] for one instruction set; `(w, t, dt)`: the held input, the step's start
/// and length.
#[inline(always)]
fn advance_series_impl(
    modes: &mut ModeCache,
    x: &mut State,
    mode: &mut Mode,
    slot: usize,
    (w, t, dt): (f64, f64, f64),
    acc: &mut Accumulator,
) -> Result<u32, SimError> {
    let mut tau = 0.0;
    let mut events = 0u32;
    let mut polys = [Poly::EMPTY; 2];
    loop {
        let h = dt - tau;
        let z = z_of(x, w);
        let e = modes.entry(*mode, slot);
        let Some(Some(flow)) = &e.flow else {
            return Err(SimError::Internal(
                "event series used before it was built".into(),
            ));
        };
        // The earliest crossing so far and its polynomial, polys[best]; each candidate is
        // written into the other slot.
        let mut first: Option<(f64, usize)> = None;
        let mut best = 0;
        for i in 0..e.sys.events.len() {
            let series = flow.event(i).ok_or_else(|| {
                SimError::Internal("event series without the mode's events".into())
            })?;
            let cand = 1 - best;
            if let Some(te) = guarded_crossing(flow, series, &z, h, &mut polys[cand]) {
                if first.is_none_or(|(t0, _)| te < t0) {
                    first = Some((te, i));
                    best = cand;
                }
            }
        }
        let poly = &polys[best];
        let Some((mut te, i)) = first else {
            *x = flow.state(&z, h);
            modes.plant.snap(x, *mode);
            return Ok(events);
        };
        let (ev, mass) = (e.sys.events[i], e.sys.mass);
        // The switch happens on the far side of the surface, as the state gives it (not
        // only the polynomial): otherwise the new mode would see its own exit event at
        // once and switch back, over and over. So τ goes past the crossing by twice the
        // rounding scale of the state's event value (ε Σ|r_j z_j|) over its rate, which
        // spares the nudges below (each a state; 2.2 per event without it, none with it on
        // the bench's runs). A grazing crossing (a rate so small that this would move τ by
        // more than 1e−9 of the step) keeps only the nudges.
        let rate = poly.eval(te).1;
        let scale: f64 = (0..9).map(|j| (ev.row[j] * z[j]).abs()).sum();
        let past = 2.0 * f64::EPSILON * scale / rate;
        if past > 0.0 && past <= 1e-9 * h {
            te = (te + past).min(h);
        }
        *x = flow.state(&z, te);
        let mut nudge = f64::EPSILON * h;
        while ev.row.dot(&augment(x, w)) <= 0.0 && te < h {
            te = (te + nudge).min(h);
            nudge *= 2.0;
            *x = flow.state(&z, te);
        }
        modes.plant.snap(x, *mode);
        let at = At {
            slot,
            w,
            t,
            tau: tau + te,
        };
        switch(modes, x, *mode, &ev, &mass, at, acc);
        *mode = ev.next;
        events += 1 + settle(modes, x, mode, at, acc)?;
        tau += te;
        if events > MAX_EVENTS_PER_STEP {
            return Err(SimError::Chatter {
                t: t + tau,
                count: events,
            });
        }
        if tau >= dt {
            return Ok(events);
        }
    }
}

/// Advances one step by dyadic chunks, bisecting to dt/2^LEVELS where an event fires (RK4,
/// the energy audit, modes whose series does not converge); the audit's integrals are summed
/// chunk by chunk.
#[allow(clippy::too_many_arguments)]
pub(crate) fn advance_dyadic(
    modes: &mut ModeCache,
    x: &mut State,
    mode: &mut Mode,
    slot: usize,
    w: f64,
    t: f64,
    dt: f64,
    acc: &mut Accumulator,
    mut audit: Option<&mut EnergyAudit>,
) -> Result<u32, SimError> {
    let total: u64 = 1 << LEVELS;
    let mut p = 0u64;
    let mut refine = 0u32;
    let mut events = 0u32;
    while p < total {
        let align = if p == 0 {
            0
        } else {
            LEVELS - p.trailing_zeros()
        };
        let z = augment(x, w);
        let e = modes.with_table(*mode, slot);
        // Chunks no longer than the mode's oscillation allows between checks.
        let lvl = align.max(refine).max(e.check_level.min(LEVELS));
        let chunk = total >> lvl;
        let xn = *x + e.table[lvl as usize] * z;
        let fired = if e.sys.events.is_empty() {
            None
        } else {
            let zn = augment(&xn, w);
            // An impact needs the node moving outward: a release leaves s on the stop to
            // rounding, and that alone must not count as a new contact.
            e.sys
                .events
                .iter()
                .find(|ev| {
                    ev.row.dot(&zn) > 0.0
                        && ev.guard.is_none_or(|r| r.dot(&zn) >= 0.0)
                        && (!ev.impact || ev.row.dot(&(e.sys.abar * zn)) > 0.0)
                })
                .copied()
        };
        if fired.is_some() && lvl < LEVELS {
            refine = lvl + 1;
            continue;
        }
        // Bracketed to the finest chunk, the event is placed inside it, just past where its
        // function crosses zero: at the chunk's end, a contact's force jump would act for up to
        // dt/2^LEVELS too long (or too short).
        let (theta, xe) = match fired {
            Some(ev) => inside_chunk(&ev, x, &xn, w),
            None => (1.0, xn),
        };
        if let Some(a) = audit.as_deref_mut() {
            add_energy(a, &e.energy[lvl as usize], &z, theta);
        }
        let mass = e.sys.mass;
        let start = p;
        *x = xe;
        modes.plant.snap(x, *mode);
        p += chunk;
        if let Some(ev) = fired {
            let at = At {
                slot,
                w,
                t,
                tau: if theta < 1.0 {
                    dt * (start as f64 + theta * chunk as f64) / total as f64
                } else {
                    dt * p as f64 / total as f64
                },
            };
            switch(modes, x, *mode, &ev, &mass, at, acc);
            *mode = ev.next;
            events += 1 + settle(modes, x, mode, at, acc)?;
            if theta < 1.0 {
                // The rest of the chunk in the mode entered (one finest chunk: its increment
                // is linear in the fraction to below rounding).
                let e = modes.with_table(*mode, slot);
                let z = augment(x, w);
                if let Some(a) = audit.as_deref_mut() {
                    add_energy(a, &e.energy[lvl as usize], &z, 1.0 - theta);
                }
                *x += (e.table[lvl as usize] * z) * (1.0 - theta);
                modes.plant.snap(x, *mode);
            }
            refine = 0;
            if events > MAX_EVENTS_PER_STEP {
                return Err(SimError::Chatter {
                    t: t + dt * p as f64 / total as f64,
                    count: events,
                });
            }
        }
    }
    Ok(events)
}

/// Where inside a finest dyadic chunk, from x to xn, an event that fires at its end is placed:
/// the fraction θ of the chunk and the state there. θ is the later of its row's and its
/// guard's upward crossings (the event function is linear over dt/2^LEVELS to below
/// rounding), moved on, as the series does, until the row is strictly positive (and the guard
/// not negative): a state a rounding short of the surface would make the mode entered leave it
/// at once. The chunk's end when neither crossed inside it or no earlier state is past.
fn inside_chunk(ev: &Event, x: &State, xn: &State, w: f64) -> (f64, State) {
    let (z0, z1) = (augment(x, w), augment(xn, w));
    let crossed = |r: &Row9| {
        let (a, b) = (r.dot(&z0), r.dot(&z1));
        (a < 0.0 && b >= 0.0).then(|| a / (a - b))
    };
    let theta = match (crossed(&ev.row), ev.guard.as_ref().and_then(crossed)) {
        (None, None) => return (1.0, *xn),
        (r, g) => r.unwrap_or(0.0).max(g.unwrap_or(0.0)),
    };
    let mut nudge = f64::EPSILON;
    let mut th = theta;
    while th < 1.0 {
        let xs = *x + (*xn - *x) * th;
        let zs = augment(&xs, w);
        if ev.row.dot(&zs) > 0.0 && ev.guard.is_none_or(|g| g.dot(&zs) >= 0.0) {
            return (th, xs);
        }
        th = theta + (1.0 - theta) * nudge;
        nudge *= 2.0;
    }
    (1.0, *xn)
}

/// Adds `share` of a chunk's energy integrals from z to the audit (a whole chunk, or the part
/// of a finest chunk before or after its event).
fn add_energy(a: &mut EnergyAudit, wt: &[Mat9; 3], z: &Z, share: f64) {
    a.road_work += (z.transpose() * wt[0] * z)[(0, 0)] * share;
    a.dissipated += (z.transpose() * wt[1] * z)[(0, 0)] * share;
    a.damper += (z.transpose() * wt[2] * z)[(0, 0)] * share;
}
