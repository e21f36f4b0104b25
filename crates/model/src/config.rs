//! The validated configuration: every value checked once, derived values (Eqs. 3, 25, 26)
//! computed once. Hot-path code reads these plain structs, never the TOML types.

use std::f64::consts::PI;

use crate::error::ModelError;
use crate::params::{self, Param};
use crate::presets;
use crate::raw::{RawConfig, Value};
pub use crate::words::{
    ControlLaw, EndStopKind, Kind, Method, NoiseIntensity, RoadKind, TyreModel,
};

/// Quarter-car vehicle parameters, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    /// Sprung mass m_s, kg.
    pub m_s: f64,
    /// Unsprung mass m_u, kg.
    pub m_u: f64,
    /// Suspension spring k_s, N/m.
    pub k_s: f64,
    /// Tyre stiffness k_u, N/m.
    pub k_u: f64,
    /// Tyre damping c_u, N·s/m.
    pub c_u: f64,
    /// Compliant bump stops on s_d, when fitted.
    pub bump_stops: Option<BumpStops>,
}

/// Compliant bump stops on the suspension deflection s_d = z_s − z_u at ±L_s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BumpStops {
    /// Stroke L_s to either stop, m.
    pub l_s: f64,
    /// Stiffness beyond L_s, N/m.
    pub k: f64,
    /// Damping beyond L_s, N·s/m.
    pub c: f64,
}

impl Vehicle {
    /// Static wheel load G_j = (m_s + m_u) g, N, used to normalise the dynamic tyre load.
    pub fn static_wheel_load(&self) -> f64 {
        (self.m_s + self.m_u) * G
    }
}

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// How the passive damping of the absorber is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DampingSetting {
    /// PWM duty d_u in (0, 1]: R_d = R_r / d_u (Eq. 25).
    Duty(f64),
    /// Effective resistance R_d, Ω.
    Resistance(f64),
    /// Damping coefficient c_s, N·s/m, given directly.
    Direct(f64),
}

/// Regenerative shock absorber: rack and pinion, gearbox, motor, rectifier and PWM load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Absorber {
    /// Equivalent inertial mass m_r, kg (Eq. 3 or given).
    pub m_r: f64,
    /// Motor damping constant `30 k_e k_t i_r² / (π r_g²)`, N·s/m·Ω, so that c_s = K/(R_d + R_m).
    pub motor_constant: f64,
    /// Winding resistance R_m, Ω.
    pub r_m: f64,
    /// Load resistor R_r, Ω.
    pub r_r: f64,
    /// Passive damping setting.
    pub damping: DampingSetting,
}

/// Eq. 3: equivalent inertial mass `m_r = (i_r² J_m + i_r² J_r + J_g) / r_g²`, kg.
pub fn equivalent_inertial_mass(i_r: f64, j_m: f64, j_r: f64, j_g: f64, r_g: f64) -> f64 {
    (i_r * i_r * j_m + i_r * i_r * j_r + j_g) / (r_g * r_g)
}

/// Eq. 26's constant `30 k_e k_t i_r² / (π r_g²)` (k_e in V/(r/min)), N·s/m·Ω.
pub fn motor_constant(k_e: f64, k_t: f64, i_r: f64, r_g: f64) -> f64 {
    30.0 * k_e * k_t * i_r * i_r / (PI * r_g * r_g)
}

impl Absorber {
    /// Eq. 26: damping at effective resistance R_d (Ω; infinite = open circuit → 0), N·s/m.
    pub fn c_s_at_resistance(&self, r_d: f64) -> f64 {
        if r_d.is_infinite() {
            0.0
        } else {
            self.motor_constant / (r_d + self.r_m)
        }
    }

    /// Eqs. 25–26: damping at PWM duty d_u ∈ [0, 1] (0 = open circuit), N·s/m.
    pub fn c_s_at_duty(&self, d_u: f64) -> f64 {
        // K d / (R_r + R_m d) is Eq. 26 with R_d = R_r/d, finite at d = 0.
        self.motor_constant * d_u / (self.r_r + self.r_m * d_u)
    }

    /// Inverse of Eqs. 25–26: the duty that gives damping c_s (may fall outside [0, 1]):
    /// d = R_r / R_d with R_d = K/c_s − R_m, i.e. d = R_r c_s / (K − R_m c_s), one division.
    #[inline]
    pub fn duty_for(&self, c_s: f64) -> f64 {
        if c_s <= 0.0 {
            return 0.0;
        }
        let den = self.motor_constant - self.r_m * c_s;
        if den <= 0.0 {
            f64::INFINITY
        } else {
            self.r_r * c_s / den
        }
    }

    /// Effective resistance R_d of the passive setting, Ω (infinite for open circuit).
    pub fn r_d(&self) -> f64 {
        match self.damping {
            DampingSetting::Duty(d) => self.r_r / d,
            DampingSetting::Resistance(r) => r,
            DampingSetting::Direct(c) => {
                if c == 0.0 {
                    f64::INFINITY
                } else {
                    self.motor_constant / c - self.r_m
                }
            }
        }
    }

    /// Passive damping coefficient c_s, N·s/m.
    pub fn c_s(&self) -> f64 {
        match self.damping {
            DampingSetting::Duty(d) => self.c_s_at_duty(d),
            DampingSetting::Resistance(r) => self.c_s_at_resistance(r),
            DampingSetting::Direct(c) => c,
        }
    }

    /// Share of damper power that reaches R_d (recoverable): R_d / (R_d + R_m).
    pub fn recoverable_share(r_d: f64, r_m: f64) -> f64 {
        if r_d.is_infinite() {
            1.0
        } else {
            r_d / (r_d + r_m)
        }
    }
}

/// End-stop of the HVRS stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EndStop {
    /// Rigid, plastic impact.
    Rigid,
    /// Rubber buffer beyond L_h: stiffness (N/m) and damping (N·s/m).
    Compliant {
        /// Buffer stiffness, N/m.
        k_stop: f64,
        /// Buffer damping, N·s/m.
        c_stop: f64,
    },
}

/// HVRS node and its link to the unsprung mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hvrs {
    /// Node mass m_h, kg.
    pub m_h: f64,
    /// Stiffness k_h, N/m.
    pub k_h: f64,
    /// Damping c_h, N·s/m.
    pub c_h: f64,
    /// Stroke limit L_h, m (infinite: free HVRS).
    pub l_h: f64,
    /// Fraction of m_r acting between sprung and unsprung mass directly, [0, 1].
    pub inertance_split: f64,
    /// End-stop model.
    pub end_stop: EndStop,
}

/// ISO 8608 road class A..H with G_d(n0) in m³ (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RoadClass(pub u8);

impl RoadClass {
    /// Parses "A".."H" (case-insensitive).
    pub fn parse(s: &str) -> Result<Self, ModelError> {
        let c = s.trim().to_ascii_uppercase();
        match c.as_bytes() {
            [b] if (b'A'..=b'H').contains(b) => Ok(RoadClass(b - b'A')),
            _ => Err(ModelError::range(
                "road.class",
                format!("'{s}'"),
                "one of A, B, C, D, E, F, G, H",
            )),
        }
    }
    /// Displacement PSD at n0 = 0.1 cycle/m, m³: 16e−6 × 4^k.
    pub fn g_d_n0(&self) -> f64 {
        16e-6 * 4f64.powi(self.0 as i32)
    }
    /// The class letter.
    pub fn letter(&self) -> char {
        (b'A' + self.0) as char
    }
}

/// Reference spatial frequency n0 of ISO 8608, cycle/m.
pub const N0: f64 = 0.1;

/// The road excitation, validated.
#[derive(Debug, Clone, PartialEq)]
pub enum RoadSpec {
    /// Filtered white noise.
    IsoFiltered {
        /// Road class.
        class: RoadClass,
        /// Speed, m/s.
        speed: f64,
        /// Noise intensity convention.
        intensity: NoiseIntensity,
        /// Cut-off spatial frequency, cycle/m.
        n00: f64,
        /// Seed.
        seed: u64,
    },
    /// Harmonic superposition of the ISO spectrum.
    IsoHarmonic {
        /// Road class.
        class: RoadClass,
        /// Speed, m/s.
        speed: f64,
        /// Number of harmonics.
        harmonics: u32,
        /// Band, cycle/m.
        n_min: f64,
        /// Band, cycle/m.
        n_max: f64,
        /// Seed.
        seed: u64,
    },
    /// z_r = A sin(2π f t).
    Sine {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        frequency: f64,
    },
    /// A measured profile.
    Csv {
        /// Path of the CSV.
        file: String,
        /// Speed, m/s.
        speed: f64,
    },
    /// No excitation.
    Flat,
    /// An obstacle (bump, pothole or step) after a flat run-up.
    Obstacle {
        /// Its shape.
        shape: Obstacle,
        /// Height (bump, step) or depth (pothole), m.
        height: f64,
        /// Length (bump, pothole) or rise length (step), m.
        length: f64,
        /// Flat distance before it, m.
        start: f64,
        /// Speed, m/s.
        speed: f64,
    },
    /// Segments one after another.
    Sequence {
        /// The segments, in order.
        segments: Vec<RoadSegment>,
        /// Speed, m/s.
        speed: f64,
        /// Noise convention of the random segments.
        intensity: NoiseIntensity,
        /// Cut-off n00 of the random segments, cycle/m.
        n00: f64,
        /// Seed of the random segments.
        seed: u64,
    },
}

/// An obstacle's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// z = h/2 (1 − cos 2πξ/ℓ) over ℓ.
    Bump,
    /// The bump upside down.
    Pothole,
    /// z = h/2 (1 − cos πξ/ℓ) over ℓ, then h.
    Step,
}

impl Obstacle {
    /// The height (m) the shape adds at ξ (m) from its start, for height h and length ℓ.
    pub fn at(self, xi: f64, h: f64, l: f64) -> f64 {
        let inside = (0.0..=l).contains(&xi);
        match self {
            Obstacle::Bump | Obstacle::Pothole if !inside => 0.0,
            Obstacle::Bump => 0.5 * h * (1.0 - (2.0 * PI * xi / l).cos()),
            Obstacle::Pothole => -0.5 * h * (1.0 - (2.0 * PI * xi / l).cos()),
            Obstacle::Step if xi < 0.0 => 0.0,
            Obstacle::Step if xi > l => h,
            Obstacle::Step => 0.5 * h * (1.0 - (PI * xi / l).cos()),
        }
    }

    /// The word of the shape.
    pub fn word(self) -> &'static str {
        match self {
            Obstacle::Bump => "bump",
            Obstacle::Pothole => "pothole",
            Obstacle::Step => "step",
        }
    }
}

/// One segment of a sequence road.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RoadSegment {
    /// Random road of an ISO class over a length, m.
    Random(RoadClass, f64),
    /// Flat (at the height reached) over a length, m.
    Flat(f64),
    /// An obstacle of road.height over a length, m.
    Obstacle(Obstacle, f64, f64),
}

impl RoadSegment {
    /// Its length, m.
    pub fn length(&self) -> f64 {
        match *self {
            RoadSegment::Random(_, l) | RoadSegment::Flat(l) | RoadSegment::Obstacle(_, _, l) => l,
        }
    }
}

/// What a transient road lays out along its length: where its first obstacle begins and which
/// it is, and where the road's last feature ends (past it the road is flat), m, at `speed` m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Course {
    /// The first obstacle: its shape and the distance to its start, m.
    pub first: Option<(Obstacle, f64)>,
    /// Distance to the end of the road's last feature, m (a trailing flat segment is the
    /// flat road that follows anyway).
    pub end: f64,
    /// Vehicle speed, m/s.
    pub speed: f64,
}

impl RoadSpec {
    /// The layout of a transient road (an obstacle or a sequence); None for the stationary
    /// roads, which run on for as long as the run does.
    pub fn course(&self) -> Option<Course> {
        match self {
            RoadSpec::Obstacle {
                shape,
                length,
                start,
                speed,
                ..
            } => Some(Course {
                first: Some((*shape, *start)),
                end: start + length,
                speed: *speed,
            }),
            RoadSpec::Sequence {
                segments, speed, ..
            } => {
                let (mut x, mut first, mut end) = (0.0, None, 0.0);
                for s in segments {
                    if let (None, RoadSegment::Obstacle(shape, ..)) = (first, s) {
                        first = Some((*shape, x));
                    }
                    x += s.length();
                    if !matches!(s, RoadSegment::Flat(_)) {
                        end = x;
                    }
                }
                Some(Course {
                    first,
                    end,
                    speed: *speed,
                })
            }
            _ => None,
        }
    }

    /// Its `road.kind` word.
    pub fn kind_word(&self) -> &'static str {
        use crate::words::RoadKind as K;
        match self {
            RoadSpec::IsoFiltered { .. } => K::IsoFiltered.word(),
            RoadSpec::IsoHarmonic { .. } => K::IsoHarmonic.word(),
            RoadSpec::Sine { .. } => K::Sine.word(),
            RoadSpec::Csv { .. } => K::Csv.word(),
            RoadSpec::Flat => K::Flat.word(),
            RoadSpec::Obstacle { shape, .. } => shape.word(),
            RoadSpec::Sequence { .. } => K::Sequence.word(),
        }
    }

    /// The time the first obstacle begins, s (transient roads); None for stationary roads.
    pub fn obstacle_time(&self) -> Option<f64> {
        let course = self.course()?;
        course.first.map(|(_, x)| x / course.speed)
    }

    /// Filter coefficients (a, b) in `ż_r = −a z_r + b w`; prescribed roads use (0, 1) with w
    /// the road velocity held over the step.
    pub fn filter(&self) -> (f64, f64) {
        match *self {
            RoadSpec::IsoFiltered {
                class, speed, n00, ..
            } => (
                2.0 * PI * n00 * speed,
                2.0 * PI * N0 * (class.g_d_n0() * speed).sqrt(),
            ),
            _ => (0.0, 1.0),
        }
    }
    /// Two-sided intensity q of w (filtered road): 1 (unit) or 1/2 (ISO).
    pub fn intensity(&self) -> f64 {
        match self {
            RoadSpec::IsoFiltered {
                intensity: NoiseIntensity::Iso,
                ..
            } => 0.5,
            _ => 1.0,
        }
    }
}

/// The controller, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSpec {
    /// Law.
    pub law: ControlLaw,
    /// Skyhook coefficient, N·s/m.
    pub c_sky: f64,
    /// Groundhook coefficient, N·s/m.
    pub c_ground: f64,
    /// Skyhook weight in the hybrid law.
    pub hybrid_weight: f64,
    /// Duty range.
    pub duty_min: f64,
    /// Duty range.
    pub duty_max: f64,
    /// PWM steps between duty 0 and 1.
    pub pwm_levels: u32,
    /// Control period in time steps.
    pub period_steps: u32,
}

/// Simulation settings, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSpec {
    /// Time step, s.
    pub dt: f64,
    /// Number of steps.
    pub steps: u64,
    /// First sample that counts in metrics.
    pub warmup_steps: u64,
    /// Method.
    pub method: Method,
    /// Exact energy accounting.
    pub energy_audit: bool,
    /// ISO 2631-1 comfort metrics in time-domain runs (the W_k filter states).
    pub comfort: bool,
}

/// A complete, validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Layout.
    pub kind: Kind,
    /// Tyre model.
    pub tyre: TyreModel,
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Absorber.
    pub absorber: Absorber,
    /// HVRS (present for both kinds; ignored by the traditional layout).
    pub hvrs: Hvrs,
    /// Road.
    pub road: RoadSpec,
    /// Control.
    pub control: ControlSpec,
    /// Simulation.
    pub sim: SimSpec,
}

/// Largest number of time steps a run may take (keeps a typo from running for days).
pub const MAX_STEPS: u64 = 2_000_000_000;

impl Config {
    /// Validates a raw configuration, applying its `preset` first if it names one.
    pub fn from_raw(raw: &RawConfig) -> Result<Config, ModelError> {
        let resolved = presets::resolve(raw)?;
        let r = Reader(&resolved);
        let kind = match r.word(Param::Kind)? {
            "traditional" => Kind::Traditional,
            _ => Kind::Hvrs,
        };
        let vehicle = Vehicle {
            m_s: r.real(Param::MS)?,
            m_u: r.real(Param::MU)?,
            k_s: r.real(Param::KS)?,
            k_u: r.real(Param::KU)?,
            c_u: r.real(Param::CU)?,
            bump_stops: match r.flag(Param::BumpStops) {
                Some(true) => Some(BumpStops {
                    l_s: r.real(Param::LS)?,
                    k: r.real(Param::KBump)?,
                    c: r.real(Param::CBump)?,
                }),
                _ => None,
            },
        };
        let tyre = TyreModel::parse(r.word(Param::Tyre)?).unwrap_or(TyreModel::Linear);
        let absorber = validate_absorber(&r)?;
        let hvrs = validate_hvrs(&r, kind)?;
        crate::stiffness::check_spread(&vehicle, kind, &hvrs)?;
        let road = validate_road(&r)?;
        let sim = validate_sim(&r)?;
        check_resolved(&road, sim.dt)?;
        check_driven(&r, &road, &sim)?;
        let control = validate_control(&r, sim.dt)?;
        Ok(Config {
            kind,
            tyre,
            vehicle,
            absorber,
            hvrs,
            road,
            control,
            sim,
        })
    }

    /// Refuses a semi-active law for `analysis`, an analysis of the linear system ("the exact
    /// stationary RMS", "the frequency response"): the law switches the damping with the state,
    /// so the passive setting's numbers would describe no switched design.
    pub fn check_linear(&self, analysis: &str) -> Result<(), ModelError> {
        if self.control.law == ControlLaw::Passive {
            return Ok(());
        }
        Err(ModelError::Conflict {
            field: "control.law".into(),
            message: format!(
                "'{}' switches the damping with the state: {analysis} needs the passive law (time-domain metrics only)",
                self.control.law.word()
            ),
        })
    }

    /// Parses and validates TOML text.
    pub fn from_toml(text: &str) -> Result<Config, ModelError> {
        Config::from_raw(&RawConfig::from_toml(text)?)
    }

    /// One line: layout, damping, inertance, stroke, method, step and road, as the CLI prints it.
    pub fn describe(&self) -> String {
        let cfg = self;
        let road = match &cfg.road {
            RoadSpec::IsoFiltered {
                class,
                speed,
                seed,
                intensity,
                ..
            } => format!(
                "ISO class {} filtered noise ({} intensity) at {:.0} km/h, seed {seed}",
                class.letter(),
                intensity,
                speed * 3.6
            ),
            RoadSpec::IsoHarmonic {
                class,
                speed,
                harmonics,
                seed,
                ..
            } => {
                format!(
                    "ISO class {} harmonic ({harmonics} harmonics) at {:.0} km/h, seed {seed}",
                    class.letter(),
                    speed * 3.6
                )
            }
            RoadSpec::Sine {
                amplitude,
                frequency,
            } => format!("sine {:.1} mm at {frequency} Hz", amplitude * 1e3),
            RoadSpec::Csv { file, speed } => format!("profile {file} at {:.0} km/h", speed * 3.6),
            RoadSpec::Flat => "flat".into(),
            RoadSpec::Obstacle {
                shape,
                height,
                length,
                start,
                speed,
            } => format!(
                "{} {:.0} mm over {} m after {} m at {:.0} km/h",
                shape.word(),
                height * 1e3,
                crate::fmt::num(*length),
                crate::fmt::num(*start),
                speed * 3.6
            ),
            RoadSpec::Sequence {
                segments, speed, ..
            } => format!(
                "sequence of {} segments ({} m) at {:.0} km/h",
                segments.len(),
                crate::fmt::num(segments.iter().map(|s| s.length()).sum::<f64>()),
                speed * 3.6
            ),
        };
        let method = match cfg.sim.method {
            Method::Exact => "exact",
            Method::Rk4 => "RK4",
        };
        format!(
            "{}, {method} method, dt = {} s, {} steps; road: {road}",
            cfg.describe_vehicle(),
            crate::fmt::num(cfg.sim.dt),
            cfg.sim.steps
        )
    }

    /// The vehicle alone in one line: layout, damping, inertance and stroke (what a response
    /// relative to road velocity depends on, without the run's method, step or road).
    pub fn describe_vehicle(&self) -> String {
        let layout = match self.kind {
            Kind::Hvrs => "HVRS",
            Kind::Traditional => "traditional",
        };
        // The traditional layout has no HVRS: no stroke limit to state.
        let stroke = match self.kind {
            Kind::Hvrs => format!(", L_h = {} m", crate::fmt::num(self.hvrs.l_h)),
            Kind::Traditional => String::new(),
        };
        format!(
            "{layout} layout, c_s = {:.1} N·s/m, m_r = {:.2} kg{stroke}",
            self.absorber.c_s(),
            self.absorber.m_r,
        )
    }

    /// The sprung-mass natural frequency without inerter, `√(k_s/m_s)/2π`, Hz (f_s0).
    pub fn f_s0(&self) -> f64 {
        (self.vehicle.k_s / self.vehicle.m_s).sqrt() / (2.0 * PI)
    }
}

/// Reads the values of a resolved raw configuration, each checked against its row of the
/// parameter table: the message names the dotted field, the value and the range.
struct Reader<'a>(&'a RawConfig);

impl Reader<'_> {
    /// A real value if given, checked against its range.
    fn opt(&self, p: Param) -> Result<Option<f64>, ModelError> {
        let d = p.def();
        let Some(v) = self.0.real(p) else {
            return Ok(None);
        };
        match d.kind {
            params::Kind::Real(range) if !range.contains(v) => {
                Err(ModelError::real(&d.dotted(), v, &range.to_string()))
            }
            _ => Ok(Some(v)),
        }
    }

    /// A real value the configuration must give.
    fn real(&self, p: Param) -> Result<f64, ModelError> {
        self.opt(p)?.ok_or_else(|| ModelError::Missing {
            field: p.def().dotted(),
            hint: "give it in the file, with --set, or start from a preset".to_string(),
        })
    }

    /// A real value, or `fallback` when not given.
    fn real_or(&self, p: Param, fallback: f64) -> Result<f64, ModelError> {
        Ok(self.opt(p)?.unwrap_or(fallback))
    }

    /// A word: the one given, else the paper-bench word.
    fn word(&self, p: Param) -> Result<&str, ModelError> {
        match (self.0.get(p), p.def().bench) {
            (Some(Value::Text(w)), _) => Ok(w),
            (_, params::Bench::Word(w)) => Ok(w),
            _ => Err(ModelError::Missing {
                field: p.def().dotted(),
                hint: p.def().kind.describe(),
            }),
        }
    }

    /// A whole number if given, checked against its range.
    fn whole(&self, p: Param) -> Result<Option<u64>, ModelError> {
        let d = p.def();
        match (self.0.get(p), d.kind) {
            (Some(Value::Whole(v)), params::Kind::Count { min, max })
                if !(min..=max).contains(v) =>
            {
                Err(ModelError::range(&d.dotted(), v, &d.kind.describe()))
            }
            (Some(Value::Whole(v)), _) => Ok(Some(*v)),
            _ => Ok(None),
        }
    }

    /// A flag if given.
    fn flag(&self, p: Param) -> Option<bool> {
        match self.0.get(p) {
            Some(Value::Flag(b)) => Some(*b),
            _ => None,
        }
    }

    /// A text (a path) if given.
    fn text(&self, p: Param) -> Option<&str> {
        match self.0.get(p) {
            Some(Value::Text(t)) => Some(t),
            _ => None,
        }
    }
}

fn validate_absorber(r: &Reader<'_>) -> Result<Absorber, ModelError> {
    let i_r = r.real(Param::IR)?;
    let r_g = r.real(Param::RG)?;
    let k_e = r.real(Param::KE)?;
    let k_t = r.real(Param::KT)?;
    let r_m = r.real(Param::RM)?;
    let r_r = r.real(Param::RR)?;
    let m_r = match r.opt(Param::MR)? {
        Some(m) => m,
        None => equivalent_inertial_mass(
            i_r,
            r.real(Param::JM)?,
            r.real(Param::JR)?,
            r.real(Param::JG)?,
            r_g,
        ),
    };
    let motor_constant = motor_constant(k_e, k_t, i_r, r_g);
    let group = params::Group::Damping;
    if Param::group(group)
        .filter(|p| r.0.get(*p).is_some())
        .count()
        > 1
    {
        return Err(ModelError::Conflict {
            field: "absorber".into(),
            message: "give only one of d_u, r_d and c_s".into(),
        });
    }
    let damping = if let Some(d) = r.opt(Param::DU)? {
        DampingSetting::Duty(d)
    } else if let Some(rd) = r.opt(Param::RD)? {
        if rd < r_r {
            return Err(ModelError::real(
                "absorber.r_d",
                rd,
                &format!(
                    "≥ r_r = {} Ω (R_d = R_r/d_u, d_u ≤ 1)",
                    crate::fmt::num(r_r)
                ),
            ));
        }
        DampingSetting::Resistance(rd)
    } else if let Some(c) = r.opt(Param::CS)? {
        let c_short = motor_constant / r_m;
        if c >= c_short {
            return Err(ModelError::real(
                "absorber.c_s",
                c,
                &format!("below the short-circuit damping K/R_m = {c_short:.1} N·s/m"),
            ));
        }
        DampingSetting::Direct(c)
    } else {
        return Err(ModelError::Missing {
            field: "absorber.d_u".into(),
            hint: "give one of absorber.d_u, absorber.r_d or absorber.c_s".into(),
        });
    };
    Ok(Absorber {
        m_r,
        motor_constant,
        r_m,
        r_r,
        damping,
    })
}

fn validate_hvrs(r: &Reader<'_>, kind: Kind) -> Result<Hvrs, ModelError> {
    if kind == Kind::Traditional && r.0.get(Param::MH).is_none() {
        // The traditional layout does not use the node; keep harmless values.
        return Ok(Hvrs {
            m_h: 1.0,
            k_h: 0.0,
            c_h: 0.0,
            l_h: f64::INFINITY,
            inertance_split: 0.0,
            end_stop: EndStop::Rigid,
        });
    }
    let end_stop = match r.word(Param::EndStop)? {
        "compliant" => EndStop::Compliant {
            k_stop: r.real(Param::KStop)?,
            c_stop: r.real_or(Param::CStop, 0.0)?,
        },
        _ => EndStop::Rigid,
    };
    Ok(Hvrs {
        m_h: r.real(Param::MH)?,
        k_h: r.real(Param::KH)?,
        c_h: r.real(Param::CH)?,
        l_h: r.real_or(Param::LH, f64::INFINITY)?,
        inertance_split: r.real_or(Param::InertanceSplit, 0.0)?,
        end_stop,
    })
}

fn validate_road(r: &Reader<'_>) -> Result<RoadSpec, ModelError> {
    let kind = RoadKind::parse(r.word(Param::RoadKind)?).unwrap_or(RoadKind::IsoFiltered);
    let speed = || -> Result<f64, ModelError> { Ok(r.real(Param::SpeedKmh)? / 3.6) };
    let class = || RoadClass::parse(r.word(Param::Class)?);
    let seed = r.whole(Param::Seed)?.unwrap_or(1);
    Ok(match kind {
        RoadKind::IsoFiltered => RoadSpec::IsoFiltered {
            class: class()?,
            speed: speed()?,
            intensity: NoiseIntensity::parse(r.word(Param::Intensity)?)
                .unwrap_or(NoiseIntensity::Unit),
            n00: r.real_or(Param::N00, 0.011)?,
            seed,
        },
        RoadKind::IsoHarmonic => {
            let n_min = r.real_or(Param::NMin, 0.011)?;
            let n_max = r.real_or(Param::NMax, 2.83)?;
            if n_max <= n_min {
                return Err(ModelError::real(
                    "road.n_max",
                    n_max,
                    &format!("> road.n_min = {}", crate::fmt::num(n_min)),
                ));
            }
            RoadSpec::IsoHarmonic {
                class: class()?,
                speed: speed()?,
                harmonics: r.whole(Param::Harmonics)?.unwrap_or(400) as u32,
                n_min,
                n_max,
                seed,
            }
        }
        RoadKind::Sine => RoadSpec::Sine {
            amplitude: r.real(Param::Amplitude)?,
            frequency: r.real(Param::Frequency)?,
        },
        RoadKind::Csv => RoadSpec::Csv {
            file: r
                .text(Param::File)
                .ok_or_else(|| ModelError::Missing {
                    field: "road.file".into(),
                    hint: "a CSV of distance (m), height (m)".into(),
                })?
                .to_string(),
            speed: speed()?,
        },
        RoadKind::Flat => RoadSpec::Flat,
        RoadKind::Bump | RoadKind::Pothole | RoadKind::Step => RoadSpec::Obstacle {
            shape: match kind {
                RoadKind::Bump => Obstacle::Bump,
                RoadKind::Pothole => Obstacle::Pothole,
                _ => Obstacle::Step,
            },
            height: obstacle_height(r)?,
            length: r.real(Param::Length)?,
            start: r.real_or(Param::Start, 10.0)?,
            speed: speed()?,
        },
        RoadKind::Sequence => RoadSpec::Sequence {
            segments: parse_segments(r)?,
            speed: speed()?,
            intensity: NoiseIntensity::parse(r.word(Param::Intensity)?)
                .unwrap_or(NoiseIntensity::Unit),
            n00: r.real_or(Param::N00, 0.011)?,
            seed,
        },
    })
}

/// Refuses a road the time step cannot sample: a sine or harmonic content at or above the
/// Nyquist frequency 1/(2 dt) (its samples are those of a lower frequency: aliased), or a bump
/// or pothole passed in less than two steps (it can fall between samples and be missed).
fn check_resolved(road: &RoadSpec, dt: f64) -> Result<(), ModelError> {
    let nyquist = 0.5 / dt;
    let (num, short) = (crate::fmt::num, |v: f64| crate::fmt::significant(v, 4));
    // Formatted only for a message: every configuration of a sweep passes here.
    let lower = || {
        format!(
            "the highest frequency steps of sim.dt = {} s resolve; lower sim.dt",
            num(dt)
        )
    };
    match road {
        RoadSpec::Sine { frequency, .. } if *frequency >= nyquist => Err(ModelError::real(
            "road.frequency",
            *frequency,
            &format!("below 1/(2 sim.dt) = {} Hz, {}", short(nyquist), lower()),
        )),
        RoadSpec::IsoHarmonic { n_max, speed, .. } if n_max * speed >= nyquist => {
            Err(ModelError::real(
                "road.n_max",
                *n_max,
                &format!(
                    "below 1/(2 sim.dt × speed) = {} cycle/m at {} km/h ({} Hz, {} or the speed)",
                    short(nyquist / speed),
                    short(speed * 3.6),
                    short(nyquist),
                    lower()
                ),
            ))
        }
        RoadSpec::IsoFiltered { n00, speed, .. } => noise_resolved(*n00, *speed, dt),
        RoadSpec::Obstacle {
            shape,
            length,
            speed,
            ..
        } => obstacle_resolved(*shape, *length, *speed, dt, "road.length"),
        RoadSpec::Sequence {
            segments,
            speed,
            n00,
            ..
        } => segments.iter().try_for_each(|seg| match *seg {
            RoadSegment::Obstacle(shape, _, length) => {
                obstacle_resolved(shape, length, *speed, dt, "road.segments")
            }
            RoadSegment::Random(..) => noise_resolved(*n00, *speed, dt),
            RoadSegment::Flat(_) => Ok(()),
        }),
        _ => Ok(()),
    }
}

/// Refuses a run that does not drive the transient road it is given: one that ends before the
/// road's last feature is passed (a bump the car never reaches gave no response at all, every
/// metric zero and `ok`, and so a sweep's best comfort), or whose warm-up ends after the first
/// obstacle begins (its response would fall in the samples the metrics leave out, and the
/// settling time be measured from a later sample).
fn check_driven(r: &Reader<'_>, road: &RoadSpec, sim: &SimSpec) -> Result<(), ModelError> {
    let Some(course) = road.course() else {
        return Ok(());
    };
    let (dt, v) = (sim.dt, course.speed);
    let short = |x: f64| crate::fmt::significant(x, 4);
    let kmh = short(v * 3.6);
    let what = match (road, course.first) {
        (RoadSpec::Obstacle { .. }, Some((shape, _))) => format!("the {}", shape.word()),
        _ => "the whole sequence (road.segments) to its last segment that is not flat".into(),
    };
    // Steps the run needs (a tolerance of 1e−9 of a step for the division's rounding).
    let needed = (course.end / v / dt - 1e-9).ceil().max(1.0);
    if (sim.steps as f64) < needed {
        return Err(ModelError::real(
            "sim.t_end",
            r.0.real(Param::TEnd).unwrap_or(sim.steps as f64 * dt),
            &format!(
                "≥ {} s, to drive {what}: it ends {} m along the road, {} s at {kmh} km/h, and its peaks and settling time would describe a road the run never met",
                crate::fmt::bound(needed * dt, 6, true),
                short(course.end),
                short(course.end / v)
            ),
        ));
    }
    if let Some((shape, start)) = course.first {
        let latest = (start / v / dt + 1e-9).floor();
        if sim.warmup_steps as f64 > latest {
            return Err(ModelError::real(
                "sim.t_warmup",
                r.real_or(Param::TWarmup, 0.0)?,
                &format!(
                    "≤ {} s, when the first {} begins ({} m along the road at {kmh} km/h): its response would fall in the warm-up, which the metrics leave out",
                    crate::fmt::bound(latest * dt, 6, false),
                    shape.word(),
                    short(start)
                ),
            ));
        }
    }
    Ok(())
}

/// The filtered-noise road's corner n00·v (Hz, `n00` cycle/m at `speed` m/s) is below the
/// Nyquist frequency of `dt` (s): the noise is held over each step (SPEC §4), which stands for
/// white noise only below it; a corner above it puts the road's content where the steps
/// cannot follow it, and the tyre-load and body-acceleration figures then depend on dt.
fn noise_resolved(n00: f64, speed: f64, dt: f64) -> Result<(), ModelError> {
    let nyquist = 0.5 / dt;
    if n00 * speed < nyquist {
        return Ok(());
    }
    let short = |v: f64| crate::fmt::significant(v, 4);
    // The km/h as given: m/s × 3.6 to 12 digits undoes the conversion's last-bit change.
    let kmh = format!("{:.11e}", speed * 3.6)
        .parse()
        .unwrap_or(speed * 3.6);
    Err(ModelError::real(
        "road.speed_kmh",
        kmh,
        &format!(
            "below {} km/h: the filtered road's corner road.n00 × speed = {} Hz must be below 1/(2 sim.dt) = {} Hz, the highest frequency steps of sim.dt = {} s resolve; lower the speed, road.n00 or sim.dt",
            short(crate::fmt::round_bound(nyquist / n00 * 3.6, 4, false)),
            short(n00 * speed),
            short(nyquist),
            crate::fmt::num(dt)
        ),
    ))
}

/// A bump or pothole of `length` (m) at `speed` (m/s) spans at least two steps of `dt` (s). A
/// step keeps its new height, so a rise shorter than a step is a sharp step, not a lost one.
fn obstacle_resolved(
    shape: Obstacle,
    length: f64,
    speed: f64,
    dt: f64,
    field: &str,
) -> Result<(), ModelError> {
    let shortest = 2.0 * dt * speed;
    if shape == Obstacle::Step || length >= shortest {
        return Ok(());
    }
    let short = |v: f64| crate::fmt::significant(v, 4);
    Err(ModelError::real(
        field,
        length,
        &format!(
            "≥ 2 sim.dt × speed = {} m: a shorter {} can fall between the samples of dt = {} s at {} km/h; lower sim.dt",
            short(shortest),
            match shape {
                Obstacle::Pothole => "pothole",
                _ => "bump",
            },
            crate::fmt::num(dt),
            short(speed * 3.6)
        ),
    ))
}

/// road.height of an obstacle, not zero: an obstacle of zero height is a flat road, and its
/// peaks and settling time (all zero) would be a sweep's best row for an obstacle never met.
fn obstacle_height(r: &Reader<'_>) -> Result<f64, ModelError> {
    let h = r.real(Param::Height)?;
    if h == 0.0 {
        return Err(ModelError::real(
            "road.height",
            h,
            "≠ 0 m: an obstacle of zero height is a flat road, and its peaks and settling time would describe no obstacle (road.kind = \"flat\" runs a flat road)",
        ));
    }
    Ok(h)
}

/// Most segments a sequence road may have.
pub const MAX_SEGMENTS: usize = 1000;

/// The segments of `road.segments`: `kind[:length]` separated by commas, kind a class A–H,
/// flat, bump, pothole or step; obstacles take road.height and (unless given) road.length.
fn parse_segments(r: &Reader<'_>) -> Result<Vec<RoadSegment>, ModelError> {
    let text = r.text(Param::Segments).ok_or_else(|| ModelError::Missing {
        field: "road.segments".into(),
        hint: "segments like \"C:200, flat:10, bump, flat:30\"".into(),
    })?;
    let bad = |part: &str, why: String| ModelError::Conflict {
        field: "road.segments".into(),
        message: format!("'{part}': {why}"),
    };
    let parts: Vec<&str> = text
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    if parts.is_empty() || parts.len() > MAX_SEGMENTS {
        return Err(ModelError::Conflict {
            field: "road.segments".into(),
            message: format!("{} segments given: name 1 to {MAX_SEGMENTS}", parts.len()),
        });
    }
    let mut out = Vec::with_capacity(parts.len());
    for part in parts {
        let (kind, len) = match part.split_once(':') {
            Some((k, l)) => (k.trim(), Some(l.trim())),
            None => (part, None),
        };
        let length = match len {
            Some(l) => {
                let v: f64 =
                    l.trim_end_matches('m').trim().parse().map_err(|_| {
                        bad(part, format!("length '{l}' is not a number of metres"))
                    })?;
                if !(v > 0.0 && v.is_finite()) {
                    return Err(bad(part, format!("length {v} m must be finite and > 0")));
                }
                Some(v)
            }
            None => None,
        };
        let obstacle = match kind.to_ascii_lowercase().as_str() {
            "bump" => Some(Obstacle::Bump),
            "pothole" => Some(Obstacle::Pothole),
            "step" => Some(Obstacle::Step),
            _ => None,
        };
        let seg = if let Some(o) = obstacle {
            let l = match length {
                Some(l) => l,
                None => r.real(Param::Length)?,
            };
            RoadSegment::Obstacle(o, obstacle_height(r)?, l)
        } else {
            let l = length.ok_or_else(|| bad(part, "needs a length: kind:metres".into()))?;
            if kind.eq_ignore_ascii_case("flat") {
                RoadSegment::Flat(l)
            } else {
                let class = RoadClass::parse(kind).map_err(|_| {
                    bad(
                        part,
                        "kind is none of A–H, flat, bump, pothole, step".into(),
                    )
                })?;
                RoadSegment::Random(class, l)
            }
        };
        out.push(seg);
    }
    Ok(out)
}

fn validate_sim(r: &Reader<'_>) -> Result<SimSpec, ModelError> {
    let dt = r.real(Param::Dt)?;
    // t_end is checked against dt rather than its own row's range.
    let t_end = r.0.real(Param::TEnd).ok_or_else(|| ModelError::Missing {
        field: "sim.t_end".into(),
        hint: "give it in the file, with --set, or start from a preset".into(),
    })?;
    if t_end.is_nan() || t_end < dt || !t_end.is_finite() {
        return Err(ModelError::real(
            "sim.t_end",
            t_end,
            &format!("finite and ≥ sim.dt = {} s", crate::fmt::num(dt)),
        ));
    }
    let steps_f = (t_end / dt).round();
    if steps_f > MAX_STEPS as f64 {
        return Err(ModelError::real(
            "sim.t_end",
            t_end,
            &format!(
                "at most {MAX_STEPS} steps of dt = {} s",
                crate::fmt::num(dt)
            ),
        ));
    }
    let t_warmup = r.real_or(Param::TWarmup, 0.0)?;
    if t_warmup >= t_end {
        return Err(ModelError::real(
            "sim.t_warmup",
            t_warmup,
            &format!("< sim.t_end = {} s", crate::fmt::num(t_end)),
        ));
    }
    // The warm-up is whole steps: one that rounds to every step would leave no sample, and
    // every metric would be a statistic of nothing.
    let warmup_steps = (t_warmup / dt).round();
    if warmup_steps >= steps_f {
        let last = crate::fmt::bound((steps_f - 0.5) * dt, 6, false);
        return Err(ModelError::real(
            "sim.t_warmup",
            t_warmup,
            &format!(
                "< {} s, to leave a sample after the warm-up (it rounds to {} steps of dt = {} s, and sim.t_end = {} s is {} steps)",
                last,
                warmup_steps,
                crate::fmt::num(dt),
                crate::fmt::num(t_end),
                steps_f
            ),
        ));
    }
    Ok(SimSpec {
        dt,
        steps: steps_f as u64,
        warmup_steps: warmup_steps as u64,
        method: Method::parse(r.word(Param::Method)?).unwrap_or(Method::Exact),
        energy_audit: r.flag(Param::EnergyAudit).unwrap_or(false),
        comfort: r.flag(Param::Comfort).unwrap_or(true),
    })
}

fn validate_control(r: &Reader<'_>, dt: f64) -> Result<ControlSpec, ModelError> {
    let law = ControlLaw::parse(r.word(Param::Law)?).unwrap_or(ControlLaw::Passive);
    let needs_sky = matches!(law, ControlLaw::Skyhook | ControlLaw::Hybrid);
    let needs_ground = matches!(law, ControlLaw::Groundhook | ControlLaw::Hybrid);
    let c_sky = if needs_sky {
        r.real(Param::CSky)?
    } else {
        r.0.real(Param::CSky).unwrap_or(0.0)
    };
    let c_ground = if needs_ground {
        r.real(Param::CGround)?
    } else {
        r.0.real(Param::CGround).unwrap_or(0.0)
    };
    let hybrid_weight = r.real_or(Param::HybridWeight, 0.5)?;
    let duty_min = r.real_or(Param::DutyMin, 0.0)?;
    let duty_max = r.real_or(Param::DutyMax, 1.0)?;
    if duty_max <= duty_min {
        return Err(ModelError::real(
            "control.duty_max",
            duty_max,
            &format!("> control.duty_min = {}", crate::fmt::num(duty_min)),
        ));
    }
    let pwm_levels = r.whole(Param::PwmLevels)?.unwrap_or(1000) as u32;
    let period = r.real_or(Param::Period, dt)?;
    let ratio = period / dt;
    if ratio < 0.999_999 || (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) {
        return Err(ModelError::real(
            "control.period",
            period,
            &format!("a whole multiple of sim.dt = {} s", crate::fmt::num(dt)),
        ));
    }
    Ok(ControlSpec {
        law,
        c_sky,
        c_ground,
        hybrid_weight,
        duty_min,
        duty_max,
        pwm_levels,
        period_steps: ratio.round() as u32,
    })
}
