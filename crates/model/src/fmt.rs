//! Numbers as a user reads them in messages, file headers and table cells.

/// The shortest text that gives back the same bits; in scientific form when the plain form
/// would be longer than 25 characters (1e-300 rather than three hundred zeros).
pub fn num(v: f64) -> String {
    let plain = format!("{v}");
    if plain.len() <= 25 {
        plain
    } else {
        format!("{v:e}")
    }
}

/// A value with `digits` significant digits for a table (whole numbers as they are).
pub fn significant(v: f64, digits: i32) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        return format!("{v}");
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let decimals = digits - 1 - v.abs().log10().floor().clamp(-12.0, 15.0) as i32;
    format!("{v:.*}", decimals.max(0) as usize)
}

/// `v` rounded down (`up` false) or up to `digits` significant digits, for a bound a message
/// names: rounded towards the side that is allowed, the printed bound is one that runs.
pub fn round_bound(v: f64, digits: i32, up: bool) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let unit = 10f64.powf(v.log10().floor() - f64::from(digits - 1));
    let q = v / unit;
    (if up { q.ceil() } else { q.floor() }) * unit
}

/// [`round_bound`] as a message prints it: the rounded digits only (1.89, not the
/// 1.8900000000000001 that the rounding's multiplication leaves).
pub fn bound(v: f64, digits: i32, up: bool) -> String {
    let r = round_bound(v, digits, up);
    let text = format!("{:.*e}", (digits.max(1) - 1) as usize, r);
    text.parse::<f64>().map(num).unwrap_or(text)
}

/// A value with its unit ("–" and "" mean none).
pub fn with_unit(v: f64, digits: i32, unit: &str) -> String {
    match unit {
        "" | "–" => significant(v, digits),
        u => format!("{} {u}", significant(v, digits)),
    }
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn numbers_are_short_and_give_back_their_bits() {
        for v in [
            0.1,
            1e-300,
            -2.5e307,
            1.0 / 3.0,
            0.0000021817238409798107,
            123456.0,
            f64::INFINITY,
            -0.0,
            5e-324,
        ] {
            let t = num(v);
            assert!(t.len() <= 25, "{t}");
            assert_eq!(t.parse::<f64>().map(f64::to_bits), Ok(v.to_bits()), "{t}");
        }
        assert_eq!(num(1e-300), "1e-300");
        assert_eq!(num(0.0000021817238409798107), "0.0000021817238409798107");
        assert_eq!(num(30000.0), "30000");
        assert!(num(f64::NAN) == "NaN");
        assert_eq!(super::significant(1.39771, 5), "1.3977");
        assert_eq!(super::significant(0.0146871, 5), "0.014687");
        assert_eq!(super::significant(830.934, 5), "830.93");
        assert_eq!(super::significant(29.0, 5), "29");
        assert_eq!(super::with_unit(0.5, 3, "–"), "0.500");
    }

    #[test]
    fn a_bound_is_rounded_towards_its_allowed_side() {
        use super::round_bound;
        // A longest step rounds down, a lightest mass up: the printed value is inside.
        for (v, up) in [(4.9916006e-8, false), (2.54999e-4, true), (123456.7, false)] {
            let r = round_bound(v, 4, up);
            assert!(if up { r >= v } else { r <= v }, "{v} → {r}");
            assert!((r - v).abs() <= 1e-3 * v, "{v} → {r}");
            let shown: f64 = format!("{r:.3e}").parse().expect("printed");
            assert!(if up { shown >= v } else { shown <= v }, "{v} → {shown}");
        }
        assert_eq!(
            format!("{:.3e}", round_bound(4.9916006e-8, 4, false)),
            "4.991e-8"
        );
        assert_eq!(
            format!("{:.3e}", round_bound(2.54999e-4, 4, true)),
            "2.550e-4"
        );
        assert!(round_bound(f64::INFINITY, 4, true).is_infinite());
    }
}
