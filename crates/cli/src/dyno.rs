//! `hvrs dyno`: the damper rig of Section 5.4, with and without HVRS, optional gear backlash;
//! force–displacement and force–velocity loops (CSV and SVG) and the peak inertial force.

use std::io::Write;
use std::path::{Path, PathBuf};

use hvrs_integrator::dyno::{run as run_rig, DynoLoop, DynoSpec};
use hvrs_model::config::Config;

use crate::atomic::AtomicFile;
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

/// The two rig runs (without, with HVRS) of a configuration.
pub fn loops(
    cfg: &Config,
    amplitude: f64,
    frequency: f64,
    backlash: f64,
    open: bool,
) -> (DynoLoop, DynoLoop) {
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
    (
        run_rig(&base),
        run_rig(&DynoSpec {
            hvrs: Some((h.m_h, h.k_h, h.c_h)),
            ..base
        }),
    )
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

fn write(path: &Path, text: &str) -> Result<(), CliError> {
    let mut f = AtomicFile::create(path).map_err(CliError::input)?;
    f.writer()
        .write_all(text.as_bytes())
        .map_err(|e| CliError::input(format!("cannot write {}: {e}", path.display())))?;
    f.commit().map_err(CliError::input)
}

/// Runs the command.
pub fn run(args: &DynoArgs) -> Result<(), CliError> {
    for (name, v, lo) in [
        ("--amplitude", args.amplitude, 0.0),
        ("--frequency", args.frequency, 0.0),
    ] {
        if !(v > lo && v.is_finite() && v <= 1e3) {
            return Err(CliError::input(format!(
                "{name} = {v} is out of range: must be > 0"
            )));
        }
    }
    if !(args.backlash >= 0.0 && args.backlash < args.amplitude) {
        return Err(CliError::input(format!(
            "--backlash = {} is out of range: 0 ≤ backlash < amplitude",
            args.backlash
        )));
    }
    let (_, cfg) = args.cfg.config()?;
    let (t, h) = loops(
        &cfg,
        args.amplitude,
        args.frequency,
        args.backlash,
        args.open_circuit,
    );
    if !(t.peak_force().is_finite() && h.peak_force().is_finite()) {
        return Err(CliError::input(
            "the rig run did not stay finite; lower the backlash contact stiffness".into(),
        ));
    }
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "dyno {} Hz × {} mm, c_s = {:.1} N·s/m, m_r = {:.2} kg, backlash {} mm",
        args.frequency,
        args.amplitude * 1e3,
        if args.open_circuit {
            0.0
        } else {
            cfg.absorber.c_s()
        },
        cfg.absorber.m_r,
        args.backlash * 1e3
    );
    for (name, l) in [("without HVRS", &t), ("with HVRS", &h)] {
        let _ = writeln!(
            o,
            "  {name:<14} peak force {:>9.1} N   peak inertial force {:>9.1} N",
            l.peak_force(),
            l.peak_inertial()
        );
    }
    if let Some(out) = &args.out {
        let mut text = String::from(
            "t,displacement,velocity,force_without,force_with,inertial_without,inertial_with\n",
        );
        for k in 0..t.t.len() {
            text.push_str(&format!(
                "{},{},{},{},{},{},{}\n",
                t.t[k],
                t.displacement[k],
                t.velocity[k],
                t.force[k],
                h.force[k],
                t.inertial_force[k],
                h.inertial_force[k]
            ));
        }
        write(out, &text)?;
        let _ = writeln!(o, "  loops written to {}", out.display());
    }
    if let Some(prefix) = &args.figure {
        let (fd, fv) = figures(
            &format!("{} Hz × {} mm", args.frequency, args.amplitude * 1e3),
            &t,
            &h,
        );
        let p = prefix.display().to_string();
        write(Path::new(&format!("{p}-displacement.svg")), &fd)?;
        write(Path::new(&format!("{p}-velocity.svg")), &fv)?;
        let _ = writeln!(
            o,
            "  figures written to {p}-displacement.svg, {p}-velocity.svg"
        );
    }
    Ok(())
}
