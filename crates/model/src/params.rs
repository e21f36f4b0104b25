//! Every configuration parameter, defined once (the model of ripgrep's `flags/defs.rs`): its
//! section and name in a TOML file, its unit, what it means, the values it takes and its value
//! in the paper's bench set (SPEC §3). The TOML reader and writer, `--set` and sweep-axis
//! names, the parameter lists of the CLI and of Python, and `hvrs parameters` are all derived
//! from [`TABLE`]. Adding a parameter is one row here plus the physics that reads it.

use std::fmt;

use crate::words;

/// Where a parameter lives in a configuration file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Section {
    /// The top level of the file (`kind`).
    Top,
    /// `[vehicle]`: the quarter car.
    Vehicle,
    /// `[absorber]`: the regenerative shock absorber (Tables 1 and 4).
    Absorber,
    /// `[hvrs]`: the high-frequency vibration reduction structure.
    Hvrs,
    /// `[road]`: the road input (SPEC §4).
    Road,
    /// `[control]`: the semi-active controller (SPEC §6).
    Control,
    /// `[sim]`: time stepping.
    Sim,
}

impl Section {
    /// Every section, in file order.
    pub const ALL: [Section; 7] = [
        Section::Top,
        Section::Vehicle,
        Section::Absorber,
        Section::Hvrs,
        Section::Road,
        Section::Control,
        Section::Sim,
    ];

    /// The table name in a file (empty for the top level).
    pub fn name(self) -> &'static str {
        match self {
            Section::Top => "",
            Section::Vehicle => "vehicle",
            Section::Absorber => "absorber",
            Section::Hvrs => "hvrs",
            Section::Road => "road",
            Section::Control => "control",
            Section::Sim => "sim",
        }
    }

    /// The section of a table name.
    pub fn from_name(name: &str) -> Option<Section> {
        Section::ALL
            .into_iter()
            .find(|s| *s != Section::Top && s.name() == name)
    }
}

/// The allowed range of a real-valued parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// In [0, 1].
    Unit,
    /// In (0, 1] (a PWM duty; 0 would be an open circuit).
    Duty,
    /// > 0, `inf` allowed (a stroke limit; `inf` for none).
    PositiveOrInf,
    /// Any finite number (a height that may be negative).
    Finite,
}

impl Range {
    /// True when `v` is allowed.
    pub fn contains(self, v: f64) -> bool {
        match self {
            Range::Positive => v > 0.0 && v.is_finite(),
            Range::NonNegative => v >= 0.0 && v.is_finite(),
            Range::Unit => (0.0..=1.0).contains(&v),
            Range::Duty => v > 0.0 && v <= 1.0,
            Range::PositiveOrInf => v > 0.0,
            Range::Finite => v.is_finite(),
        }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Range::Positive => "finite and > 0",
            Range::NonNegative => "finite and ≥ 0",
            Range::Unit => "in [0, 1]",
            Range::Duty => "in (0, 1] (d_u = 0 is open circuit: use c_s = 0)",
            Range::PositiveOrInf => "> 0 (inf for no stroke limit)",
            Range::Finite => "finite",
        })
    }
}

/// What values a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real number in SI units within a range.
    Real(Range),
    /// A whole number in `min..=max`.
    Count {
        /// Smallest allowed.
        min: u64,
        /// Largest allowed.
        max: u64,
    },
    /// Any whole number ≥ 0 (a random seed).
    Seed,
    /// One word of a list (matched without regard to case).
    Word(&'static [&'static str]),
    /// true or false.
    Flag,
    /// A file path.
    Path,
    /// A short text in its own syntax (described here).
    Text(&'static str),
}

impl Kind {
    /// The allowed values in words, as messages and `hvrs parameters` print them.
    pub fn describe(&self) -> String {
        match self {
            Kind::Real(r) => r.to_string(),
            Kind::Count { min, max } => format!("in {min}..={max}"),
            Kind::Seed => "a whole number ≥ 0".into(),
            Kind::Word(w) => format!("one of {}", w.join(", ")),
            Kind::Flag => "true or false".into(),
            Kind::Path => "a file path".into(),
            Kind::Text(what) => (*what).into(),
        }
    }
}

/// A parameter's value in the paper's bench set (the `paper-bench` preset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bench {
    /// Not set: the parameter is optional or derived.
    Unset,
    /// A real number, SI.
    Real(f64),
    /// A whole number.
    Whole(u64),
    /// A word.
    Word(&'static str),
    /// A flag.
    Flag(bool),
}

/// Parameters that give the same quantity in different ways: at most one may be set, and
/// setting one clears the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// The passive damping: d_u, r_d or c_s.
    Damping,
}

/// One parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamDef {
    /// The parameter.
    pub id: Param,
    /// Its section.
    pub section: Section,
    /// Its name within the section (`k_h`).
    pub name: &'static str,
    /// SI unit ("–" for a ratio, "" for words and flags).
    pub unit: &'static str,
    /// What it is, in one line.
    pub doc: &'static str,
    /// The values it takes.
    pub kind: Kind,
    /// Its value in the paper's bench set.
    pub bench: Bench,
    /// Alternatives it excludes.
    pub group: Option<Group>,
}

impl ParamDef {
    /// The dotted name (`hvrs.k_h`; `kind` at the top level).
    pub fn dotted(&self) -> String {
        match self.section {
            Section::Top => self.name.to_string(),
            s => format!("{}.{}", s.name(), self.name),
        }
    }
}

macro_rules! parameters {
    ($(
        $(#[doc = $doc:literal])+
        $id:ident = $section:ident . $name:ident [$unit:literal] $kind:expr, $bench:expr $(, $group:ident)?;
    )*) => {
        /// A configuration parameter (index into [`TABLE`]).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[allow(non_camel_case_types)]
        pub enum Param {
            $( $(#[doc = $doc])+ $id, )*
        }

        /// Every parameter, in file order.
        pub static TABLE: &[ParamDef] = &[
            $( ParamDef {
                id: Param::$id,
                section: Section::$section,
                name: stringify!($name),
                unit: $unit,
                doc: concat!($($doc),+),
                kind: $kind,
                bench: $bench,
                group: parameters!(@group $($group)?),
            }, )*
        ];
    };
    (@group) => { None };
    (@group $g:ident) => { Some(Group::$g) };
}

use Bench::{Real as B, Unset, Whole, Word as W};
use Kind::{Count, Flag, Path, Real, Seed, Text, Word};
use Range::{Finite, NonNegative, Positive, PositiveOrInf, Unit};

/// ISO 8608 classes.
pub const ROAD_CLASSES: &[&str] = &["A", "B", "C", "D", "E", "F", "G", "H"];

parameters! {
    /// Suspension layout: traditional (Eq. 4) or with the HVRS (Eq. 10).
    Kind = Top.kind [""] Word(words::Kind::WORDS), W("hvrs");
    /// Tyre model: linear (the paper's, may pull on the road) or unilateral (lifts off).
    Tyre = Top.tyre [""] Word(words::TyreModel::WORDS), W("linear");

    /// Sprung mass m_s (a quarter of the body).
    MS = Vehicle.m_s ["kg"] Real(Positive), B(312.5);
    /// Unsprung mass m_u (wheel, hub, brake).
    MU = Vehicle.m_u ["kg"] Real(Positive), B(43.5);
    /// Suspension spring k_s between body and wheel.
    KS = Vehicle.k_s ["N/m"] Real(Positive), B(20000.0);
    /// Tyre stiffness k_u.
    KU = Vehicle.k_u ["N/m"] Real(Positive), B(180000.0);
    /// Tyre damping c_u (ε c_s = 0.043 × 1274.7).
    CU = Vehicle.c_u ["N·s/m"] Real(NonNegative), B(54.8);
    /// Compliant bump stops on the suspension deflection s_d at ±L_s (default off).
    BumpStops = Vehicle.bump_stops [""] Flag, Unset;
    /// Suspension stroke L_s to the bump stops (the paper's 100 mm).
    LS = Vehicle.l_s ["m"] Real(Positive), B(0.1);
    /// Bump-stop stiffness beyond L_s (an assumption: the paper gives none).
    KBump = Vehicle.k_bump ["N/m"] Real(Positive), B(5.0e5);
    /// Bump-stop damping beyond L_s (an assumption).
    CBump = Vehicle.c_bump ["N·s/m"] Real(NonNegative), B(1000.0);

    /// Motor rotor inertia J_m (Table 1).
    JM = Absorber.j_m ["kg·m²"] Real(NonNegative), B(0.000136);
    /// Planetary gearbox inertia J_r (Table 1).
    JR = Absorber.j_r ["kg·m²"] Real(NonNegative), B(0.00005);
    /// Pinion inertia J_g (Table 1).
    JG = Absorber.j_g ["kg·m²"] Real(NonNegative), B(0.00013);
    /// Gearbox ratio i_r (Table 1).
    IR = Absorber.i_r ["–"] Real(Positive), B(16.0);
    /// Pinion pitch radius r_g (Table 1).
    RG = Absorber.r_g ["m"] Real(Positive), B(0.0285);
    /// Motor back-EMF constant k_e (Table 4).
    KE = Absorber.k_e ["V/(r/min)"] Real(Positive), B(0.057);
    /// Motor torque constant k_t (Table 4).
    KT = Absorber.k_t ["N·m/A"] Real(Positive), B(0.454);
    /// Motor winding resistance R_m (Table 4).
    RM = Absorber.r_m ["Ω"] Real(Positive), B(1.1);
    /// Dissipation (load) resistor R_r that the PWM switch connects (Table 4).
    RR = Absorber.r_r ["Ω"] Real(Positive), B(20.0);
    /// PWM duty d_u of the load switch, R_d = R_r/d_u (Eq. 25); one of d_u, r_d, c_s.
    DU = Absorber.d_u ["–"] Real(Range::Duty), Unset, Damping;
    /// Effective dissipation resistance R_d ≥ R_r (Eq. 25); one of d_u, r_d, c_s.
    RD = Absorber.r_d ["Ω"] Real(Positive), B(60.0), Damping;
    /// Damping coefficient c_s given directly (instead of Eq. 26); one of d_u, r_d, c_s.
    CS = Absorber.c_s ["N·s/m"] Real(NonNegative), Unset, Damping;
    /// Equivalent inertial mass m_r given directly (otherwise Eq. 3 from the inertias).
    MR = Absorber.m_r ["kg"] Real(NonNegative), Unset;

    /// HVRS node mass m_h (ς m_u = 0.006 × 43.5).
    MH = Hvrs.m_h ["kg"] Real(Positive), B(0.261);
    /// HVRS stiffness k_h between node and wheel.
    KH = Hvrs.k_h ["N/m"] Real(Positive), B(30000.0);
    /// HVRS damping c_h between node and wheel.
    CH = Hvrs.c_h ["N·s/m"] Real(NonNegative), B(268.0);
    /// HVRS stroke limit L_h on s = z_h − z_u (u_h L_s = 0.1 × 100 mm); inf for none.
    LH = Hvrs.l_h ["m"] Real(PositiveOrInf), B(0.01);
    /// Fraction of m_r on the wheel side of the HVRS (0: Eq. 10).
    InertanceSplit = Hvrs.inertance_split ["–"] Real(Unit), B(0.0);
    /// End-stop model at ±L_h: rigid (plastic impact) or compliant (rubber buffer).
    EndStop = Hvrs.end_stop [""] Word(words::EndStopKind::WORDS), W("rigid");
    /// Compliant end-stop stiffness beyond L_h.
    KStop = Hvrs.k_stop ["N/m"] Real(Positive), B(2.0e6);
    /// Compliant end-stop damping beyond L_h.
    CStop = Hvrs.c_stop ["N·s/m"] Real(NonNegative), B(200.0);

    /// Road model.
    RoadKind = Road.kind [""] Word(words::RoadKind::WORDS), W("iso-filtered");
    /// ISO 8608 road class, A (best) to H.
    Class = Road.class [""] Word(ROAD_CLASSES), W("C");
    /// Vehicle speed.
    SpeedKmh = Road.speed_kmh ["km/h"] Real(Positive), B(60.0);
    /// White-noise intensity of the filtered road: unit (the paper's Table 6) or iso (1/2).
    Intensity = Road.intensity [""] Word(words::NoiseIntensity::WORDS), W("unit");
    /// Lower cut-off spatial frequency n00 of the filtered road.
    N00 = Road.n00 ["cycle/m"] Real(Positive), B(0.011);
    /// Random seed of the road.
    Seed = Road.seed [""] Seed, Whole(1);
    /// Number of harmonics of the harmonic road.
    Harmonics = Road.harmonics [""] Count { min: 1, max: 100_000 }, Unset;
    /// Lowest spatial frequency of the harmonic road (default 0.011).
    NMin = Road.n_min ["cycle/m"] Real(Positive), Unset;
    /// Highest spatial frequency of the harmonic road (default 2.83).
    NMax = Road.n_max ["cycle/m"] Real(Positive), Unset;
    /// Sine road amplitude.
    Amplitude = Road.amplitude ["m"] Real(NonNegative), Unset;
    /// Sine road frequency.
    Frequency = Road.frequency ["Hz"] Real(Positive), Unset;
    /// Measured profile: CSV of distance (m), height (m).
    File = Road.file [""] Path, Unset;
    /// Height of a bump or step (negative: a step down), depth of a pothole.
    Height = Road.height ["m"] Real(Finite), Unset;
    /// Length of a bump or pothole, rise length of a step.
    Length = Road.length ["m"] Real(Positive), Unset;
    /// Distance travelled before the obstacle (flat road).
    Start = Road.start ["m"] Real(NonNegative), Unset;
    /// A sequence road: segments one after another, e.g. "C:200, flat:10, bump, flat:30".
    Segments = Road.segments [""] Text("segments kind[:length m] separated by commas (kind: a road class A–H, flat, bump, pothole, step)"), Unset;

    /// Control law: passive, skyhook (Eq. 27), groundhook or hybrid.
    Law = Control.law [""] Word(words::ControlLaw::WORDS), W("passive");
    /// Skyhook coefficient c_sky.
    CSky = Control.c_sky ["N·s/m"] Real(NonNegative), B(2500.0);
    /// Groundhook coefficient.
    CGround = Control.c_ground ["N·s/m"] Real(NonNegative), B(2500.0);
    /// Weight of skyhook in the hybrid law.
    HybridWeight = Control.hybrid_weight ["–"] Real(Unit), B(0.5);
    /// Smallest PWM duty the controller commands.
    DutyMin = Control.duty_min ["–"] Real(Unit), B(0.0);
    /// Largest PWM duty the controller commands.
    DutyMax = Control.duty_max ["–"] Real(Unit), B(1.0);
    /// PWM resolution: duty steps between 0 and 1.
    PwmLevels = Control.pwm_levels [""] Count { min: 1, max: 65_536 }, Whole(1000);
    /// Control period, a whole multiple of sim.dt (default: one step).
    Period = Control.period ["s"] Real(Positive), Unset;

    /// Time step.
    Dt = Sim.dt ["s"] Real(Positive), B(0.001);
    /// Duration of a run.
    TEnd = Sim.t_end ["s"] Real(Positive), B(20.0);
    /// Samples and events (impacts, lift-offs, bump-stop hits, duty switches) before this
    /// time are left out of the metrics; the energy audit still accounts the whole run.
    TWarmup = Sim.t_warmup ["s"] Real(NonNegative), B(0.0);
    /// Time-stepping method: exact discretisation or RK4.
    Method = Sim.method [""] Word(words::Method::WORDS), W("exact");
    /// Account every joule exactly (road work, storage, dissipation, impacts); costs time.
    EnergyAudit = Sim.energy_audit [""] Flag, Unset;
    /// ISO 2631-1 comfort metrics (W_k-weighted a_w, VDV, MTVV, crest factor); default true.
    Comfort = Sim.comfort [""] Flag, Unset;
}

impl Param {
    /// Number of parameters.
    pub const COUNT: usize = TABLE.len();

    /// The parameter's row.
    pub fn def(self) -> &'static ParamDef {
        &TABLE[self as usize]
    }

    /// Every parameter, in file order.
    pub fn all() -> impl Iterator<Item = Param> {
        TABLE.iter().map(|d| d.id)
    }

    /// Resolves a short (`k_h`) or dotted (`hvrs.k_h`) name. A bare name shared by the top
    /// level and a section (`kind`) means the top level.
    pub fn lookup(key: &str) -> Option<Param> {
        let (section, name) = match key.split_once('.') {
            Some((s, n)) => (Some(Section::from_name(s)?), n),
            None => (None, key),
        };
        let mut found = TABLE
            .iter()
            .filter(|d| d.name == name && section.is_none_or(|s| s == d.section));
        let first = found.next()?;
        match found.next() {
            None => Some(first.id),
            Some(_) if section.is_none() => TABLE
                .iter()
                .find(|d| d.name == name && d.section == Section::Top)
                .map(|d| d.id),
            Some(_) => None,
        }
    }

    /// The parameters of a group.
    pub fn group(g: Group) -> impl Iterator<Item = Param> {
        TABLE
            .iter()
            .filter(move |d| d.group == Some(g))
            .map(|d| d.id)
    }
}

/// Every parameter's dotted name, comma-separated, for messages that list them.
pub fn known_names() -> String {
    TABLE
        .iter()
        .map(ParamDef::dotted)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_is_its_own_index_and_every_name_resolves_to_it() {
        for (i, d) in TABLE.iter().enumerate() {
            assert_eq!(d.id as usize, i, "{}", d.name);
            assert_eq!(Param::lookup(&d.dotted()), Some(d.id), "{}", d.dotted());
            assert!(!d.doc.is_empty() && d.doc.ends_with('.'), "{}: doc", d.name);
        }
        // Bare names resolve where they are unique; `kind` means the layout.
        assert_eq!(Param::lookup("k_h"), Some(Param::KH));
        assert_eq!(Param::lookup("kind"), Some(Param::Kind));
        assert_eq!(Param::lookup("road.kind"), Some(Param::RoadKind));
        assert_eq!(Param::lookup("vehicle.k_h"), None);
        assert_eq!(Param::lookup("nonsense"), None);
        assert_eq!(Param::lookup("nosection.k_h"), None);
    }

    #[test]
    fn every_bench_value_is_of_its_kind_and_in_its_range() {
        for d in TABLE {
            let ok = match (d.kind, d.bench) {
                (_, Bench::Unset) => true,
                (Kind::Real(r), Bench::Real(v)) => r.contains(v),
                (Kind::Count { min, max }, Bench::Whole(v)) => (min..=max).contains(&v),
                (Kind::Seed, Bench::Whole(_)) => true,
                (Kind::Word(w), Bench::Word(v)) => w.contains(&v),
                (Kind::Flag, Bench::Flag(_)) => true,
                _ => false,
            };
            assert!(ok, "{}: {:?} for {:?}", d.dotted(), d.bench, d.kind);
        }
    }

    #[test]
    fn ranges_say_what_they_allow() {
        assert!(Range::Positive.contains(1e-300) && !Range::Positive.contains(0.0));
        assert!(!Range::Positive.contains(f64::INFINITY) && !Range::Positive.contains(f64::NAN));
        assert!(Range::NonNegative.contains(0.0) && !Range::NonNegative.contains(-1e-300));
        assert!(Range::Unit.contains(1.0) && !Range::Unit.contains(1.0 + 1e-15));
        assert!(Range::Duty.contains(1.0) && !Range::Duty.contains(0.0));
        assert!(
            Range::PositiveOrInf.contains(f64::INFINITY) && !Range::PositiveOrInf.contains(0.0)
        );
        assert_eq!(Kind::Count { min: 1, max: 9 }.describe(), "in 1..=9");
        let damping: Vec<_> = Param::group(Group::Damping).collect();
        assert_eq!(damping, [Param::DU, Param::RD, Param::CS]);
    }
}
