//! `hvrs dyno`: the damper rig of Section 5.4, with and without HVRS, optional gear backlash;
//! force–displacement and force–velocity loops (CSV and SVG) and the peak inertial force.

use std::io::Write;
use std::path::{Path, PathBuf};

use hvrs_integrator::dyno::{run as run_rig, DynoLoop, DynoSpec};
use hvrs_model::config::{Config, ControlLaw};

use crate::atomic::{check_output, AtomicFile};
use crate::settings::ConfigArgs;
use crate::svg::{line_plot, Axis, Series};
use crate::CliError;

/// Arguments of `hvrs dyno`.
#[derive(Debug, clap::Args)]
pub struct DynoArgs {
    #[command(flatten)]
    /// Absorber and HVRS parameters come from this configuration.
    pub cfg: ConfigArgs,
    /// Displacement amplitude at the lower end, m.
    #[arg(long, default_value_t = 0.05)]
    pub amplitude: f64,
    /// Frequency, Hz.
    #[arg(long, default_value_t = 1.0)]
    pub frequency: f64,
    /// Total dead band of the rack and pinion, m.
    #[arg(long, default_value_t = 0.0)]
    pub backlash: f64,
    /// Load resistor disconnected (c_s = 0: inertial force only, as for Fig. 13).
    #[arg(long)]
    pub open_circuit: bool,
    /// Loops as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write FIG-displacement.svg and FIG-velocity.svg.
    #[arg(long)]
    pub figure: Option<PathBuf>,
}

/// The two rig runs (without, with HVRS) of a configuration; a rig that cannot run it (a mass
/// too light to step through a cycle with backlash) is an input error naming the mass.
pub fn loops(
    cfg: &Config,
    amplitude: f64,
    frequency: f64,
    backlash: f64,
    open: bool,
) -> Result<(DynoLoop, DynoLoop), CliError> {
    let base = DynoSpec {
        c_s: if open { 0.0 } else { cfg.absorber.c_s() },
        m_r: cfg.absorber.m_r,
        hvrs: None,
        amplitude,
        frequency,
        backlash,
        contact_stiffness: 1e8,
        dt: (1.0 / frequency / 20_000.0).min(2e-5),
        settle_cycles: 3,
    };
    let h = &cfg.hvrs;
    let rig = |spec: &DynoSpec| run_rig(spec).map_err(|e| CliError::input(e.to_string()));
    Ok((
        rig(&base)?,
        rig(&DynoSpec {
            hvrs: Some((h.m_h, h.k_h, h.c_h)),
            ..base
        })?,
    ))
}

/// Force–displacement and force–velocity loop figures.
pub fn figures(title: &str, trad: &DynoLoop, hvrs: &DynoLoop) -> (String, String) {
    let series = |x: &dyn Fn(&DynoLoop) -> &Vec<f64>| {
        vec![
            Series {
                name: "without HVRS".into(),
                points: x(trad)
                    .iter()
                    .copied()
                    .zip(trad.force.iter().copied())
                    .collect(),
                scatter: false,
            },
            Series {
                name: "with HVRS".into(),
                points: x(hvrs)
                    .iter()
                    .copied()
                    .zip(hvrs.force.iter().copied())
                    .collect(),
                scatter: false,
            },
        ]
    };
    let y = Axis {
        label: "damper force (N)".into(),
        log: false,
    };
    (
        line_plot(
            &format!("{title}: force–displacement"),
            &Axis {
                label: "displacement (m)".into(),
                log: false,
            },
            &y,
            &series(&|l| &l.displacement),
            &[],
        ),
        line_plot(
            &format!("{title}: force–velocity"),
            &Axis {
                label: "velocity (m/s)".into(),
                log: false,
            },
            &y,
            &series(&|l| &l.velocity),
            &[],
        ),
    )
}

/// What the header says of a semi-active law: the rig holds the passive setting, since the law
/// switches on the vehicle's velocities, which a rig has not (empty for a passive damper).
fn semi_active_note(cfg: &Config) -> String {
    match cfg.control.law {
        ControlLaw::Passive => String::new(),
        law => format!(
            " (the passive setting: '{}' switches on the vehicle's velocities, which the rig has not)",
            law.word()
        ),
    }
}

/// What the rig uses of a configuration: the absorber and the HVRS node's mass, spring and
/// damper, nothing else; with the load resistor disconnected, not the absorber's damping.
fn check_used(cfg: &ConfigArgs, open_circuit: bool) -> Result<(), CliError> {
    use hvrs_model::params::Section;
    use hvrs_model::Param as P;
    cfg.refuse_unused(
        "dyno",
        "the rig drives the absorber (and the HVRS node) directly, with its own fixed-step RK4 over settled cycles",
        |s| matches!(s, Section::Absorber | Section::Hvrs),
    )?;
    cfg.refuse_set("dyno", |p| match p {
        P::LH | P::EndStop | P::KStop | P::CStop | P::InertanceSplit => {
            Some("the rig drives the HVRS node through m_h, k_h and c_h alone: no stroke limit, end stops or inertance split")
        }
        P::DU | P::RD | P::CS | P::RR | P::KE | P::KT | P::RM if open_circuit => {
            Some("--open-circuit disconnects the load resistor: c_s = 0")
        }
        _ => None,
    })
}

/// Largest rig displacement amplitude, m, and frequency, Hz.
const MAX_AMPLITUDE: f64 = 1.0;
const MAX_FREQUENCY: f64 = 1000.0;
/// Lowest rig frequency, Hz: the rig records a cycle every 20 µs at most, so a cycle of 1/f
/// holds 50 000/f samples in memory (0.05 Hz: 10⁶ samples, 40 MB).
const MIN_FREQUENCY: f64 = 0.05;

/// Runs the command.
pub fn run(args: &DynoArgs) -> Result<(), CliError> {
    if !(args.amplitude > 0.0 && args.amplitude <= MAX_AMPLITUDE) {
        return Err(CliError::input(format!(
            "--amplitude = {} is out of range: must be in (0, {}] m",
            hvrs_model::fmt::num(args.amplitude),
            hvrs_model::fmt::num(MAX_AMPLITUDE)
        )));
    }
    if !(MIN_FREQUENCY..=MAX_FREQUENCY).contains(&args.frequency) {
        return Err(CliError::input(format!(
            "--frequency = {} is out of range: must be in [{}, {}] Hz",
            hvrs_model::fmt::num(args.frequency),
            hvrs_model::fmt::num(MIN_FREQUENCY),
            hvrs_model::fmt::num(MAX_FREQUENCY)
        )));
    }
    if !(args.backlash >= 0.0 && args.backlash < args.amplitude) {
        return Err(CliError::input(format!(
            "--backlash = {} is out of range: 0 ≤ backlash < amplitude = {} m",
            hvrs_model::fmt::num(args.backlash),
            hvrs_model::fmt::num(args.amplitude)
        )));
    }
    check_used(&args.cfg, args.open_circuit)?;
    // The rig runs without and with the HVRS node, on the passive setting whatever the law.
    let cfg = args.cfg.config_reading(|raw, cfg, p| {
        use hvrs_model::Param as P;
        match p {
            P::DU | P::RD | P::CS | P::MH | P::KH | P::CH => None,
            _ => hvrs_model::uses::ignored(raw, cfg, p),
        }
    })?;
    let reads = args.cfg.reads(&cfg);
    if let Some(out) = &args.out {
        check_output(out, &reads, &["csv"])?;
    }
    if let Some(prefix) = &args.figure {
        for kind in ["displacement", "velocity"] {
            let p = PathBuf::from(format!("{}-{kind}.svg", prefix.display()));
            check_output(&p, &reads, &["svg"])?;
        }
    }
    let (t, h) = loops(
        &cfg,
        args.amplitude,
        args.frequency,
        args.backlash,
        args.open_circuit,
    )?;
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "dyno {} Hz × {} mm, c_s = {} N·s/m{}, m_r = {} kg, backlash {} mm",
        args.frequency,
        args.amplitude * 1e3,
        hvrs_model::fmt::significant(
            if args.open_circuit {
                0.0
            } else {
                cfg.absorber.c_s()
            },
            5
        ),
        semi_active_note(&cfg),
        hvrs_model::fmt::significant(cfg.absorber.m_r, 4),
        args.backlash * 1e3
    );
    for (name, l) in [("without HVRS", &t), ("with HVRS", &h)] {
        let settled = match l.cycles {
            0 => "settled exactly".to_string(),
            n => format!("settled after {n} cycles"),
        };
        let _ = writeln!(
            o,
            "  {name:<14} peak force {:>9.1} N   peak inertial force {:>9.1} N   ({settled})",
            l.peak_force(),
            l.peak_inertial()
        );
    }
    if let Some(out) = &args.out {
        let mut csv = csv::Writer::from_writer(Vec::new());
        let e = |e: csv::Error| CliError::internal(e.to_string());
        csv.write_record([
            "t",
            "displacement",
            "velocity",
            "force_without",
            "force_with",
            "inertial_without",
            "inertial_with",
        ])
        .map_err(e)?;
        if t.t != h.t {
            return Err(CliError::internal(
                "the rig's two runs were recorded on different time grids",
            ));
        }
        for k in 0..t.t.len() {
            let row = [
                t.t[k],
                t.displacement[k],
                t.velocity[k],
                t.force[k],
                h.force[k],
                t.inertial_force[k],
                h.inertial_force[k],
            ];
            csv.write_record(row.iter().map(|v| format!("{v}")))
                .map_err(e)?;
        }
        let bytes = csv
            .into_inner()
            .map_err(|x| CliError::internal(x.to_string()))?;
        AtomicFile::write(out, &bytes)?;
        let _ = writeln!(o, "  loops written to {}", out.display());
    }
    if let Some(prefix) = &args.figure {
        let (fd, fv) = figures(
            &format!("{} Hz × {} mm", args.frequency, args.amplitude * 1e3),
            &t,
            &h,
        );
        let p = prefix.display().to_string();
        AtomicFile::write(Path::new(&format!("{p}-displacement.svg")), fd.as_bytes())?;
        AtomicFile::write(Path::new(&format!("{p}-velocity.svg")), fv.as_bytes())?;
        let _ = writeln!(
            o,
            "  figures written to {p}-displacement.svg, {p}-velocity.svg"
        );
    }
    Ok(())
}
