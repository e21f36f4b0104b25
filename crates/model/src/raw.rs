//! The configuration as a user writes it: every parameter optional, so that a file can start
//! from a preset and override only what differs. Read from and written to TOML through the
//! parameter table ([`crate::params::TABLE`]); validated once into [`crate::Config`].

use std::borrow::Cow;
use std::fmt;

use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::ModelError;
use crate::params::{Kind, Param, ParamDef, Section, TABLE};

/// A parameter's value as given, not yet validated against its range.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real number (SI; `inf` allowed where the parameter's range says so).
    Real(f64),
    /// A whole number.
    Whole(u64),
    /// A word of the parameter's list (borrowed from it: copying a configuration allocates
    /// nothing for its words), or a file path.
    Text(Cow<'static, str>),
    /// true or false.
    Flag(bool),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{}", crate::fmt::num(*v)),
            Value::Whole(v) => write!(f, "{v}"),
            Value::Text(s) => write!(f, "{s}"),
            Value::Flag(b) => write!(f, "{b}"),
        }
    }
}

/// Sections a configuration file always has (written even when empty, so that the text of a
/// sweep spec, and with it its hash, stays what earlier versions wrote).
const ALWAYS_WRITTEN: [Section; 6] = [
    Section::Vehicle,
    Section::Absorber,
    Section::Hvrs,
    Section::Road,
    Section::Control,
    Section::Sim,
];

/// A whole configuration as read from TOML, `--set` or Python keywords.
#[derive(Debug, Clone, PartialEq)]
pub struct RawConfig {
    /// Start from this built-in preset, then apply the given values.
    pub preset: Option<String>,
    /// One slot per parameter of [`TABLE`], in its order (fixed size: a copy is one block).
    values: [Option<Value>; Param::COUNT],
}

impl Default for RawConfig {
    fn default() -> Self {
        RawConfig {
            preset: None,
            values: [const { None }; Param::COUNT],
        }
    }
}

impl RawConfig {
    /// Parses TOML text; unknown keys and wrong types are refused naming the key, with the
    /// parser's line and caret.
    pub fn from_toml(text: &str) -> Result<Self, ModelError> {
        toml::from_str(text).map_err(|e| toml_error(text, &e))
    }

    /// Serialises back to TOML (a sweep's baseline, a run's provenance).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The value given for a parameter.
    pub fn get(&self, p: Param) -> Option<&Value> {
        self.values[p as usize].as_ref()
    }

    /// A real-valued parameter, if given.
    pub fn real(&self, p: Param) -> Option<f64> {
        match self.get(p) {
            Some(Value::Real(v)) => Some(*v),
            _ => None,
        }
    }

    /// Sets a parameter; setting one of a group (d_u, r_d, c_s) clears the others, since they
    /// are alternative ways to give one quantity.
    pub fn set(&mut self, p: Param, v: Value) {
        if let Some(g) = p.def().group {
            for q in Param::group(g) {
                self.values[q as usize] = None;
            }
        }
        self.values[p as usize] = Some(v);
    }

    /// The parameters given a value, in table order.
    pub fn given(&self) -> impl Iterator<Item = Param> + '_ {
        Param::all().filter(|p| self.get(*p).is_some())
    }

    /// What a user gives on top of a preset: the parameters set when this names one; none for
    /// a whole configuration (one that names no preset, such as a written-out one, may hold
    /// what its settings do not read).
    pub fn given_over_preset(&self) -> Vec<Param> {
        match self.preset {
            Some(_) => self.given().collect(),
            None => Vec::new(),
        }
    }

    /// Forgets a parameter's value.
    pub fn clear(&mut self, p: Param) {
        self.values[p as usize] = None;
    }

    /// Resolves a short (`k_h`) or dotted (`hvrs.k_h`) parameter name.
    pub fn resolve_key(key: &str) -> Result<Param, ModelError> {
        Param::lookup(key.trim()).ok_or_else(|| ModelError::UnknownParameter {
            key: key.to_string(),
            known: crate::params::known_names(),
        })
    }

    /// Sets a real-valued parameter by name, e.g. `set_f64("k_h", 40000.0)`.
    pub fn set_f64(&mut self, key: &str, value: f64) -> Result<(), ModelError> {
        let p = Self::resolve_key(key)?;
        match p.def().kind {
            Kind::Real(_) => {
                self.set(p, Value::Real(value));
                Ok(())
            }
            _ => self.set_str(key, &crate::fmt::num(value)),
        }
    }

    /// Sets any parameter from its text form (`--set k_h=40000`, `--set road.class=D`).
    pub fn set_str(&mut self, key: &str, text: &str) -> Result<(), ModelError> {
        let p = Self::resolve_key(key)?;
        let v = parse_text(p.def(), text.trim())?;
        self.set(p, v);
        Ok(())
    }

    /// Reads a real-valued parameter by name (None when unset or not real-valued).
    pub fn get_f64(&self, key: &str) -> Option<f64> {
        self.real(Param::lookup(key)?)
    }

    /// Fills every parameter `self` leaves empty from `base` (a preset): `self` wins, and a
    /// group member given in `self` replaces the whole group of `base`.
    pub fn over(self, base: &RawConfig) -> RawConfig {
        let mut out = base.clone();
        out.preset = self.preset.clone();
        // A group given here replaces the base's group as a whole; two members given here
        // both stay, for validation to refuse.
        for d in TABLE.iter().filter(|d| self.get(d.id).is_some()) {
            if let Some(g) = d.group {
                for q in Param::group(g) {
                    out.values[q as usize] = None;
                }
            }
        }
        for (i, v) in self.values.into_iter().enumerate() {
            if v.is_some() {
                out.values[i] = v;
            }
        }
        out
    }

    /// The parameters of a section that are set, in table order.
    fn section(&self, s: Section) -> impl Iterator<Item = (&'static ParamDef, &Value)> {
        TABLE
            .iter()
            .filter(move |d| d.section == s)
            .filter_map(|d| self.get(d.id).map(|v| (d, v)))
    }
}

/// A TOML error as a [`ModelError::Toml`]: the parser's message on the first line with the
/// line and column, then the source line with a caret under the place.
pub fn toml_error(text: &str, e: &toml::de::Error) -> ModelError {
    let message = e.message().trim().replace('\n', " ");
    let Some(span) = e.span() else {
        return ModelError::Toml {
            message,
            excerpt: String::new(),
        };
    };
    let start = span.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line_no = text[..start].matches('\n').count() + 1;
    let col = text[line_start..start].chars().count() + 1;
    let source = &text[line_start..line_end];
    let width = text[start..span.end.clamp(start, line_end)]
        .chars()
        .count()
        .max(1);
    let gutter = line_no.to_string().len();
    ModelError::Toml {
        message: format!("{message} (line {line_no}, column {col})"),
        excerpt: format!(
            "{:gutter$} |\n{line_no} | {source}\n{:gutter$} | {}{}",
            "",
            "",
            " ".repeat(col - 1),
            "^".repeat(width)
        ),
    }
}

/// Parses the text form of a parameter's value by its kind; the message names the field.
pub fn parse_text(d: &ParamDef, text: &str) -> Result<Value, ModelError> {
    let bad = |what: &str| ModelError::Value {
        field: d.dotted(),
        value: text.to_string(),
        expected: what.to_string(),
    };
    Ok(match d.kind {
        Kind::Real(_) => Value::Real(parse_real(text).ok_or_else(|| bad("a number"))?),
        Kind::Count { min, max } => Value::Whole(
            text.parse()
                .map_err(|_| bad(&format!("a whole number in {min}..={max}")))?,
        ),
        Kind::Seed => Value::Whole(text.parse().map_err(|_| bad("a whole number ≥ 0"))?),
        Kind::Word(words) => Value::Text(Cow::Borrowed(
            words
                .iter()
                .find(|w| w.eq_ignore_ascii_case(text))
                .ok_or_else(|| bad(&format!("one of {}", words.join(", "))))?,
        )),
        Kind::Flag => Value::Flag(text.parse().map_err(|_| bad("true or false"))?),
        Kind::Path | Kind::Text(_) => Value::Text(Cow::Owned(text.to_string())),
    })
}

/// Parses a real number, accepting `inf` and `infinity` for an unbounded stroke.
pub fn parse_real(s: &str) -> Option<f64> {
    let t = s.trim();
    match t.to_ascii_lowercase().as_str() {
        "inf" | "+inf" | "infinity" => Some(f64::INFINITY),
        _ => t.parse::<f64>().ok(),
    }
}

impl Serialize for Value {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Value::Real(v) => s.serialize_f64(*v),
            Value::Whole(v) => s.serialize_u64(*v),
            Value::Text(t) => s.serialize_str(t),
            Value::Flag(b) => s.serialize_bool(*b),
        }
    }
}

/// The set parameters of one section, as a TOML table.
struct SectionView<'a>(&'a RawConfig, Section);

impl Serialize for SectionView<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        for (d, v) in self.0.section(self.1) {
            m.serialize_entry(d.name, v)?;
        }
        m.end()
    }
}

impl Serialize for RawConfig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        if let Some(p) = &self.preset {
            m.serialize_entry("preset", p)?;
        }
        for (d, v) in self.section(Section::Top) {
            m.serialize_entry(d.name, v)?;
        }
        for sec in Section::ALL.into_iter().skip(1) {
            if ALWAYS_WRITTEN.contains(&sec) || self.section(sec).next().is_some() {
                m.serialize_entry(sec.name(), &SectionView(self, sec))?;
            }
        }
        m.end()
    }
}

/// A key of a configuration table: the preset, a section, or a parameter.
enum Key {
    Preset,
    Section(Section),
    Param(Param),
}

/// Reads a key of `section`'s table, refusing unknown ones while the parser still knows where
/// the key is (so its message carries the line and a caret under the key).
struct KeySeed(Section);

impl<'de> DeserializeSeed<'de> for KeySeed {
    type Value = Key;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Key, D::Error> {
        d.deserialize_str(self)
    }
}

impl Visitor<'_> for KeySeed {
    type Value = Key;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a parameter name")
    }
    fn visit_str<E: de::Error>(self, key: &str) -> Result<Key, E> {
        let top = self.0 == Section::Top;
        if top && key == "preset" {
            return Ok(Key::Preset);
        }
        if top {
            if let Some(s) = Section::from_name(key) {
                return Ok(Key::Section(s));
            }
        }
        if let Some(d) = TABLE.iter().find(|d| d.section == self.0 && d.name == key) {
            return Ok(Key::Param(d.id));
        }
        let mut known: Vec<String> = Vec::new();
        if top {
            known.push("`preset`".into());
        }
        known.extend(
            TABLE
                .iter()
                .filter(|d| d.section == self.0)
                .map(|d| format!("`{}`", d.name)),
        );
        if top {
            known.extend(
                Section::ALL
                    .iter()
                    .skip(1)
                    .map(|s| format!("`[{}]`", s.name())),
            );
        }
        let within = if top {
            String::new()
        } else {
            format!(" in [{}]", self.0.name())
        };
        Err(E::custom(format!(
            "unknown field `{key}`{within}, expected one of {}",
            known.join(", ")
        )))
    }
}

/// Reads a parameter's value by its kind.
struct ValueSeed(Param);

impl<'de> DeserializeSeed<'de> for ValueSeed {
    type Value = Value;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl ValueSeed {
    fn wrong<E: de::Error>(&self, got: &str) -> E {
        let d = self.0.def();
        E::custom(format!(
            "{} = {got}: expected {}",
            d.dotted(),
            match d.kind {
                Kind::Real(_) => "a number".to_string(),
                Kind::Path => "a file path in quotes".to_string(),
                Kind::Text(what) => format!("{what} in quotes"),
                k => k.describe(),
            }
        ))
    }
}

impl Visitor<'_> for ValueSeed {
    type Value = Value;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0.def().kind.describe())
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Value, E> {
        match self.0.def().kind {
            Kind::Real(_) => Ok(Value::Real(v)),
            _ => Err(self.wrong(&crate::fmt::num(v))),
        }
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Value, E> {
        match self.0.def().kind {
            Kind::Real(_) => Ok(Value::Real(v as f64)),
            Kind::Count { .. } | Kind::Seed if v >= 0 => Ok(Value::Whole(v as u64)),
            _ => Err(self.wrong(&v.to_string())),
        }
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Value, E> {
        match self.0.def().kind {
            Kind::Real(_) => Ok(Value::Real(v as f64)),
            Kind::Count { .. } | Kind::Seed => Ok(Value::Whole(v)),
            _ => Err(self.wrong(&v.to_string())),
        }
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Value, E> {
        match self.0.def().kind {
            Kind::Flag => Ok(Value::Flag(v)),
            _ => Err(self.wrong(&v.to_string())),
        }
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Value, E> {
        let d = self.0.def();
        match d.kind {
            Kind::Word(_) | Kind::Path | Kind::Text(_) => {
                parse_text(d, v).map_err(|e| E::custom(e.to_string()))
            }
            _ => Err(self.wrong(&format!("\"{v}\""))),
        }
    }
}

/// Reads a configuration table (the file's top level, or a sweep's `[baseline]`) or one of its
/// sections into `raw`.
struct TableSeed<'a> {
    section: Section,
    raw: &'a mut RawConfig,
}

impl<'de> DeserializeSeed<'de> for TableSeed<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for TableSeed<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.section {
            Section::Top => f.write_str("a configuration table"),
            s => write!(f, "the table [{}]", s.name()),
        }
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key_seed(KeySeed(self.section))? {
            match key {
                Key::Preset => self.raw.preset = Some(map.next_value::<String>()?),
                Key::Section(s) => map.next_value_seed(TableSeed {
                    section: s,
                    raw: self.raw,
                })?,
                Key::Param(p) => {
                    let v = map.next_value_seed(ValueSeed(p))?;
                    self.raw.values[p as usize] = Some(v);
                }
            }
        }
        Ok(())
    }
}

impl<'de> Deserialize<'de> for RawConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut raw = RawConfig::default();
        TableSeed {
            section: Section::Top,
            raw: &mut raw,
        }
        .deserialize(d)?;
        Ok(raw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_reads_every_kind_of_value_and_writes_it_back() {
        let text = "preset = \"paper-bench\"\nkind = \"traditional\"\n[hvrs]\nk_h = 40000\nl_h = inf\nend_stop = \"Compliant\"\n[road]\nseed = 7\nclass = \"d\"\nfile = \"a.csv\"\n[sim]\nenergy_audit = true\n";
        let raw = RawConfig::from_toml(text).expect("valid");
        assert_eq!(raw.preset.as_deref(), Some("paper-bench"));
        assert_eq!(raw.real(Param::KH), Some(40000.0));
        assert_eq!(raw.real(Param::LH), Some(f64::INFINITY));
        assert_eq!(
            raw.get(Param::EndStop),
            Some(&Value::Text("compliant".into()))
        );
        assert_eq!(raw.get(Param::Class), Some(&Value::Text("D".into())));
        assert_eq!(raw.get(Param::Seed), Some(&Value::Whole(7)));
        assert_eq!(raw.get(Param::EnergyAudit), Some(&Value::Flag(true)));
        let back = RawConfig::from_toml(&raw.to_toml()).expect("round trip");
        assert_eq!(back, raw);
    }

    #[test]
    fn unknown_keys_and_wrong_types_name_the_key_with_its_line() {
        let e = RawConfig::from_toml("[vehicle]\nms = 3\n").expect_err("unknown");
        let m = e.to_string();
        assert!(
            m.contains("unknown field `ms` in [vehicle]") && m.contains("line 2"),
            "{m}"
        );
        let e = RawConfig::from_toml("[vehicle]\nm_s = \"heavy\"\n").expect_err("type");
        assert!(
            e.to_string()
                .contains("vehicle.m_s = \"heavy\": expected a number"),
            "{e}"
        );
        let e = RawConfig::from_toml("[road]\nseed = -1\n").expect_err("negative seed");
        assert!(e.to_string().contains("road.seed = -1"), "{e}");
        let e = RawConfig::from_toml("[sim]\nmethod = \"euler\"\n").expect_err("word");
        assert!(e.to_string().contains("one of exact, rk4"), "{e}");
        let e = RawConfig::from_toml("[wheel]\nm = 1\n").expect_err("section");
        assert!(e.to_string().contains("unknown field `wheel`"), "{e}");
    }

    #[test]
    fn setting_a_damping_alternative_replaces_the_others() {
        let mut raw = RawConfig::default();
        raw.set_f64("r_d", 60.0).expect("set");
        raw.set_str("absorber.d_u", "0.5").expect("set");
        assert_eq!(
            (raw.real(Param::RD), raw.real(Param::DU)),
            (None, Some(0.5))
        );
        let mut base = RawConfig::default();
        base.set_f64("r_d", 60.0).expect("set");
        let mut top = RawConfig::default();
        top.set_f64("c_s", 1000.0).expect("set");
        let merged = top.over(&base);
        assert_eq!(
            (merged.real(Param::RD), merged.real(Param::CS)),
            (None, Some(1000.0))
        );
    }

    #[test]
    fn text_values_are_checked_by_kind() {
        let mut raw = RawConfig::default();
        let e = raw.set_str("k_h", "abc").expect_err("number");
        assert_eq!(e.to_string(), "hvrs.k_h = 'abc': expected a number");
        let e = raw.set_str("method", "euler").expect_err("word");
        assert!(e.to_string().contains("sim.method = 'euler'"), "{e}");
        let e = raw.set_str("pwm_levels", "-3").expect_err("count");
        assert!(e.to_string().contains("in 1..=65536"), "{e}");
        raw.set_str("law", "SkyHook").expect("any case");
        assert_eq!(raw.get(Param::Law), Some(&Value::Text("skyhook".into())));
        raw.set_f64("seed", 3.0).expect("whole via number");
        assert_eq!(raw.get(Param::Seed), Some(&Value::Whole(3)));
    }
}
