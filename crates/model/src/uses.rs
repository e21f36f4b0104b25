//! Which parameters a configuration uses. A value given for a part the configuration does not
//! have (a bump's height on a noise road, `c_sky` under the passive law, `k_stop` with rigid
//! stops) would change nothing and say nothing, so every place a user gives values (`--set`,
//! keyword arguments, a file over a preset, sweep axes) refuses it through [`ignored`].

use crate::config::{RoadSegment, RoadSpec};
use crate::error::ModelError;
use crate::params::Param;
use crate::params::Param as P;
use crate::words::{ControlLaw, RoadKind};
use crate::{Config, Kind, RawConfig};

/// The parameters whose values decide which others a configuration uses: a sweep over one of
/// them may use, in some rows, what the baseline alone ignores.
pub const DECIDERS: [Param; 8] = [
    Param::Kind,
    Param::BumpStops,
    Param::MR,
    Param::LH,
    Param::EndStop,
    Param::RoadKind,
    Param::Segments,
    Param::Law,
];

/// The road parameters a road kind reads (a sequence reads road.height and road.length only
/// when it has an obstacle segment; see [`ignored`]).
fn road_reads(kind: RoadKind) -> &'static [Param] {
    match kind {
        RoadKind::IsoFiltered => &[P::Class, P::SpeedKmh, P::Intensity, P::N00, P::Seed],
        RoadKind::IsoHarmonic => &[
            P::Class,
            P::SpeedKmh,
            P::Harmonics,
            P::NMin,
            P::NMax,
            P::Seed,
        ],
        RoadKind::Sine => &[P::Amplitude, P::Frequency],
        RoadKind::Csv => &[P::File, P::SpeedKmh],
        RoadKind::Flat => &[],
        RoadKind::Bump | RoadKind::Pothole | RoadKind::Step => {
            &[P::Height, P::Length, P::Start, P::SpeedKmh]
        }
        RoadKind::Sequence => &[
            P::Segments,
            P::SpeedKmh,
            P::Intensity,
            P::N00,
            P::Seed,
            P::Height,
            P::Length,
        ],
    }
}

/// The road kinds that read `p`, as words for a message.
fn road_kinds_reading(p: Param) -> String {
    let kinds: Vec<&str> = RoadKind::WORDS
        .iter()
        .copied()
        .filter(|w| RoadKind::parse(w).is_some_and(|k| road_reads(k).contains(&p)))
        .collect();
    match kinds.split_last() {
        Some((last, [])) => (*last).to_string(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// Why `cfg` ignores parameter `p`, in words, or None when it uses it. `raw` is the resolved
/// configuration `cfg` was validated from (an m_r given directly leaves the inertias unused).
pub fn ignored(raw: &RawConfig, cfg: &Config, p: Param) -> Option<String> {
    let control_law = cfg.control.law;
    match p {
        P::LS | P::KBump | P::CBump if cfg.vehicle.bump_stops.is_none() => {
            Some("the car has no bump stops (vehicle.bump_stops = true fits them)".into())
        }
        P::JM | P::JR | P::JG if raw.get(P::MR).is_some() => Some(
            "absorber.m_r is given directly, so the inertias do not enter (Eq. 3 is used only without it)"
                .into(),
        ),
        P::MH | P::KH | P::CH | P::LH | P::InertanceSplit | P::EndStop | P::KStop | P::CStop
            if cfg.kind == Kind::Traditional =>
        {
            Some("the traditional layout has no HVRS (kind = \"hvrs\" has)".into())
        }
        P::EndStop | P::KStop | P::CStop if cfg.hvrs.l_h.is_infinite() => Some(
            "hvrs.l_h = inf: the HVRS has no stroke limit, so no end stops (a finite hvrs.l_h has)"
                .into(),
        ),
        P::KStop | P::CStop if cfg.hvrs.end_stop == crate::config::EndStop::Rigid => Some(
            "the end stops are rigid (hvrs.end_stop = \"compliant\" reads the buffer's k_stop and c_stop)"
                .into(),
        ),
        P::CSky | P::CGround | P::HybridWeight | P::DutyMin | P::DutyMax | P::PwmLevels | P::Period
            if control_law == ControlLaw::Passive =>
        {
            Some("the passive law commands no duty (control.law = skyhook, groundhook or hybrid does)".into())
        }
        P::CSky if control_law == ControlLaw::Groundhook => {
            Some("the groundhook law has no skyhook term (skyhook and hybrid have)".into())
        }
        P::CGround if control_law == ControlLaw::Skyhook => {
            Some("the skyhook law has no groundhook term (groundhook and hybrid have)".into())
        }
        P::DU | P::RD | P::CS if control_law != ControlLaw::Passive => Some(format!(
            "the {} law commands the duty itself, between control.duty_min and control.duty_max",
            control_law.word()
        )),
        P::HybridWeight if control_law != ControlLaw::Hybrid => Some(format!(
            "only the hybrid law weighs skyhook against groundhook (control.law = {})",
            control_law.word()
        )),
        P::Class | P::SpeedKmh | P::Intensity | P::N00 | P::Seed | P::Harmonics | P::NMin | P::NMax | P::Amplitude
        | P::Frequency | P::File | P::Height | P::Length | P::Start | P::Segments => road_ignores(cfg, p),
        _ => None,
    }
}

/// Why the road of `cfg` ignores road parameter `p`, or None when it reads it.
fn road_ignores(cfg: &Config, p: Param) -> Option<String> {
    let word = cfg.road.kind_word();
    let kind = RoadKind::parse(word)?;
    let has_obstacle = match &cfg.road {
        RoadSpec::Sequence { segments, .. } => segments
            .iter()
            .any(|s| matches!(s, RoadSegment::Obstacle(..))),
        _ => true,
    };
    if road_reads(kind).contains(&p) {
        if matches!(p, Param::Height | Param::Length) && !has_obstacle {
            return Some(
                "the sequence road has no bump, pothole or step segment to give it to".into(),
            );
        }
        return None;
    }
    Some(format!(
        "the {word} road does not read it (road.kind = {} does)",
        road_kinds_reading(p)
    ))
}

/// Refuses the first of `given` (parameters the user gave) that `cfg` ignores, naming it, its
/// value and why. `raw` is the resolved configuration `cfg` was validated from.
pub fn refuse_ignored(
    raw: &RawConfig,
    cfg: &Config,
    given: impl IntoIterator<Item = Param>,
) -> Result<(), ModelError> {
    refuse_where(raw, cfg, given, ignored)
}

/// [`refuse_ignored`] with another reader's `ignored` (a command that reads a configuration
/// its own way).
pub fn refuse_where(
    raw: &RawConfig,
    cfg: &Config,
    given: impl IntoIterator<Item = Param>,
    ignored: impl Fn(&RawConfig, &Config, Param) -> Option<String>,
) -> Result<(), ModelError> {
    for p in given {
        if let Some(why) = ignored(raw, cfg, p) {
            return Err(ModelError::Unused {
                field: p.def().dotted(),
                value: raw.get(p).map_or_else(String::new, ToString::to_string),
                why,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(sets: &[(&str, &str)]) -> (RawConfig, Config) {
        let overrides: Vec<(String, String)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let raw = crate::presets::compose(None, None, &overrides).expect("composes");
        let cfg = Config::from_raw(&raw).expect("valid");
        (raw, cfg)
    }

    #[test]
    fn the_bench_configuration_uses_what_it_is_given_and_ignores_the_rest() {
        let (raw, c) = cfg(&[]);
        for p in [
            Param::KH,
            Param::LH,
            Param::EndStop,
            Param::Class,
            Param::Seed,
        ] {
            assert_eq!(ignored(&raw, &c, p), None, "{p:?}");
        }
        for p in [
            Param::KStop,
            Param::KBump,
            Param::CSky,
            Param::Height,
            Param::Amplitude,
            Param::Harmonics,
            Param::Segments,
        ] {
            assert!(ignored(&raw, &c, p).is_some(), "{p:?}");
        }
    }

    #[test]
    fn each_deciding_setting_turns_its_parameters_on() {
        let on = |sets: &[(&str, &str)], p: Param| {
            let (raw, c) = cfg(sets);
            ignored(&raw, &c, p).is_none()
        };
        assert!(on(&[("bump_stops", "true")], Param::KBump));
        assert!(on(&[("end_stop", "compliant")], Param::KStop));
        assert!(!on(
            &[("end_stop", "compliant"), ("l_h", "inf")],
            Param::KStop
        ));
        assert!(!on(&[("l_h", "inf")], Param::EndStop));
        assert!(!on(&[("kind", "traditional")], Param::KH));
        assert!(on(&[("law", "skyhook")], Param::CSky));
        assert!(!on(&[("law", "skyhook")], Param::CGround));
        assert!(!on(&[("law", "groundhook")], Param::CSky));
        assert!(on(&[("law", "hybrid")], Param::HybridWeight));
        assert!(!on(&[("law", "skyhook")], Param::HybridWeight));
        assert!(on(&[], Param::RD) && !on(&[("law", "skyhook")], Param::RD));
        assert!(!on(&[("m_r", "5")], Param::JM));
        assert!(on(&[], Param::JM));
        let bump = [("road.kind", "bump"), ("height", "0.05"), ("length", "1")];
        assert!(on(&bump, Param::Height) && on(&bump, Param::Start));
        assert!(!on(&bump, Param::Class) && !on(&bump, Param::Seed));
        let seq = [("road.kind", "sequence"), ("segments", "C:20, flat:5")];
        assert!(on(&seq, Param::Seed) && !on(&seq, Param::Height) && !on(&seq, Param::Class));
        let seq_bump = [
            ("road.kind", "sequence"),
            ("segments", "C:20, bump"),
            ("height", "0.05"),
            ("length", "1"),
        ];
        assert!(on(&seq_bump, Param::Height));
        assert!(!on(
            &[
                ("road.kind", "sine"),
                ("amplitude", "0.01"),
                ("frequency", "2")
            ],
            Param::SpeedKmh
        ));
        assert!(!on(&[("road.kind", "flat")], Param::SpeedKmh));
    }

    #[test]
    fn a_refusal_names_the_field_its_value_and_what_would_read_it() {
        let (raw, c) = cfg(&[("height", "0.1")]);
        let e = refuse_ignored(&raw, &c, [Param::KH, Param::Height])
            .expect_err("height is ignored")
            .to_string();
        assert_eq!(
            e,
            "road.height = 0.1 is not used: the iso-filtered road does not read it (road.kind = bump, pothole, step or sequence does); leave it out"
        );
        let (raw, c) = cfg(&[("k_stop", "1e6")]);
        let e = refuse_ignored(&raw, &c, [Param::KStop])
            .expect_err("rigid stops")
            .to_string();
        assert!(
            e.starts_with("hvrs.k_stop = 1000000 is not used: the end stops are rigid"),
            "{e}"
        );
    }
}
