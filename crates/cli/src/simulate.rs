//! `hvrs simulate`: one configuration, its metrics as a table or JSON, its time series to a file.

use std::io::Write;
use std::path::PathBuf;

use hvrs_integrator::{Engine, RecordError, Recorder, Sample};
use hvrs_model::config::Config;
use serde_json::json;

use crate::atomic::check_output;
use crate::settings::ConfigArgs;
use crate::{timeseries, CliError};

/// Arguments of `hvrs simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    /// Configuration.
    pub cfg: ConfigArgs,
    /// Print the metrics as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write the time series (.csv or .mcap).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Keep every N-th sample in the time series.
    #[arg(long, default_value_t = 1)]
    pub decimate: u64,
    /// Account every joule exactly (road work, storage, dissipation, impacts).
    #[arg(long)]
    pub energy_audit: bool,
}

/// A one-line description of the configuration.
pub fn describe(cfg: &Config) -> String {
    cfg.describe()
}

/// Runs the command.
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let mut cfg_args = args.cfg.clone();
    if args.energy_audit {
        cfg_args.sets.push("energy_audit=true".into());
    }
    if args.decimate == 0 {
        return Err(CliError::input(
            "--decimate = 0 is out of range: must be ≥ 1",
        ));
    }
    let (_, cfg) = cfg_args.config()?;
    if let Some(p) = &args.out {
        check_output(p, &cfg_args.reads(&cfg), &["csv", "mcap"])?;
    }
    let mut engine = Engine::new(&cfg)?;
    let mut road = hvrs_model::road::source(&cfg.road, cfg.sim.dt, cfg.sim.steps)?;
    let mut writer = match &args.out {
        Some(p) => Some(timeseries::open(p, cfg.vehicle.static_wheel_load())?),
        None => None,
    };
    let report = {
        let mut rec = |s: &Sample| -> Result<(), RecordError> {
            match writer.as_mut() {
                Some(w) => w.write(s),
                None => Ok(()),
            }
        };
        let recorder: Option<Recorder<'_>> = if args.out.is_some() {
            Some(&mut rec)
        } else {
            None
        };
        engine
            .run(road.as_mut(), recorder, args.decimate)
            .map_err(|e| match (e, &args.out) {
                (hvrs_integrator::SimError::Record(w), Some(p)) => {
                    CliError::input(format!("cannot write {}: {w}", p.display()))
                }
                (e, _) => e.into(),
            })?
    };
    if let Some(w) = writer {
        w.finish()?;
    }
    let m = &report.metrics;
    let mut out = std::io::stdout().lock();
    if args.json {
        let v =
            json!({ "configuration": describe(&cfg), "metrics": m, "energy_audit": report.audit });
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        );
        return Ok(());
    }
    let rows: Vec<(&str, String, &str)> = vec![
        (
            "σ body acceleration z̈_s",
            format!("{:.4}", m.rms_body_acc),
            "m/s²",
        ),
        (
            "σ relative dynamic load F_d/G_j",
            format!("{:.4}", m.rms_rel_dynamic_load),
            "–",
        ),
        (
            "σ suspension deflection s_d",
            format!("{:.5}", m.rms_suspension_deflection),
            "m",
        ),
        (
            "σ inertial force F_r",
            format!("{:.1}", m.rms_inertial_force),
            "N",
        ),
        (
            "peak inertial force |F_r|",
            format!("{:.1}", m.peak_inertial_force),
            "N",
        ),
        (
            "σ damper velocity",
            format!("{:.4}", m.rms_damper_velocity),
            "m/s",
        ),
        (
            "σ HVRS deformation",
            format!("{:.5}", m.rms_hvrs_deflection),
            "m",
        ),
        (
            "time at stroke limit",
            format!("{:.2}", 100.0 * m.stop_time_fraction),
            "%",
        ),
        ("impacts", format!("{}", m.impacts), "–"),
        ("impact impulse", format!("{:.2}", m.impact_impulse), "N·s"),
        ("impact energy loss", format!("{:.1}", m.impact_energy), "J"),
        ("mean electrical power", format!("{:.2}", m.mean_power), "W"),
        (
            "  recoverable (R_d)",
            format!("{:.2}", m.mean_recoverable_power),
            "W",
        ),
        (
            "  winding loss (R_m)",
            format!("{:.2}", m.mean_winding_loss),
            "W",
        ),
        (
            "recoverable energy",
            format!("{:.1}", m.recoverable_energy),
            "J",
        ),
        ("mean duty", format!("{:.3}", m.duty_mean), "–"),
        (
            "duty std / switches",
            format!("{:.3} / {}", m.duty_std, m.duty_switches),
            "–",
        ),
    ];
    let _ = writeln!(out, "{}", describe(&cfg));
    for (name, value, unit) in rows {
        let _ = writeln!(out, "  {name:<34} {value:>12}  {unit}");
    }
    if let Some(a) = report.audit {
        let _ = writeln!(
            out,
            "  energy audit (J): road {:.3} = Δstored {:.3} + dissipated {:.3} + impacts {:.3} + residual {:.3e}",
            a.road_work, a.stored_change, a.dissipated, a.impact_loss, a.residual
        );
    }
    if let Some(p) = &args.out {
        let _ = writeln!(out, "  time series written to {}", p.display());
    }
    Ok(())
}
