//! What became of a configuration: `ok`, or why not, written and read back in one place.

use std::fmt;

/// The status column of a sweep row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// Every requested analysis gave trustworthy numbers.
    Ok,
    /// The configuration is not physical (a parameter out of range).
    Invalid(String),
    /// The configuration is valid but the step is refused (RK4 beyond its stability or accuracy
    /// limit, or too long for a stop mode's ringing or events).
    Refused(String),
    /// The run left the finite range, or its stop chattered.
    Diverged(String),
    /// The linear system is unstable: no stationary statistics exist.
    Unstable(String),
    /// The stationary solution cannot be trusted to the digits reported.
    IllConditioned(String),
    /// Something else went wrong (a bug: please report).
    Failed(String),
}

impl Status {
    /// The word before the colon.
    pub fn kind(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Invalid(_) => "invalid",
            Status::Refused(_) => "refused",
            Status::Diverged(_) => "diverged",
            Status::Unstable(_) => "unstable",
            Status::IllConditioned(_) => "ill-conditioned",
            Status::Failed(_) => "failed",
        }
    }

    /// True for [`Status::Ok`].
    pub fn is_ok(&self) -> bool {
        matches!(self, Status::Ok)
    }

    /// Reads a status cell back; None when it is none of the forms [`Status`] writes.
    pub fn parse(cell: &str) -> Option<Status> {
        if cell == "ok" {
            return Some(Status::Ok);
        }
        let (kind, reason) = cell.split_once(": ")?;
        let r = reason.to_string();
        Some(match kind {
            "invalid" => Status::Invalid(r),
            "refused" => Status::Refused(r),
            "diverged" => Status::Diverged(r),
            "unstable" => Status::Unstable(r),
            "ill-conditioned" => Status::IllConditioned(r),
            "failed" => Status::Failed(r),
            _ => return None,
        })
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Ok => f.write_str("ok"),
            Status::Invalid(r)
            | Status::Refused(r)
            | Status::Diverged(r)
            | Status::Unstable(r)
            | Status::IllConditioned(r)
            | Status::Failed(r) => write!(f, "{}: {r}", self.kind()),
        }
    }
}

impl From<&hvrs_integrator::SimError> for Status {
    fn from(e: &hvrs_integrator::SimError) -> Status {
        use hvrs_integrator::SimError as E;
        // Line breaks would split a row; a reason is one line.
        let r = e.to_string().replace('\n', " ");
        match e {
            E::Model(_) => Status::Invalid(r),
            E::UnstableStep { .. }
            | E::InaccurateStep { .. }
            | E::TooFastForStep { .. }
            | E::UnsampledRinging { .. } => Status::Refused(r),
            E::Diverged { .. } | E::Chatter { .. } | E::NotFinite { .. } => Status::Diverged(r),
            E::Unstable { .. } => Status::Unstable(r),
            E::IllConditioned { .. } => Status::IllConditioned(r),
            E::Record(_) | E::Internal(_) => Status::Failed(r),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_reads_back_as_written() {
        for s in [
            Status::Ok,
            Status::Invalid("hvrs.k_h = -1 is out of range: must be finite and > 0".into()),
            Status::Refused("x".into()),
            Status::Diverged("diverged at t = 3 s: a, b".into()),
            Status::Unstable("the free linear system has a pole at +0.1 1/s".into()),
            Status::IllConditioned("residual 1e-3".into()),
            Status::Failed("y".into()),
        ] {
            assert_eq!(Status::parse(&s.to_string()), Some(s.clone()), "{s}");
        }
        assert_eq!(Status::parse("maybe"), None);
        assert_eq!(Status::parse("weird: x"), None);
    }
}
