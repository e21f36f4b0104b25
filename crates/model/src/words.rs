//! The word-valued settings (layout, end stop, road model, noise convention, control law,
//! method): each an enum whose words are defined once, beside its variants, and used by the
//! parameter table, the reader and every message that names them.

use std::fmt;

macro_rules! words {
    ($(
        $(#[doc = $doc:literal])+
        $name:ident { $( $(#[doc = $vdoc:literal])+ $variant:ident = $word:literal, )+ }
    )*) => {$(
        $(#[doc = $doc])+
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[doc = $vdoc])+ $variant, )+
        }

        impl $name {
            /// The words, in variant order.
            pub const WORDS: &'static [&'static str] = &[$($word),+];
            const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The word of this variant.
            pub fn word(self) -> &'static str {
                match self { $($name::$variant => $word,)+ }
            }

            /// The variant of a word (any case).
            pub fn parse(word: &str) -> Option<$name> {
                Self::WORDS
                    .iter()
                    .position(|w| w.eq_ignore_ascii_case(word))
                    .map(|i| Self::ALL[i])
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.word())
            }
        }
    )*};
}

words! {
    /// Which suspension layout to simulate (SPEC §2).
    Kind {
        /// Eq. 4: spring, damper and inerter all between sprung and unsprung mass.
        Traditional = "traditional",
        /// Eq. 10: shock absorber between sprung mass and the HVRS node.
        Hvrs = "hvrs",
    }
    /// How the HVRS stroke limit L_h is enforced (SPEC §2).
    EndStopKind {
        /// Plastic impact on a rigid stop, resolved with the coupled mass matrix.
        Rigid = "rigid",
        /// A rubber buffer: stop stiffness and damping beyond L_h.
        Compliant = "compliant",
    }
    /// Road excitation models (SPEC §4).
    RoadKind {
        /// First-order filtered white noise, `ż_r = −2π n00 v z_r + 2π n0 √(G_d v) w`.
        IsoFiltered = "iso-filtered",
        /// Harmonic superposition with the exact ISO 8608 spectrum.
        IsoHarmonic = "iso-harmonic",
        /// A sine in time: amplitude (m) and frequency (Hz).
        Sine = "sine",
        /// A measured profile, CSV of distance (m), height (m).
        Csv = "csv",
        /// A flat road (free response from the initial state).
        Flat = "flat",
        /// A cosine bump: road.height over road.length, after road.start of flat road.
        Bump = "bump",
        /// A cosine pothole: road.height deep over road.length.
        Pothole = "pothole",
        /// A step of road.height rising over road.length (half cosine).
        Step = "step",
        /// Segments one after another (road.segments).
        Sequence = "sequence",
    }
    /// The tyre's contact with the road.
    TyreModel {
        /// Linear spring and damper, always in contact (the paper's model; may pull).
        Linear = "linear",
        /// Pushes only: the wheel lifts off when the tyre force would pull.
        Unilateral = "unilateral",
    }
    /// White-noise intensity convention of the filtered road (SPEC §4).
    NoiseIntensity {
        /// Unit two-sided intensity: road-velocity PSD twice ISO; matches the paper's Table 6.
        Unit = "unit",
        /// Intensity 1/2: road-velocity PSD equals ISO `4π² G_d(n0) n0² v`.
        Iso = "iso",
    }
    /// Semi-active control laws (SPEC §6).
    ControlLaw {
        /// Constant damping from the absorber's duty, resistance or c_s.
        Passive = "passive",
        /// Eq. 27 skyhook on sprung velocity.
        Skyhook = "skyhook",
        /// Groundhook on the damper's lower-end velocity.
        Groundhook = "groundhook",
        /// Weighted sum of skyhook and groundhook forces.
        Hybrid = "hybrid",
    }
    /// Time-stepping method.
    Method {
        /// Exact discretisation of each linear mode (matrix exponential, road input held per step).
        Exact = "exact",
        /// Classic fourth-order Runge–Kutta, input held per step; refused beyond its stability or accuracy limit.
        Rk4 = "rk4",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip_and_print_as_written() {
        for w in RoadKind::WORDS {
            assert_eq!(RoadKind::parse(w).map(RoadKind::word), Some(*w));
        }
        assert_eq!(Method::parse("RK4"), Some(Method::Rk4));
        assert_eq!(Method::parse("euler"), None);
        assert_eq!(Kind::Hvrs.to_string(), "hvrs");
    }
}
