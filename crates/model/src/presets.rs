//! The paper's parameter sets (SPEC §3), built in by name so that `--preset paper-bench` needs
//! no file. A preset is data: the bench values of the parameter table, then its own settings.
//! Also the one place a configuration is composed from its sources (preset, file, overrides).

use std::borrow::Cow;

use crate::error::ModelError;
use crate::params::{Bench, Param, TABLE};
use crate::raw::{RawConfig, Value};
use crate::Config;

/// A built-in parameter set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    /// Name, as `--preset` and `preset = "…"` take it.
    pub name: &'static str,
    /// What it follows, in one line.
    pub doc: &'static str,
    /// Settings on top of the bench values of [`TABLE`], as `key=value` texts.
    pub sets: &'static [(&'static str, &'static str)],
}

/// The built-in presets.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper-bench",
        doc: "Table 5 bench set with Tables 1 and 4: HVRS, R_d = 60 Ω → c_s = 1274.7 N·s/m (Eq. 26), m_r = 58.78 kg (Eq. 3), L_h = 10 mm rigid stop, class C at 60 km/h, unit-intensity noise",
        sets: &[],
    },
    Preset {
        name: "paper-bench-traditional",
        doc: "paper-bench without HVRS (Eq. 4), the paper's 'without HVRS' column",
        sets: &[("kind", "traditional")],
    },
    Preset {
        name: "paper-bench-skyhook",
        doc: "paper-bench with the Eq. 27 skyhook through the PWM duty (c_sky = 2500 N·s/m, 1000 levels, 1 ms)",
        sets: &[("control.law", "skyhook")],
    },
    Preset {
        name: "paper-ratios",
        doc: "Tables 2–3 ratios on m_s = 312.5 kg, k_s = 20 kN/m: ξ = 0.25 → c_s = 1250 N·s/m, c_h = χ ε c_s = 268.75",
        // μ = 0.14, γ = 9, ε = 0.043, ξ = 0.25, β = 1.35, δ = 1.5, χ = 5, ς = 0.006 (tested).
        sets: &[
            ("m_u", "43.75"),
            ("k_u", "180000"),
            ("c_u", "53.75"),
            ("c_s", "1250"),
            ("m_r", "59.0625"),
            ("k_h", "30000"),
            ("c_h", "268.75"),
            ("m_h", "0.2625"),
        ],
    },
];

/// The bench values of every parameter: the `paper-bench` set.
fn bench() -> RawConfig {
    let mut raw = RawConfig::default();
    for d in TABLE {
        let v = match d.bench {
            Bench::Unset => continue,
            Bench::Real(v) => Value::Real(v),
            Bench::Whole(v) => Value::Whole(v),
            Bench::Word(w) => Value::Text(Cow::Borrowed(w)),
            Bench::Flag(b) => Value::Flag(b),
        };
        raw.set(d.id, v);
    }
    raw
}

/// The raw configuration of a named preset.
pub fn preset(name: &str) -> Result<RawConfig, ModelError> {
    let p = PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        ModelError::range(
            "preset",
            format!("'{name}'"),
            &format!(
                "one of {}",
                PRESETS
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )
    })?;
    let mut raw = bench();
    for (k, v) in p.sets {
        raw.set_str(k, v)?;
    }
    Ok(raw)
}

/// The configuration with its preset applied underneath (a file that says
/// `preset = "paper-bench"` and overrides one field); borrowed unchanged when it names none
/// (a sweep's configurations are resolved already: no copy per configuration).
pub fn resolve(raw: &RawConfig) -> Result<Cow<'_, RawConfig>, ModelError> {
    Ok(match &raw.preset {
        Some(name) => {
            let mut out = raw.clone().over(&preset(name)?);
            out.preset = None;
            Cow::Owned(out)
        }
        None => Cow::Borrowed(raw),
    })
}

/// The configuration a user describes: a preset (default `paper-bench` when neither preset nor
/// TOML is given), then TOML text (which may name its own preset; `preset` wins over it), then
/// `key=value` overrides. The CLI and the Python API both build configurations through this.
pub fn compose(
    preset_name: Option<&str>,
    toml_text: Option<&str>,
    overrides: &[(String, String)],
) -> Result<RawConfig, ModelError> {
    Ok(compose_given(preset_name, toml_text, overrides)?.raw)
}

/// A configuration as [`compose`] builds it, with the parameters the user gave on top of a
/// preset: every override, and a file's fields when the file lies over a preset (a file that
/// names none is a whole configuration, such as a written-out one, and may hold what its
/// settings do not read).
#[derive(Debug, Clone)]
pub struct Composed {
    /// The resolved configuration.
    pub raw: RawConfig,
    /// What the user gave on top of a preset, in the order given: the file's fields first.
    pub given: Vec<Param>,
    /// How many of `given` are the file's fields.
    pub from_file: usize,
}

impl Composed {
    /// True when `p` is given by the file alone (no override replaces it).
    pub fn from_file_alone(&self, p: Param) -> bool {
        let (file, rest) = self.given.split_at(self.from_file);
        file.contains(&p) && !rest.contains(&p)
    }

    /// The validated configuration; a given parameter it does not read is refused
    /// ([`crate::uses`]): it would have changed nothing without a word.
    pub fn config(&self) -> Result<Config, ModelError> {
        self.config_reading(crate::uses::ignored)
    }

    /// [`Composed::config`] for a command that reads a configuration its own way (the damper
    /// rig reads the passive setting whatever the law): `ignored` says why a parameter is
    /// not read, as [`crate::uses::ignored`] does for a run.
    pub fn config_reading(
        &self,
        ignored: impl Fn(&RawConfig, &Config, Param) -> Option<String>,
    ) -> Result<Config, ModelError> {
        let cfg = Config::from_raw(&self.raw)?;
        crate::uses::refuse_where(&self.raw, &cfg, self.given.iter().copied(), ignored)?;
        Ok(cfg)
    }
}

/// [`compose`], keeping what the user gave ([`Composed::given`]).
pub fn compose_given(
    preset_name: Option<&str>,
    toml_text: Option<&str>,
    overrides: &[(String, String)],
) -> Result<Composed, ModelError> {
    let mut given = Vec::new();
    let mut raw = match toml_text {
        Some(text) => {
            let mut r = RawConfig::from_toml(text)?;
            if let Some(p) = preset_name {
                r.preset = Some(p.to_string());
            }
            given = r.given_over_preset();
            resolve(&r)?.into_owned()
        }
        None => preset(preset_name.unwrap_or("paper-bench"))?,
    };
    let from_file = given.len();
    for (k, v) in overrides {
        raw.set_str(k.trim(), v.trim())?;
        given.push(RawConfig::resolve_key(k)?);
    }
    Ok(Composed {
        raw,
        given,
        from_file,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_ratios_are_the_ratios_of_tables_2_and_3() {
        let r = preset("paper-ratios").expect("preset");
        let (m_s, k_s) = (312.5f64, 20000.0f64);
        let c_s = 2.0 * 0.25 * (k_s * m_s).sqrt();
        let m_u = 0.14 * m_s;
        let c_u = 0.043 * c_s;
        let close = |p: Param, want: f64| {
            let got = r.real(p).expect("set");
            assert!((got - want).abs() <= 1e-12 * want, "{p:?}: {got} vs {want}");
        };
        close(Param::CS, c_s);
        close(Param::MU, m_u);
        close(Param::KU, 9.0 * k_s);
        close(Param::CU, c_u);
        close(Param::MR, 1.35 * m_u);
        close(Param::KH, 1.5 * k_s);
        close(Param::CH, 5.0 * c_u);
        close(Param::MH, 0.006 * m_u);
        assert_eq!(r.real(Param::RD), None, "c_s replaces R_d");
    }

    #[test]
    fn a_file_may_name_a_preset_and_the_caller_may_replace_it() {
        let text = "preset = \"paper-bench-traditional\"\n[hvrs]\nk_h = 1.0\n";
        let r = compose(None, Some(text), &[]).expect("file preset");
        assert_eq!(r.get(Param::Kind), Some(&Value::Text("traditional".into())));
        let r = compose(
            Some("paper-bench"),
            Some(text),
            &[("k_h".into(), "2".into())],
        )
        .expect("caller preset");
        assert_eq!(r.get(Param::Kind), Some(&Value::Text("hvrs".into())));
        assert_eq!(r.real(Param::KH), Some(2.0));
        assert!(preset("nope").is_err());
    }
}
