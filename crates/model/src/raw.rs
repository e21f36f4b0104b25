//! The TOML-facing configuration: every field optional so that a file can start from a preset
//! and override only what differs. Converted once to the validated [`crate::Config`].

use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// Which suspension layout to simulate (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Eq. 4: spring, damper and inerter all between sprung and unsprung mass.
    Traditional,
    /// Eq. 10: shock absorber between sprung mass and the HVRS node.
    Hvrs,
}

/// How the HVRS stroke limit L_h is enforced (SPEC §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndStopKind {
    /// Plastic impact on a rigid stop, resolved with the coupled mass matrix.
    Rigid,
    /// A rubber buffer: stop stiffness and damping beyond L_h.
    Compliant,
}

/// Road excitation models (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoadKind {
    /// First-order filtered white noise, `ż_r = −2π n00 v z_r + 2π n0 √(G_d v) w`.
    IsoFiltered,
    /// Harmonic superposition with the exact ISO 8608 spectrum.
    IsoHarmonic,
    /// A sine in time: amplitude (m) and frequency (Hz).
    Sine,
    /// A measured profile, CSV of distance (m), height (m).
    Csv,
    /// A flat road (free response from the initial state).
    Flat,
}

/// White-noise intensity convention of the filtered road (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseIntensity {
    /// Unit two-sided intensity: road-velocity PSD twice ISO; matches the paper's Table 6.
    Unit,
    /// Intensity 1/2: road-velocity PSD equals ISO `4π² G_d(n0) n0² v`.
    Iso,
}

/// Semi-active control laws (SPEC §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlLaw {
    /// Constant damping from the absorber's duty, resistance or c_s.
    Passive,
    /// Eq. 27 skyhook on sprung velocity.
    Skyhook,
    /// Groundhook on the damper's lower-end velocity.
    Groundhook,
    /// Weighted sum of skyhook and groundhook forces.
    Hybrid,
}

/// Time-stepping method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Exact discretisation of each linear mode (matrix exponential, road input held per step).
    Exact,
    /// Classic fourth-order Runge–Kutta, input held per step; refused beyond its stability limit.
    Rk4,
}

/// Vehicle quarter-car parameters (SI).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawVehicle {
    /// Sprung mass, kg.
    pub m_s: Option<f64>,
    /// Unsprung mass, kg.
    pub m_u: Option<f64>,
    /// Suspension spring, N/m.
    pub k_s: Option<f64>,
    /// Tyre stiffness, N/m.
    pub k_u: Option<f64>,
    /// Tyre damping, N·s/m.
    pub c_u: Option<f64>,
}

/// Regenerative shock absorber (Tables 1 and 4).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawAbsorber {
    /// Motor inertia, kg·m².
    pub j_m: Option<f64>,
    /// Planetary gearbox inertia, kg·m².
    pub j_r: Option<f64>,
    /// Pinion inertia, kg·m².
    pub j_g: Option<f64>,
    /// Gearbox ratio, –.
    pub i_r: Option<f64>,
    /// Pinion pitch radius, m.
    pub r_g: Option<f64>,
    /// Back-EMF constant, V/(r/min).
    pub k_e: Option<f64>,
    /// Torque constant, N·m/A.
    pub k_t: Option<f64>,
    /// Motor winding resistance, Ω.
    pub r_m: Option<f64>,
    /// Dissipation (load) resistor, Ω.
    pub r_r: Option<f64>,
    /// PWM duty of the load switch, (0, 1]; one of d_u, r_d, c_s.
    pub d_u: Option<f64>,
    /// Effective dissipation resistance, Ω; one of d_u, r_d, c_s.
    pub r_d: Option<f64>,
    /// Damping coefficient given directly, N·s/m; one of d_u, r_d, c_s.
    pub c_s: Option<f64>,
    /// Equivalent inertial mass given directly, kg (overrides Eq. 3).
    pub m_r: Option<f64>,
}

/// High-frequency vibration reduction structure.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawHvrs {
    /// Node mass, kg.
    pub m_h: Option<f64>,
    /// HVRS stiffness, N/m.
    pub k_h: Option<f64>,
    /// HVRS damping, N·s/m.
    pub c_h: Option<f64>,
    /// Stroke limit, m (`inf` or absent: no limit).
    pub l_h: Option<f64>,
    /// Fraction of m_r on the wheel side of the HVRS, [0, 1].
    pub inertance_split: Option<f64>,
    /// End-stop model.
    pub end_stop: Option<EndStopKind>,
    /// Compliant stop stiffness, N/m.
    pub k_stop: Option<f64>,
    /// Compliant stop damping, N·s/m.
    pub c_stop: Option<f64>,
}

/// Road input.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawRoad {
    /// Road model.
    pub kind: Option<RoadKind>,
    /// ISO 8608 class, A..H.
    pub class: Option<String>,
    /// Vehicle speed, km/h.
    pub speed_kmh: Option<f64>,
    /// White-noise intensity convention (filtered road).
    pub intensity: Option<NoiseIntensity>,
    /// Lower cut-off spatial frequency of the filter, cycle/m.
    pub n00: Option<f64>,
    /// Random seed.
    pub seed: Option<u64>,
    /// Number of harmonics (harmonic road).
    pub harmonics: Option<u32>,
    /// Lowest spatial frequency, cycle/m (harmonic road).
    pub n_min: Option<f64>,
    /// Highest spatial frequency, cycle/m (harmonic road).
    pub n_max: Option<f64>,
    /// Sine amplitude, m.
    pub amplitude: Option<f64>,
    /// Sine frequency, Hz.
    pub frequency: Option<f64>,
    /// Measured profile, CSV of distance (m), height (m).
    pub file: Option<String>,
}

/// Controller.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawControl {
    /// Control law.
    pub law: Option<ControlLaw>,
    /// Skyhook coefficient, N·s/m.
    pub c_sky: Option<f64>,
    /// Groundhook coefficient, N·s/m.
    pub c_ground: Option<f64>,
    /// Hybrid weight of skyhook, [0, 1].
    pub hybrid_weight: Option<f64>,
    /// Smallest PWM duty, [0, 1].
    pub duty_min: Option<f64>,
    /// Largest PWM duty, (0, 1].
    pub duty_max: Option<f64>,
    /// PWM resolution: number of duty steps between 0 and 1.
    pub pwm_levels: Option<u32>,
    /// Control period, s (a whole number of time steps).
    pub period: Option<f64>,
}

/// Simulation settings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawSim {
    /// Time step, s.
    pub dt: Option<f64>,
    /// Duration, s.
    pub t_end: Option<f64>,
    /// Metrics ignore samples before this time, s.
    pub t_warmup: Option<f64>,
    /// Time-stepping method.
    pub method: Option<Method>,
    /// Account every joule (road work, storage, dissipation, impacts) exactly; costs time.
    pub energy_audit: Option<bool>,
}

/// A whole configuration as read from TOML.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct RawConfig {
    /// Start from this built-in preset, then apply the file's fields.
    pub preset: Option<String>,
    /// Suspension layout.
    pub kind: Option<Kind>,
    /// Vehicle.
    #[serde(default)]
    pub vehicle: RawVehicle,
    /// Shock absorber.
    #[serde(default)]
    pub absorber: RawAbsorber,
    /// HVRS.
    #[serde(default)]
    pub hvrs: RawHvrs,
    /// Road.
    #[serde(default)]
    pub road: RawRoad,
    /// Control.
    #[serde(default)]
    pub control: RawControl,
    /// Simulation.
    #[serde(default)]
    pub sim: RawSim,
}

macro_rules! merge_section {
    ($dst:expr, $src:expr, $($f:ident),*) => { $( if $src.$f.is_some() { $dst.$f = $src.$f.clone(); } )* };
}

/// Numeric parameters that `--set` and sweep axes can change, as (section, name).
pub const NUMERIC_PARAMETERS: &[(&str, &str)] = &[
    ("vehicle", "m_s"),
    ("vehicle", "m_u"),
    ("vehicle", "k_s"),
    ("vehicle", "k_u"),
    ("vehicle", "c_u"),
    ("absorber", "j_m"),
    ("absorber", "j_r"),
    ("absorber", "j_g"),
    ("absorber", "i_r"),
    ("absorber", "r_g"),
    ("absorber", "k_e"),
    ("absorber", "k_t"),
    ("absorber", "r_m"),
    ("absorber", "r_r"),
    ("absorber", "d_u"),
    ("absorber", "r_d"),
    ("absorber", "c_s"),
    ("absorber", "m_r"),
    ("hvrs", "m_h"),
    ("hvrs", "k_h"),
    ("hvrs", "c_h"),
    ("hvrs", "l_h"),
    ("hvrs", "inertance_split"),
    ("hvrs", "k_stop"),
    ("hvrs", "c_stop"),
    ("road", "speed_kmh"),
    ("road", "n00"),
    ("road", "n_min"),
    ("road", "n_max"),
    ("road", "amplitude"),
    ("road", "frequency"),
    ("control", "c_sky"),
    ("control", "c_ground"),
    ("control", "hybrid_weight"),
    ("control", "duty_min"),
    ("control", "duty_max"),
    ("control", "period"),
    ("sim", "dt"),
    ("sim", "t_end"),
    ("sim", "t_warmup"),
];

/// Parameters that take a word or an integer rather than a real number.
pub const OTHER_PARAMETERS: &[(&str, &str)] = &[
    ("", "kind"),
    ("hvrs", "end_stop"),
    ("road", "kind"),
    ("road", "class"),
    ("road", "intensity"),
    ("road", "seed"),
    ("road", "harmonics"),
    ("road", "file"),
    ("control", "law"),
    ("control", "pwm_levels"),
    ("sim", "method"),
    ("sim", "energy_audit"),
];

impl RawConfig {
    /// Parses TOML text; unknown keys and wrong types are refused with the offending key.
    pub fn from_toml(text: &str) -> Result<Self, ModelError> {
        toml::from_str(text).map_err(|e| ModelError::Parse(one_line(&e.to_string())))
    }

    /// The configuration a user describes: a preset (default `paper-bench` when neither preset
    /// nor TOML is given), then TOML text (which may name its own preset), then `key=value`
    /// overrides. The CLI and the Python API both build configurations through this.
    pub fn compose(
        preset: Option<&str>,
        toml_text: Option<&str>,
        overrides: &[(String, String)],
    ) -> Result<RawConfig, ModelError> {
        let mut raw = match (toml_text, preset) {
            (Some(text), p) => {
                let mut r = RawConfig::from_toml(text)?;
                if let Some(name) = p.map(str::to_string).or(r.preset.clone()) {
                    r = r.over(&crate::presets::preset(&name)?);
                }
                r.preset = None;
                r
            }
            (None, Some(p)) => crate::presets::preset(p)?,
            (None, None) => crate::presets::preset("paper-bench")?,
        };
        for (k, v) in overrides {
            raw.set_str(k.trim(), v.trim())?;
        }
        Ok(raw)
    }

    /// Serialises back to TOML (used to store a sweep's baseline and a run's provenance).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Fills every field `self` leaves empty from `base` (a preset): `self` wins.
    pub fn over(self, base: &RawConfig) -> RawConfig {
        let mut out = base.clone();
        out.preset = self.preset.clone();
        if self.kind.is_some() {
            out.kind = self.kind;
        }
        merge_section!(out.vehicle, self.vehicle, m_s, m_u, k_s, k_u, c_u);
        let a = &self.absorber;
        if a.d_u.is_some() || a.r_d.is_some() || a.c_s.is_some() {
            out.absorber.d_u = None;
            out.absorber.r_d = None;
            out.absorber.c_s = None;
        }
        merge_section!(
            out.absorber,
            self.absorber,
            j_m,
            j_r,
            j_g,
            i_r,
            r_g,
            k_e,
            k_t,
            r_m,
            r_r,
            d_u,
            r_d,
            c_s,
            m_r
        );
        merge_section!(
            out.hvrs,
            self.hvrs,
            m_h,
            k_h,
            c_h,
            l_h,
            inertance_split,
            end_stop,
            k_stop,
            c_stop
        );
        merge_section!(
            out.road, self.road, kind, class, speed_kmh, intensity, n00, seed, harmonics, n_min,
            n_max, amplitude, frequency, file
        );
        merge_section!(
            out.control,
            self.control,
            law,
            c_sky,
            c_ground,
            hybrid_weight,
            duty_min,
            duty_max,
            pwm_levels,
            period
        );
        merge_section!(out.sim, self.sim, dt, t_end, t_warmup, method, energy_audit);
        out
    }

    /// Resolves a short (`k_h`) or dotted (`hvrs.k_h`) parameter name to (section, name).
    pub fn resolve_key(key: &str) -> Result<(&'static str, &'static str), ModelError> {
        let (sec, name) = match key.split_once('.') {
            Some((s, n)) => (Some(s), n),
            None => (None, key),
        };
        let all = NUMERIC_PARAMETERS.iter().chain(OTHER_PARAMETERS.iter());
        let found: Vec<_> = all
            .filter(|(s, n)| *n == name && sec.is_none_or(|want| want == *s))
            .collect();
        // A bare name shared by a section and the top level (kind) means the top level.
        let top = found.iter().find(|(s, _)| s.is_empty());
        match (found.as_slice(), top) {
            (_, Some(t)) if sec.is_none() => Ok(**t),
            ([one], _) => Ok(**one),
            _ => Err(ModelError::UnknownParameter {
                key: key.to_string(),
                known: known_keys(),
            }),
        }
    }

    /// Sets a real-valued parameter by name, e.g. `set_f64("k_h", 40000.0)`. Setting one of
    /// d_u, r_d, c_s clears the other two, since they are alternative ways to give the damping.
    pub fn set_f64(&mut self, key: &str, value: f64) -> Result<(), ModelError> {
        let (sec, name) = Self::resolve_key(key)?;
        if sec == "absorber" && matches!(name, "d_u" | "r_d" | "c_s") {
            self.absorber.d_u = None;
            self.absorber.r_d = None;
            self.absorber.c_s = None;
        }
        match self.f64_slot(sec, name) {
            Some(slot) => {
                *slot = Some(value);
                Ok(())
            }
            None => self.set_str(key, &format!("{value}")),
        }
    }

    /// Sets any parameter from its text form (`--set k_h=40000`, `--set road.class=D`).
    pub fn set_str(&mut self, key: &str, value: &str) -> Result<(), ModelError> {
        let (sec, name) = Self::resolve_key(key)?;
        if self.f64_slot(sec, name).is_some() {
            let v = parse_real(value).ok_or_else(|| {
                ModelError::Parse(format!("{sec}.{name} = '{value}' is not a number"))
            })?;
            return self.set_f64(key, v);
        }
        let bad =
            |what: &str| ModelError::Parse(format!("{}{name} = '{value}': {what}", prefix(sec)));
        match (sec, name) {
            ("", "kind") => self.kind = Some(parse_word(value).map_err(|e| bad(&e))?),
            ("hvrs", "end_stop") => {
                self.hvrs.end_stop = Some(parse_word(value).map_err(|e| bad(&e))?)
            }
            ("road", "kind") => self.road.kind = Some(parse_word(value).map_err(|e| bad(&e))?),
            ("road", "intensity") => {
                self.road.intensity = Some(parse_word(value).map_err(|e| bad(&e))?)
            }
            ("road", "class") => self.road.class = Some(value.to_string()),
            ("road", "file") => self.road.file = Some(value.to_string()),
            ("road", "seed") => {
                self.road.seed = Some(
                    value
                        .parse()
                        .map_err(|_| bad("expected a whole number ≥ 0"))?,
                )
            }
            ("road", "harmonics") => {
                self.road.harmonics = Some(
                    value
                        .parse()
                        .map_err(|_| bad("expected a whole number ≥ 1"))?,
                )
            }
            ("control", "law") => self.control.law = Some(parse_word(value).map_err(|e| bad(&e))?),
            ("control", "pwm_levels") => {
                self.control.pwm_levels = Some(
                    value
                        .parse()
                        .map_err(|_| bad("expected a whole number ≥ 1"))?,
                )
            }
            ("sim", "method") => self.sim.method = Some(parse_word(value).map_err(|e| bad(&e))?),
            ("sim", "energy_audit") => {
                self.sim.energy_audit =
                    Some(value.parse().map_err(|_| bad("expected true or false"))?)
            }
            _ => {
                return Err(ModelError::UnknownParameter {
                    key: key.to_string(),
                    known: known_keys(),
                })
            }
        }
        Ok(())
    }

    /// Reads a real-valued parameter (None when unset or not real-valued).
    pub fn get_f64(&mut self, key: &str) -> Option<f64> {
        let (sec, name) = Self::resolve_key(key).ok()?;
        self.f64_slot(sec, name).and_then(|s| *s)
    }

    fn f64_slot(&mut self, sec: &str, name: &str) -> Option<&mut Option<f64>> {
        let v = &mut self.vehicle;
        let a = &mut self.absorber;
        let h = &mut self.hvrs;
        let r = &mut self.road;
        let c = &mut self.control;
        let s = &mut self.sim;
        Some(match (sec, name) {
            ("vehicle", "m_s") => &mut v.m_s,
            ("vehicle", "m_u") => &mut v.m_u,
            ("vehicle", "k_s") => &mut v.k_s,
            ("vehicle", "k_u") => &mut v.k_u,
            ("vehicle", "c_u") => &mut v.c_u,
            ("absorber", "j_m") => &mut a.j_m,
            ("absorber", "j_r") => &mut a.j_r,
            ("absorber", "j_g") => &mut a.j_g,
            ("absorber", "i_r") => &mut a.i_r,
            ("absorber", "r_g") => &mut a.r_g,
            ("absorber", "k_e") => &mut a.k_e,
            ("absorber", "k_t") => &mut a.k_t,
            ("absorber", "r_m") => &mut a.r_m,
            ("absorber", "r_r") => &mut a.r_r,
            ("absorber", "d_u") => &mut a.d_u,
            ("absorber", "r_d") => &mut a.r_d,
            ("absorber", "c_s") => &mut a.c_s,
            ("absorber", "m_r") => &mut a.m_r,
            ("hvrs", "m_h") => &mut h.m_h,
            ("hvrs", "k_h") => &mut h.k_h,
            ("hvrs", "c_h") => &mut h.c_h,
            ("hvrs", "l_h") => &mut h.l_h,
            ("hvrs", "inertance_split") => &mut h.inertance_split,
            ("hvrs", "k_stop") => &mut h.k_stop,
            ("hvrs", "c_stop") => &mut h.c_stop,
            ("road", "speed_kmh") => &mut r.speed_kmh,
            ("road", "n00") => &mut r.n00,
            ("road", "n_min") => &mut r.n_min,
            ("road", "n_max") => &mut r.n_max,
            ("road", "amplitude") => &mut r.amplitude,
            ("road", "frequency") => &mut r.frequency,
            ("control", "c_sky") => &mut c.c_sky,
            ("control", "c_ground") => &mut c.c_ground,
            ("control", "hybrid_weight") => &mut c.hybrid_weight,
            ("control", "duty_min") => &mut c.duty_min,
            ("control", "duty_max") => &mut c.duty_max,
            ("control", "period") => &mut c.period,
            ("sim", "dt") => &mut s.dt,
            ("sim", "t_end") => &mut s.t_end,
            ("sim", "t_warmup") => &mut s.t_warmup,
            _ => return None,
        })
    }
}

fn prefix(sec: &str) -> String {
    if sec.is_empty() {
        String::new()
    } else {
        format!("{sec}.")
    }
}

/// All parameter names, comma-separated, for error messages.
pub fn known_keys() -> String {
    NUMERIC_PARAMETERS
        .iter()
        .chain(OTHER_PARAMETERS.iter())
        .map(|(_, n)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Parses a real number, accepting `inf` and `infinity` for unbounded stroke.
pub fn parse_real(s: &str) -> Option<f64> {
    let t = s.trim();
    match t.to_ascii_lowercase().as_str() {
        "inf" | "+inf" | "infinity" => Some(f64::INFINITY),
        _ => t.parse::<f64>().ok(),
    }
}

fn parse_word<T: for<'de> Deserialize<'de>>(value: &str) -> Result<T, String> {
    T::deserialize(serde::de::value::StrDeserializer::<serde::de::value::Error>::new(value))
        .map_err(|e| e.to_string())
}

/// Folds a multi-line parser message into one line.
pub fn one_line(s: &str) -> String {
    s.split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.chars().all(|c| c == '|' || c == '^' || c == ' '))
        .collect::<Vec<_>>()
        .join(" ")
}
