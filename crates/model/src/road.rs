//! Road excitation (SPEC §4): ISO 8608 filtered white noise, harmonic superposition with the exact
//! ISO spectrum, sine, measured CSV profiles. Every source yields the input w held over each step:
//! the filtered road's noise sample, or for prescribed roads the mean road velocity over the step,
//! so that the integrated z_r hits the profile exactly at every grid point.

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::config::{NoiseIntensity, RoadClass, RoadSegment, RoadSpec, N0};
use crate::error::ModelError;

/// A stream of held road inputs, one per time step.
pub trait RoadSource: Send {
    /// Road height at t = 0, m.
    fn initial_height(&self) -> f64;
    /// The input w held over the next step.
    fn next_input(&mut self) -> f64;
}

/// Seeded Gaussian white noise held per step: w_n ~ N(0, q/dt) (intensity q, two-sided).
pub struct FilteredNoise {
    rng: Xoshiro256PlusPlus,
    scale: f64,
}

impl FilteredNoise {
    /// Noise of two-sided intensity `q` held over steps of `dt` seconds.
    pub fn new(seed: u64, q: f64, dt: f64) -> Self {
        FilteredNoise {
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            scale: (q / dt).sqrt(),
        }
    }
}

impl RoadSource for FilteredNoise {
    fn initial_height(&self) -> f64 {
        0.0
    }
    fn next_input(&mut self) -> f64 {
        let n: f64 = StandardNormal.sample(&mut self.rng);
        n * self.scale
    }
}

/// A road given as heights at the time grid; yields (z_{n+1} − z_n)/dt.
pub struct Prescribed<F: FnMut(u64) -> f64 + Send> {
    height: F,
    n: u64,
    last: f64,
    dt: f64,
}

impl<F: FnMut(u64) -> f64 + Send> Prescribed<F> {
    /// Wraps a function from step index to height (m).
    pub fn new(mut height: F, dt: f64) -> Self {
        let last = height(0);
        Prescribed {
            height,
            n: 0,
            last,
            dt,
        }
    }
}

impl<F: FnMut(u64) -> f64 + Send> RoadSource for Prescribed<F> {
    fn initial_height(&self) -> f64 {
        if self.n == 0 {
            self.last
        } else {
            0.0
        }
    }
    fn next_input(&mut self) -> f64 {
        self.n += 1;
        let z = (self.height)(self.n);
        let w = (z - self.last) / self.dt;
        self.last = z;
        w
    }
}

/// A flat road.
pub struct Flat;

impl RoadSource for Flat {
    fn initial_height(&self) -> f64 {
        0.0
    }
    fn next_input(&mut self) -> f64 {
        0.0
    }
}

/// Harmonic superposition `z_r(x) = Σ A_k sin(2π n_k x + φ_k)` of the ISO displacement PSD,
/// log-spaced spatial frequencies jittered within their bins, `A_k = √(2 G_d(n_k) Δn_k)`.
#[derive(Debug, Clone)]
pub struct HarmonicRoad {
    amp: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
}

impl HarmonicRoad {
    /// Builds the harmonics for class, speed (m/s), count and band (cycle/m), from a seed.
    pub fn new(
        class: RoadClass,
        speed: f64,
        harmonics: u32,
        n_min: f64,
        n_max: f64,
        seed: u64,
    ) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
        let n = harmonics as usize;
        let ratio = (n_max / n_min).ln() / n as f64;
        let g0 = class.g_d_n0();
        let (mut amp, mut omega, mut phase) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for k in 0..n {
            let lo = n_min * (ratio * k as f64).exp();
            let hi = n_min * (ratio * (k + 1) as f64).exp();
            let u: f64 = rand_distr::Uniform::new(0.0, 1.0)
                .map(|d| d.sample(&mut rng))
                .unwrap_or(0.5);
            let nk = lo + u * (hi - lo);
            let gd = g0 * (nk / N0).powi(-2);
            amp.push((2.0 * gd * (hi - lo)).sqrt());
            omega.push(2.0 * PI * nk * speed);
            let p: f64 = rand_distr::Uniform::new(0.0, 2.0 * PI)
                .map(|d| d.sample(&mut rng))
                .unwrap_or(0.0);
            phase.push(p);
        }
        HarmonicRoad { amp, omega, phase }
    }

    /// Height at time t, m.
    pub fn height(&self, t: f64) -> f64 {
        self.amp
            .iter()
            .zip(&self.omega)
            .zip(&self.phase)
            .map(|((a, w), p)| a * (w * t + p).sin())
            .sum()
    }

    /// Heights on the grid t_n = n dt, n = 0..=steps, by rotation recurrence re-synchronised
    /// every 256 samples (rounding stays near 1e−13 m).
    pub fn heights(&self, dt: f64, steps: u64) -> Vec<f64> {
        let mut out = vec![0.0; steps as usize + 1];
        for ((a, w), p) in self.amp.iter().zip(&self.omega).zip(&self.phase) {
            let (sd, cd) = (w * dt).sin_cos();
            let mut n = 0usize;
            while n < out.len() {
                let (mut s, mut c) = (w * (n as f64 * dt) + p).sin_cos();
                let end = (n + 256).min(out.len());
                for o in &mut out[n..end] {
                    *o += a * s;
                    let s2 = s * cd + c * sd;
                    c = c * cd - s * sd;
                    s = s2;
                }
                n = end;
            }
        }
        out
    }
}

/// A measured road profile: distance (m, strictly increasing) and height (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Distances, m.
    pub distance: Vec<f64>,
    /// Heights, m.
    pub height: Vec<f64>,
}

impl Profile {
    /// Reads a road profile CSV (at most [`crate::files::MAX_ROAD_FILE`] bytes).
    pub fn load(path: &str) -> Result<Profile, ModelError> {
        let p = std::path::Path::new(path);
        let bytes = crate::files::read_limited(p, crate::files::MAX_ROAD_FILE)?;
        Profile::parse_bytes(&bytes).map_err(|m| ModelError::RoadFile {
            path: p.into(),
            message: m,
        })
    }

    /// Parses CSV text; the message names the line at fault.
    pub fn parse(text: &str) -> Result<Profile, String> {
        Profile::parse_bytes(text.as_bytes())
    }

    /// Parses a profile: two numeric columns (distance m, height m), or columns named by a
    /// header line (`distance` or `x`, `s`, `station`…; `height` or `z`, `h`, `elevation`…),
    /// separated by commas, semicolons or tabs (one of them, the first that the first line
    /// uses); `#` lines are comments. A decimal comma is refused with a hint rather than read
    /// as a separator.
    fn parse_bytes(bytes: &[u8]) -> Result<Profile, String> {
        let text = std::str::from_utf8(bytes)
            .map_err(|_| "is not a text file (invalid UTF-8)".to_string())?;
        let first = text
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap_or("");
        let delimiter = [b'\t', b';', b',']
            .into_iter()
            .find(|d| first.as_bytes().contains(d))
            .unwrap_or(b',');
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .delimiter(delimiter)
            .from_reader(bytes);
        let (mut distance, mut height) = (Vec::new(), Vec::new());
        let mut cols: Option<Columns> = None;
        let mut record = csv::StringRecord::new();
        loop {
            let line = reader.position().line();
            match reader.read_record(&mut record) {
                Ok(false) => break,
                Ok(true) => {}
                Err(e) => return Err(format!("line {line}: {e}")),
            }
            let fields: Vec<&str> = record.iter().collect();
            if fields.iter().all(|f| f.is_empty()) {
                continue;
            }
            if delimiter != b',' {
                if let Some(f) = fields.iter().find(|f| looks_like_decimal_comma(f)) {
                    return Err(format!(
                        "line {line}: '{f}' has a decimal comma; write numbers with a decimal point ({})",
                        f.replace(',', ".")
                    ));
                }
            }
            let Columns {
                distance: dc,
                height: hc,
                width: want,
                scale,
            } = match cols {
                Some(c) => c,
                None => {
                    let c = if fields.iter().all(|f| f.parse::<f64>().is_ok()) {
                        Columns::PLAIN
                    } else {
                        let named =
                            header_columns(&fields).map_err(|e| format!("line {line}: {e}"))?;
                        let c = named.ok_or_else(|| {
                            format!(
                                "line {line}: header '{}' does not name the columns: give two numeric columns (distance m, height m) or a header with distance and height",
                                fields.join(",")
                            )
                        })?;
                        cols = Some(c);
                        continue;
                    };
                    cols = Some(c);
                    c
                }
            };
            if let Some(n) = want {
                if fields.len() != n {
                    return Err(format!(
                        "line {line}: expected 2 columns (distance m, height m), found {}; name the columns in a header to use a wider file",
                        fields.len()
                    ));
                }
            }
            let num = |k: usize| fields.get(k).and_then(|f| f.parse::<f64>().ok());
            let (Some(x), Some(z)) = (num(dc).map(|v| v * scale.0), num(hc).map(|v| v * scale.1))
            else {
                return Err(format!(
                    "line {line}: '{}' is not two numbers",
                    fields.join(",")
                ));
            };
            if !x.is_finite() || !z.is_finite() {
                return Err(format!(
                    "line {line}: non-finite value in '{}'",
                    fields.join(",")
                ));
            }
            if let Some(&prev) = distance.last() {
                if x <= prev {
                    return Err(format!(
                        "line {line}: distance {x} m is not greater than the previous {prev} m"
                    ));
                }
            }
            distance.push(x);
            height.push(z);
        }
        if distance.len() < 2 {
            return Err(format!(
                "needs at least 2 data rows, found {}",
                distance.len()
            ));
        }
        Ok(Profile { distance, height })
    }

    /// Linear interpolation of the height at distance x (m), or None outside the profile.
    pub fn at(&self, x: f64) -> Option<f64> {
        let d = &self.distance;
        if x < d[0] || x > d[d.len() - 1] {
            return None;
        }
        let i = d.partition_point(|&v| v <= x).clamp(1, d.len() - 1);
        let (x0, x1) = (d[i - 1], d[i]);
        let t = (x - x0) / (x1 - x0);
        Some(self.height[i - 1] + t * (self.height[i] - self.height[i - 1]))
    }

    /// Heights resampled to t_n = n dt at speed v (m/s), measured from the profile's start.
    pub fn resample(&self, speed: f64, dt: f64, steps: u64) -> Result<Vec<f64>, String> {
        let x0 = self.distance[0];
        let need = speed * dt * steps as f64;
        let have = self.distance[self.distance.len() - 1] - x0;
        if need > have * (1.0 + 1e-12) {
            return Err(format!(
                "profile covers {have:.3} m but the run needs {need:.3} m (speed × t_end); shorten sim.t_end or lower road.speed_kmh"
            ));
        }
        Ok((0..=steps)
            .map(|n| {
                self.at((x0 + speed * dt * n as f64).min(x0 + have))
                    .unwrap_or(0.0)
            })
            .collect())
    }
}

/// True for a field like `0,5` or `-1,25e-3` (a number written with a decimal comma).
fn looks_like_decimal_comma(f: &str) -> bool {
    f.contains(',') && f.replacen(',', ".", 1).parse::<f64>().is_ok()
}

/// Header names of the distance column (also with a unit: `x_m`, `x (m)`).
const DISTANCE_NAMES: [&str; 6] = ["distance", "x", "s", "station", "chainage", "position"];

/// Header names of the height column.
const HEIGHT_NAMES: [&str; 6] = ["height", "z", "h", "elevation", "y", "profile"];

/// Which fields of a profile's rows are the distance and the height, how many fields a row
/// must have (None: any, the columns being named), and the factors to metres of each.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Columns {
    distance: usize,
    height: usize,
    width: Option<usize>,
    scale: (f64, f64),
}

impl Columns {
    /// Two unnamed columns: distance then height, in metres.
    const PLAIN: Columns = Columns {
        distance: 0,
        height: 1,
        width: Some(2),
        scale: (1.0, 1.0),
    };
}

/// The columns a header names. Columns are found by name in any order (a `z,x` header had
/// been read as distance then height); two columns named otherwise are taken in order. A
/// unit in the header, `x (mm)`, `z [cm]`, `h_mm`, scales the column to metres (a header in
/// millimetres had been read as metres); a bracketed unit hvrs does not know is refused.
fn header_columns(fields: &[&str]) -> Result<Option<Columns>, String> {
    let named = |f: &str, names: &[&str]| {
        let f = f.trim().to_ascii_lowercase();
        names.iter().any(|name| {
            f == *name
                || f.strip_prefix(name)
                    .is_some_and(|rest| rest.starts_with(['_', '(', '[', ' ']))
        })
    };
    let find = |names: &[&str]| fields.iter().position(|f| named(f, names));
    let two = fields.len() == 2;
    let (distance, height, width) = match (find(&DISTANCE_NAMES), find(&HEIGHT_NAMES)) {
        (Some(d), Some(h)) if d != h => (d, h, None),
        // Two columns, one of them named: the other is the other quantity.
        (Some(d), _) if two => (d, 1 - d, Some(2)),
        (None, Some(h)) if two => (1 - h, h, Some(2)),
        _ if two => (0, 1, Some(2)),
        _ => return Ok(None),
    };
    Ok(Some(Columns {
        distance,
        height,
        width,
        scale: (to_metres(fields[distance])?, to_metres(fields[height])?),
    }))
}

/// The factor to metres of a header field's unit: `(mm)`, `[cm]`, or ` mm` / `_mm` after the
/// name; none is metres. A bracketed unit that is not a length hvrs knows is an error; a
/// suffix that is not one is part of the name (`z_r`).
fn to_metres(field: &str) -> Result<f64, String> {
    let f = field.trim().to_ascii_lowercase();
    let inside = |open: char, close: char| {
        let start = f.find(open)? + open.len_utf8();
        let end = f[start..].find(close)? + start;
        Some(f[start..end].trim().to_string())
    };
    let factor = |unit: &str| match unit {
        "m" => Some(1.0),
        "mm" => Some(1e-3),
        "cm" => Some(1e-2),
        "km" => Some(1e3),
        "um" | "µm" => Some(1e-6),
        _ => None,
    };
    match inside('(', ')').or_else(|| inside('[', ']')) {
        Some(unit) => factor(&unit).ok_or_else(|| {
            format!(
                "header field '{field}': unit '{unit}' is not one hvrs reads: give m, cm, mm, µm or km"
            )
        }),
        None => Ok(f
            .rsplit_once(['_', ' '])
            .and_then(|(_, unit)| factor(unit.trim()))
            .unwrap_or(1.0)),
    }
}

/// Builds the road source of a validated road spec for `steps` steps of `dt`.
pub fn source(spec: &RoadSpec, dt: f64, steps: u64) -> Result<Box<dyn RoadSource>, ModelError> {
    Ok(match spec {
        RoadSpec::IsoFiltered { seed, .. } => {
            Box::new(FilteredNoise::new(*seed, spec.intensity(), dt))
        }
        RoadSpec::Flat => Box::new(Flat),
        _ => {
            let h = heights(spec, dt, steps)?;
            Box::new(Prescribed::new(
                move |n| h.get(n as usize).copied().unwrap_or(0.0),
                dt,
            ))
        }
    })
}

/// Road heights z_r(t_n), n = 0..=steps, for any road spec (the filtered road integrated exactly
/// with its noise held per step), so users can inspect and plot the excitation.
pub fn heights(spec: &RoadSpec, dt: f64, steps: u64) -> Result<Vec<f64>, ModelError> {
    crate::limits::check_buffer(
        "sim.t_end",
        &crate::fmt::num(dt * steps as f64),
        "the road heights",
        steps + 1,
        8,
        "shorten sim.t_end or take a larger sim.dt",
    )?;
    Ok(match spec {
        RoadSpec::IsoFiltered { seed, .. } => {
            let (a, b) = spec.filter();
            let mut noise = FilteredNoise::new(*seed, spec.intensity(), dt);
            let decay = (-a * dt).exp();
            let gain = if a > 0.0 { -(-a * dt).exp_m1() / a } else { dt } * b;
            let mut z = 0.0;
            let mut out = Vec::with_capacity(steps as usize + 1);
            out.push(z);
            for _ in 0..steps {
                z = decay * z + gain * noise.next_input();
                out.push(z);
            }
            out
        }
        RoadSpec::IsoHarmonic {
            class,
            speed,
            harmonics,
            n_min,
            n_max,
            seed,
        } => {
            HarmonicRoad::new(*class, *speed, *harmonics, *n_min, *n_max, *seed).heights(dt, steps)
        }
        RoadSpec::Sine {
            amplitude,
            frequency,
        } => (0..=steps)
            .map(|n| amplitude * (2.0 * PI * frequency * n as f64 * dt).sin())
            .collect(),
        RoadSpec::Csv { file, speed } => {
            let p = Profile::load(file)?;
            p.resample(*speed, dt, steps)
                .map_err(|m| ModelError::RoadFile {
                    path: file.into(),
                    message: m,
                })?
        }
        RoadSpec::Flat => vec![0.0; steps as usize + 1],
        RoadSpec::Obstacle {
            shape,
            height,
            length,
            start,
            speed,
        } => (0..=steps)
            .map(|n| shape.at(speed * dt * n as f64 - start, *height, *length))
            .collect(),
        RoadSpec::Sequence {
            segments,
            speed,
            intensity,
            n00,
            seed,
        } => sequence_heights(segments, *speed, *intensity, *n00, *seed, dt, steps),
    })
}

/// Heights of a sequence road at t_n: each segment starts at the height the last one ended
/// at; a random segment is the filtered noise of its class continued from there (one noise
/// stream through the run, so a seed gives one road), an obstacle adds its shape, a step
/// raises the level for what follows. Past the last segment the road stays flat.
fn sequence_heights(
    segments: &[RoadSegment],
    speed: f64,
    intensity: NoiseIntensity,
    n00: f64,
    seed: u64,
    dt: f64,
    steps: u64,
) -> Vec<f64> {
    let q = if intensity == NoiseIntensity::Iso {
        0.5
    } else {
        1.0
    };
    let mut noise = FilteredNoise::new(seed, q, dt);
    let a = 2.0 * PI * n00 * speed;
    let decay = (-a * dt).exp();
    let gain_a = -(-a * dt).exp_m1() / a;
    let mut out = Vec::with_capacity(steps as usize + 1);
    // (segment index, its start distance, the height it starts from, its random part).
    let (mut k, mut x0, mut base, mut random) = (0usize, 0.0f64, 0.0f64, 0.0f64);
    for n in 0..=steps {
        let x = speed * dt * n as f64;
        while k < segments.len() && x > x0 + segments[k].length() {
            // The segment ends: its end height becomes the next one's start.
            base = segment_end(&segments[k], base, random);
            random = 0.0;
            x0 += segments[k].length();
            k += 1;
        }
        let z = match segments.get(k) {
            None => base,
            Some(RoadSegment::Flat(_)) => base,
            Some(RoadSegment::Obstacle(shape, h, l)) => base + shape.at(x - x0, *h, *l),
            Some(RoadSegment::Random(class, _)) => {
                if n > 0 {
                    let b = 2.0 * PI * N0 * (class.g_d_n0() * speed).sqrt();
                    random = decay * random + gain_a * b * noise.next_input();
                }
                base + random
            }
        };
        out.push(z);
    }
    out
}

/// The height a segment ends at, from the height it started at and its random part.
fn segment_end(s: &RoadSegment, base: f64, random: f64) -> f64 {
    match *s {
        RoadSegment::Flat(_) => base,
        RoadSegment::Random(..) => base + random,
        RoadSegment::Obstacle(shape, h, l) => base + shape.at(l, h, l),
    }
}

/// One-sided ISO 8608 displacement PSD G_d(n) of a class, m³.
pub fn iso_psd(class: RoadClass, n: f64) -> f64 {
    class.g_d_n0() * (n / N0).powi(-2)
}
