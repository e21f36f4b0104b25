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
    }
}
