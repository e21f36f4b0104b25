//! The validated configuration: every value checked once, derived values (Eqs. 3, 25, 26)
//! computed once. Hot-path code reads these plain structs, never the TOML types.

use std::f64::consts::PI;

use crate::error::ModelError;
use crate::presets;
use crate::raw::RawConfig;
pub use crate::raw::{ControlLaw, EndStopKind, Kind, Method, NoiseIntensity, RoadKind};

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
}

impl RoadSpec {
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
}

/// A complete, validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Layout.
    pub kind: Kind,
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

fn req(v: Option<f64>, field: &str) -> Result<f64, ModelError> {
    let x = v.ok_or_else(|| ModelError::Missing {
        field: field.to_string(),
        hint: "give it in the file, with --set, or start from a preset".to_string(),
    })?;
    if x.is_nan() {
        return Err(ModelError::range(field, "NaN", "a finite number"));
    }
    Ok(x)
}

fn positive(v: Option<f64>, field: &str) -> Result<f64, ModelError> {
    let x = req(v, field)?;
    if !(x > 0.0 && x.is_finite()) {
        return Err(ModelError::range(field, x, "finite and > 0"));
    }
    Ok(x)
}

fn non_negative(v: Option<f64>, field: &str) -> Result<f64, ModelError> {
    let x = req(v, field)?;
    if !(x >= 0.0 && x.is_finite()) {
        return Err(ModelError::range(field, x, "finite and ≥ 0"));
    }
    Ok(x)
}

fn unit_interval(v: f64, field: &str) -> Result<f64, ModelError> {
    if !(0.0..=1.0).contains(&v) {
        return Err(ModelError::range(field, v, "in [0, 1]"));
    }
    Ok(v)
}

/// Largest number of time steps a run may take (keeps a typo from running for days).
pub const MAX_STEPS: u64 = 2_000_000_000;

impl Config {
    /// Validates a raw configuration, applying its `preset` first if it names one.
    pub fn from_raw(raw: &RawConfig) -> Result<Config, ModelError> {
        let merged;
        let raw = match &raw.preset {
            Some(name) => {
                merged = raw.clone().over(&presets::preset(name)?);
                &merged
            }
            None => raw,
        };
        let kind = raw.kind.ok_or_else(|| ModelError::Missing {
            field: "kind".into(),
            hint: "traditional or hvrs".into(),
        })?;
        let v = &raw.vehicle;
        let vehicle = Vehicle {
            m_s: positive(v.m_s, "vehicle.m_s")?,
            m_u: positive(v.m_u, "vehicle.m_u")?,
            k_s: positive(v.k_s, "vehicle.k_s")?,
            k_u: positive(v.k_u, "vehicle.k_u")?,
            c_u: non_negative(v.c_u, "vehicle.c_u")?,
        };
        let absorber = validate_absorber(raw)?;
        let hvrs = validate_hvrs(raw, kind)?;
        let road = validate_road(raw)?;
        let sim = validate_sim(raw)?;
        let control = validate_control(raw, sim.dt)?;
        Ok(Config {
            kind,
            vehicle,
            absorber,
            hvrs,
            road,
            control,
            sim,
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
                format!("{intensity:?}").to_lowercase(),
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
        };
        format!(
            "{:?} layout, c_s = {:.1} N·s/m, m_r = {:.2} kg, L_h = {} m, {:?} method, dt = {} s, {} steps; road: {road}",
            cfg.kind,
            cfg.absorber.c_s(),
            cfg.absorber.m_r,
            cfg.hvrs.l_h,
            cfg.sim.method,
            cfg.sim.dt,
            cfg.sim.steps
        )
        .replace("Hvrs", "HVRS")
        .replace("Traditional", "traditional")
        .replace("Exact", "exact")
        .replace("Rk4", "RK4")
    }

    /// The sprung-mass natural frequency without inerter, `√(k_s/m_s)/2π`, Hz (f_s0).
    pub fn f_s0(&self) -> f64 {
        (self.vehicle.k_s / self.vehicle.m_s).sqrt() / (2.0 * PI)
    }
}

fn validate_absorber(raw: &RawConfig) -> Result<Absorber, ModelError> {
    let a = &raw.absorber;
    let i_r = positive(a.i_r, "absorber.i_r")?;
    let r_g = positive(a.r_g, "absorber.r_g")?;
    let k_e = positive(a.k_e, "absorber.k_e")?;
    let k_t = positive(a.k_t, "absorber.k_t")?;
    let r_m = positive(a.r_m, "absorber.r_m")?;
    let r_r = positive(a.r_r, "absorber.r_r")?;
    let m_r = match a.m_r {
        Some(m) => non_negative(Some(m), "absorber.m_r")?,
        None => {
            let j_m = non_negative(a.j_m, "absorber.j_m")?;
            let j_r = non_negative(a.j_r, "absorber.j_r")?;
            let j_g = non_negative(a.j_g, "absorber.j_g")?;
            equivalent_inertial_mass(i_r, j_m, j_r, j_g, r_g)
        }
    };
    let motor_constant = motor_constant(k_e, k_t, i_r, r_g);
    let given = [a.d_u.is_some(), a.r_d.is_some(), a.c_s.is_some()]
        .iter()
        .filter(|b| **b)
        .count();
    if given > 1 {
        return Err(ModelError::Conflict {
            field: "absorber".into(),
            message: "give only one of d_u, r_d and c_s".into(),
        });
    }
    let damping = if let Some(d) = a.d_u {
        let d = req(Some(d), "absorber.d_u")?;
        if !(d > 0.0 && d <= 1.0) {
            return Err(ModelError::range(
                "absorber.d_u",
                d,
                "in (0, 1] (d_u = 0 is open circuit: use c_s = 0)",
            ));
        }
        DampingSetting::Duty(d)
    } else if let Some(r) = a.r_d {
        let r = req(Some(r), "absorber.r_d")?;
        if r.is_nan() || r < r_r {
            return Err(ModelError::range(
                "absorber.r_d",
                r,
                &format!("≥ r_r = {r_r} Ω (R_d = R_r/d_u, d_u ≤ 1)"),
            ));
        }
        DampingSetting::Resistance(r)
    } else if let Some(c) = a.c_s {
        let c = non_negative(Some(c), "absorber.c_s")?;
        let c_short = motor_constant / r_m;
        if c >= c_short {
            return Err(ModelError::range(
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

fn validate_hvrs(raw: &RawConfig, kind: Kind) -> Result<Hvrs, ModelError> {
    let h = &raw.hvrs;
    if kind == Kind::Traditional && h.m_h.is_none() {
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
    let m_h = positive(h.m_h, "hvrs.m_h")?;
    let k_h = positive(h.k_h, "hvrs.k_h")?;
    let c_h = non_negative(h.c_h, "hvrs.c_h")?;
    let l_h = match h.l_h {
        None => f64::INFINITY,
        Some(l) => {
            if l.is_nan() || l <= 0.0 {
                return Err(ModelError::range(
                    "hvrs.l_h",
                    l,
                    "> 0 (inf for no stroke limit)",
                ));
            }
            l
        }
    };
    let inertance_split = unit_interval(h.inertance_split.unwrap_or(0.0), "hvrs.inertance_split")?;
    let end_stop = match h.end_stop.unwrap_or(EndStopKind::Rigid) {
        EndStopKind::Rigid => EndStop::Rigid,
        EndStopKind::Compliant => EndStop::Compliant {
            k_stop: positive(h.k_stop, "hvrs.k_stop")?,
            c_stop: non_negative(h.c_stop.or(Some(0.0)), "hvrs.c_stop")?,
        },
    };
    Ok(Hvrs {
        m_h,
        k_h,
        c_h,
        l_h,
        inertance_split,
        end_stop,
    })
}

fn validate_road(raw: &RawConfig) -> Result<RoadSpec, ModelError> {
    let r = &raw.road;
    let kind = r.kind.unwrap_or(RoadKind::IsoFiltered);
    let speed =
        || -> Result<f64, ModelError> { Ok(positive(r.speed_kmh, "road.speed_kmh")? / 3.6) };
    let class = || RoadClass::parse(r.class.as_deref().unwrap_or("C"));
    let seed = r.seed.unwrap_or(1);
    Ok(match kind {
        RoadKind::IsoFiltered => RoadSpec::IsoFiltered {
            class: class()?,
            speed: speed()?,
            intensity: r.intensity.unwrap_or(NoiseIntensity::Unit),
            n00: positive(r.n00.or(Some(0.011)), "road.n00")?,
            seed,
        },
        RoadKind::IsoHarmonic => {
            let n_min = positive(r.n_min.or(Some(0.011)), "road.n_min")?;
            let n_max = positive(r.n_max.or(Some(2.83)), "road.n_max")?;
            if n_max <= n_min {
                return Err(ModelError::range(
                    "road.n_max",
                    n_max,
                    &format!("> road.n_min = {n_min}"),
                ));
            }
            let harmonics = r.harmonics.unwrap_or(400);
            if !(1..=100_000).contains(&harmonics) {
                return Err(ModelError::range(
                    "road.harmonics",
                    harmonics,
                    "in 1..=100000",
                ));
            }
            RoadSpec::IsoHarmonic {
                class: class()?,
                speed: speed()?,
                harmonics,
                n_min,
                n_max,
                seed,
            }
        }
        RoadKind::Sine => RoadSpec::Sine {
            amplitude: non_negative(r.amplitude, "road.amplitude")?,
            frequency: positive(r.frequency, "road.frequency")?,
        },
        RoadKind::Csv => RoadSpec::Csv {
            file: r.file.clone().ok_or_else(|| ModelError::Missing {
                field: "road.file".into(),
                hint: "a CSV of distance (m), height (m)".into(),
            })?,
            speed: speed()?,
        },
        RoadKind::Flat => RoadSpec::Flat,
    })
}

fn validate_sim(raw: &RawConfig) -> Result<SimSpec, ModelError> {
    let s = &raw.sim;
    let dt = positive(s.dt, "sim.dt")?;
    let t_end = req(s.t_end, "sim.t_end")?;
    if t_end.is_nan() || t_end < dt || !t_end.is_finite() {
        return Err(ModelError::range(
            "sim.t_end",
            t_end,
            &format!("finite and ≥ sim.dt = {dt} s"),
        ));
    }
    let steps_f = (t_end / dt).round();
    if steps_f > MAX_STEPS as f64 {
        return Err(ModelError::range(
            "sim.t_end",
            t_end,
            &format!("at most {MAX_STEPS} steps of dt = {dt} s"),
        ));
    }
    let t_warmup = non_negative(s.t_warmup.or(Some(0.0)), "sim.t_warmup")?;
    if t_warmup >= t_end {
        return Err(ModelError::range(
            "sim.t_warmup",
            t_warmup,
            &format!("< sim.t_end = {t_end} s"),
        ));
    }
    Ok(SimSpec {
        dt,
        steps: steps_f as u64,
        warmup_steps: (t_warmup / dt).round() as u64,
        method: s.method.unwrap_or(Method::Exact),
        energy_audit: s.energy_audit.unwrap_or(false),
    })
}

fn validate_control(raw: &RawConfig, dt: f64) -> Result<ControlSpec, ModelError> {
    let c = &raw.control;
    let law = c.law.unwrap_or(ControlLaw::Passive);
    let needs_sky = matches!(law, ControlLaw::Skyhook | ControlLaw::Hybrid);
    let needs_ground = matches!(law, ControlLaw::Groundhook | ControlLaw::Hybrid);
    let c_sky = if needs_sky {
        non_negative(c.c_sky, "control.c_sky")?
    } else {
        c.c_sky.unwrap_or(0.0)
    };
    let c_ground = if needs_ground {
        non_negative(c.c_ground, "control.c_ground")?
    } else {
        c.c_ground.unwrap_or(0.0)
    };
    let hybrid_weight = unit_interval(c.hybrid_weight.unwrap_or(0.5), "control.hybrid_weight")?;
    let duty_min = unit_interval(c.duty_min.unwrap_or(0.0), "control.duty_min")?;
    let duty_max = unit_interval(c.duty_max.unwrap_or(1.0), "control.duty_max")?;
    if duty_max <= duty_min {
        return Err(ModelError::range(
            "control.duty_max",
            duty_max,
            &format!("> control.duty_min = {duty_min}"),
        ));
    }
    let pwm_levels = c.pwm_levels.unwrap_or(1000);
    if !(1..=65_536).contains(&pwm_levels) {
        return Err(ModelError::range(
            "control.pwm_levels",
            pwm_levels,
            "in 1..=65536",
        ));
    }
    let period = positive(c.period.or(Some(dt)), "control.period")?;
    let ratio = period / dt;
    if ratio < 0.999_999 || (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) {
        return Err(ModelError::range(
            "control.period",
            period,
            &format!("a whole multiple of sim.dt = {dt} s"),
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
