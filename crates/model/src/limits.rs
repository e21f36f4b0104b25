//! Bounds on what a user's numbers may make hvrs allocate: every buffer whose size follows
//! from the input is estimated before it is made and refused beyond [`MAX_BUFFER`], with the
//! estimate, the limit and the way around, instead of an out-of-memory kill.

use crate::error::ModelError;

/// Largest single buffer a run, a sweep or a Python call allocates from user input, bytes.
pub const MAX_BUFFER: u64 = 2 << 30;

/// Refuses a buffer of `count` items of `bytes_each` bytes beyond [`MAX_BUFFER`]; the message
/// names the field that sets its size, what the buffer holds and how to avoid it.
pub fn check_buffer(
    field: &str,
    value: &str,
    what: &str,
    count: u64,
    bytes_each: u64,
    way_around: &str,
) -> Result<(), ModelError> {
    let bytes = count.saturating_mul(bytes_each);
    if bytes <= MAX_BUFFER {
        return Ok(());
    }
    Err(ModelError::OutOfRange {
        field: field.to_string(),
        value: value.to_string(),
        range: format!(
            "small enough for {what} to fit in {} GB ({count} × {bytes_each} B = {:.1} GB asked); {way_around}",
            MAX_BUFFER >> 30,
            bytes as f64 / 1e9
        ),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_buffer_beyond_the_limit_is_refused_with_the_estimate() {
        assert!(super::check_buffer("sim.t_end", "20", "x", 1000, 8, "").is_ok());
        let e = super::check_buffer(
            "sim.dt",
            "1e-8",
            "the road",
            2_000_000_001,
            8,
            "use a larger dt",
        )
        .expect_err("too big");
        let m = e.to_string();
        assert!(
            m.starts_with("sim.dt = 1e-8 is out of range")
                && m.contains("16.0 GB asked")
                && m.contains("larger dt"),
            "{m}"
        );
    }
}
