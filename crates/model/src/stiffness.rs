//! How far apart a configuration's springs may be. Every spring force is k·(x_a − x_b) of
//! coordinates a few centimetres large, so rounding leaves it an error of about ε·k·|x|:
//! beyond [`MAX_SPREAD`] between the stiffest and the softest spring that error reaches 1e-5
//! of the soft springs' forces (ε = 2.2e-16), and the results stop being numbers to trust
//! (measured: k_h = 1e16 N/m against k_s = 2e4 N/m leaves an energy-balance residual of
//! 3.5e-4 of the road's work, 1e18 N/m 2e-2 and σ z̈_s eight times too large, 1e20 N/m a
//! frequency response without its wheel-hop peak).

use crate::config::{BumpStops, EndStop, Hvrs, Kind, Vehicle};
use crate::error::ModelError;
use crate::fmt::num;

/// Largest ratio of the stiffest to the softest spring of a configuration.
pub const MAX_SPREAD: f64 = 1e11;

/// Refuses springs more than [`MAX_SPREAD`] apart, naming the one farther from the paper's
/// scale (10⁵ N/m) and the range that keeps it within the spread of the others.
pub fn check_spread(vehicle: &Vehicle, kind: Kind, hvrs: &Hvrs) -> Result<(), ModelError> {
    let mut springs = vec![("vehicle.k_s", vehicle.k_s), ("vehicle.k_u", vehicle.k_u)];
    if let Some(BumpStops { k, .. }) = vehicle.bump_stops {
        springs.push(("vehicle.k_bump", k));
    }
    if kind == Kind::Hvrs {
        springs.push(("hvrs.k_h", hvrs.k_h));
        if let EndStop::Compliant { k_stop, .. } = hvrs.end_stop {
            if hvrs.l_h.is_finite() {
                springs.push(("hvrs.k_stop", k_stop));
            }
        }
    }
    let by_k = |a: &&(&str, f64), b: &&(&str, f64)| a.1.total_cmp(&b.1);
    let (Some(&soft), Some(&stiff)) = (springs.iter().min_by(by_k), springs.iter().max_by(by_k))
    else {
        return Ok(());
    };
    if stiff.1 <= MAX_SPREAD * soft.1 {
        return Ok(());
    }
    let spread = format!(
        "springs may be at most {} times apart, for rounding to keep 1e-5 of their forces",
        num(MAX_SPREAD)
    );
    // The spring farther, in decades, from the paper's 10⁵ N/m is the one to change.
    let (field, value, range) = if stiff.1.log10() - 5.0 >= 5.0 - soft.1.log10() {
        let most = MAX_SPREAD * soft.1;
        (
            stiff.0,
            stiff.1,
            format!(
                "≤ {} N/m against {} = {} N/m: {spread}",
                num(most),
                soft.0,
                num(soft.1)
            ),
        )
    } else {
        let least = stiff.1 / MAX_SPREAD;
        (
            soft.0,
            soft.1,
            format!(
                "≥ {} N/m against {} = {} N/m: {spread}",
                num(least),
                stiff.0,
                num(stiff.1)
            ),
        )
    };
    Err(ModelError::OutOfRange {
        field: field.to_string(),
        value: num(value),
        range,
    })
}

#[cfg(test)]
mod tests {
    use crate::config::Config;

    fn cfg(sets: &[(&str, &str)]) -> Result<Config, String> {
        let mut raw = crate::presets::preset("paper-bench").map_err(|e| e.to_string())?;
        for (k, v) in sets {
            raw.set_str(k, v).map_err(|e| e.to_string())?;
        }
        Config::from_raw(&raw).map_err(|e| e.to_string())
    }

    #[test]
    fn springs_too_far_apart_are_refused_naming_the_one_to_change() {
        // Within the spread: the paper's springs, a stiff HVRS, a feather-soft main spring.
        for sets in [
            &[][..],
            &[("k_h", "1e15")],
            &[("k_s", "1e-5")],
            &[("end_stop", "compliant"), ("k_stop", "1e15")],
            &[
                ("end_stop", "compliant"),
                ("k_stop", "1e30"),
                ("l_h", "inf"),
            ],
        ] {
            assert!(cfg(sets).is_ok(), "{sets:?}: {:?}", cfg(sets).err());
        }
        for (sets, start) in [
            (&[("k_h", "1e18")][..], "hvrs.k_h = 1000000000000000000 is out of range: must be ≤ 2000000000000000 N/m against vehicle.k_s = 20000 N/m"),
            (&[("k_s", "1e-7")], "vehicle.k_s = 0.0000001 is out of range: must be ≥ 0.0000018 N/m against vehicle.k_u = 180000 N/m"),
            (&[("k_u", "1e300")], "vehicle.k_u = 1e300 is out of range: must be ≤ 2000000000000000 N/m"),
            (&[("end_stop", "compliant"), ("k_stop", "1e25")], "hvrs.k_stop = 1e25 is out of range"),
            (&[("bump_stops", "true"), ("k_bump", "1e300")], "vehicle.k_bump = 1e300 is out of range"),
        ] {
            let msg = cfg(sets).err().unwrap_or_default();
            assert!(msg.starts_with(start), "{sets:?}: {msg}");
        }
        // The traditional layout has no node spring to count.
        assert!(cfg(&[("kind", "traditional"), ("k_h", "1e30")]).is_ok());
    }
}
