//! `hvrs simulate`: one configuration, its metrics as a table or JSON, its time series to a file.

use std::io::Write;
use std::path::PathBuf;

use hvrs_integrator::metrics::TIME;
use hvrs_integrator::{Engine, RecordError, Recorder, Sample, METRICS};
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
    /// Keep every N-th sample in the time series of --out (default 1: every sample).
    #[arg(long)]
    pub decimate: Option<u64>,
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
    let decimate = match (args.decimate, &args.out) {
        (Some(0), _) => {
            return Err(CliError::input(
                "--decimate = 0 is out of range: must be ≥ 1",
            ))
        }
        // Without a series written, a decimation would change nothing without a word.
        (Some(n), None) => {
            return Err(CliError::input(format!(
                "--decimate = {n} thins the time series of --out, and no --out is given: add --out run.csv (or .mcap), or leave it out"
            )))
        }
        (n, _) => n.unwrap_or(1),
    };
    let cfg = cfg_args.config()?;
    if let Some(p) = &args.out {
        check_output(p, &cfg_args.reads(&cfg), &["csv", "mcap"])?;
        timeseries::check_size(p, cfg.sim.steps, decimate)?;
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
            .run(road.as_mut(), recorder, decimate)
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
        let v = json!({
            "configuration": describe(&cfg),
            "metrics": m,
            "energy_audit": report.audit.map(|a| {
                let mut j = json!(a);
                j["relative_residual"] = json!(a.relative_residual());
                j["balanced"] = json!(a.balanced());
                j
            }),
        });
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        );
        return Ok(());
    }
    let _ = writeln!(out, "{}", describe(&cfg));
    let shown: Vec<_> = METRICS
        .iter()
        .filter(|d| d.has(TIME) && !m.get(d.id).is_nan())
        .collect();
    let width = shown
        .iter()
        .map(|d| d.label.chars().count())
        .max()
        .unwrap_or(0);
    for d in shown {
        let v = m.get(d.id);
        let _ = writeln!(
            out,
            "  {:<width$} {:>12}  {}",
            d.label,
            hvrs_model::fmt::significant(v, 5),
            d.unit
        );
    }
    let band = hvrs_model::comfort::comfort_band(m.rms_body_acc_wk);
    if !band.is_empty() {
        let _ = writeln!(out, "  {:<width$} {band}", "comfort (ISO 2631-1 Annex C)");
    }
    if let Some(a) = report.audit {
        let verdict = if a.balanced() {
            format!(
                "balanced to {:.1e} of its largest term",
                a.relative_residual()
            )
        } else {
            format!(
                "NOT balanced: the residual is {:.1e} of its largest term (above {:.0e}); its terms cannot be trusted (with the exact method rounding dominates: dampers or springs too far apart; with RK4, its step error)",
                a.relative_residual(),
                hvrs_integrator::metrics::BALANCE_TOLERANCE
            )
        };
        let _ = writeln!(
            out,
            "  energy audit (J): road {:.3} = Δstored {:.3} + dissipated {:.3} + impacts {:.3} + contact {:.3} + residual {:.3e}; {verdict}",
            a.road_work, a.stored_change, a.dissipated, a.impact_loss, a.contact_loss, a.residual
        );
    }
    if let Some(p) = &args.out {
        let _ = writeln!(out, "  time series written to {}", p.display());
    }
    Ok(())
}
