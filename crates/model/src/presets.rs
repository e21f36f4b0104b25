//! The paper's parameter sets, built in by name (SPEC §3), so `--preset paper-bench` needs no file.

use crate::error::ModelError;
use crate::raw::RawConfig;

/// Names of the built-in presets with a one-line description each.
pub const PRESETS: &[(&str, &str)] = &[
    (
        "paper-bench",
        "Table 5 bench set with Tables 1 and 4: HVRS, R_d = 60 Ω → c_s = 1274.7 N·s/m (Eq. 26), m_r = 58.78 kg (Eq. 3), L_h = 10 mm rigid stop, class C at 60 km/h, unit-intensity noise",
    ),
    ("paper-bench-traditional", "paper-bench without HVRS (Eq. 4), the paper's 'without HVRS' column"),
    (
        "paper-bench-skyhook",
        "paper-bench with the Eq. 27 skyhook through the PWM duty (c_sky = 2500 N·s/m, 1000 levels, 1 ms)",
    ),
    (
        "paper-ratios",
        "Tables 2–3 ratios on m_s = 312.5 kg, k_s = 20 kN/m: ξ = 0.25 → c_s = 1250 N·s/m, c_h = χ ε c_s = 268.75",
    ),
];

const PAPER_BENCH: &str = r#"
kind = "hvrs"
[vehicle]
m_s = 312.5
m_u = 43.5
k_s = 20000.0
k_u = 180000.0
c_u = 54.8          # ε c_s = 0.043 × 1274.7
[absorber]
j_m = 0.000136
j_r = 0.00005
j_g = 0.00013
i_r = 16.0
r_g = 0.0285
k_e = 0.057
k_t = 0.454
r_m = 1.1
r_r = 20.0
r_d = 60.0
[hvrs]
m_h = 0.261         # ς m_u = 0.006 × 43.5
k_h = 30000.0
c_h = 268.0
l_h = 0.01          # u_h L_s = 0.1 × 100 mm
inertance_split = 0.0
end_stop = "rigid"
k_stop = 2.0e6
c_stop = 200.0
[road]
kind = "iso-filtered"
class = "C"
speed_kmh = 60.0
intensity = "unit"
n00 = 0.011
seed = 1
[control]
law = "passive"
c_sky = 2500.0
c_ground = 2500.0
hybrid_weight = 0.5
duty_min = 0.0
duty_max = 1.0
pwm_levels = 1000
[sim]
dt = 0.001
t_end = 20.0
t_warmup = 0.0
method = "exact"
"#;

/// Returns the raw configuration of a named preset.
pub fn preset(name: &str) -> Result<RawConfig, ModelError> {
    let base = || RawConfig::from_toml(PAPER_BENCH);
    let mut raw = match name {
        "paper-bench" => base()?,
        "paper-bench-traditional" => {
            let mut r = base()?;
            r.kind = Some(crate::raw::Kind::Traditional);
            r
        }
        "paper-bench-skyhook" => {
            let mut r = base()?;
            r.set_str("control.law", "skyhook")?;
            r
        }
        "paper-ratios" => {
            let mut r = base()?;
            let m_s: f64 = 312.5;
            let k_s = 20000.0;
            let c_s = 2.0 * 0.25 * (k_s * m_s).sqrt();
            let m_u = 0.14 * m_s;
            let c_u = 0.043 * c_s;
            r.set_f64("m_u", m_u)?;
            r.set_f64("k_u", 9.0 * k_s)?;
            r.set_f64("c_u", c_u)?;
            r.set_f64("c_s", c_s)?;
            r.set_f64("m_r", 1.35 * m_u)?;
            r.set_f64("k_h", 1.5 * k_s)?;
            r.set_f64("c_h", 5.0 * c_u)?;
            r.set_f64("m_h", 0.006 * m_u)?;
            r
        }
        _ => {
            return Err(ModelError::range(
                "preset",
                format!("'{name}'"),
                &format!(
                    "one of {}",
                    PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                ),
            ))
        }
    };
    raw.preset = None;
    Ok(raw)
}
