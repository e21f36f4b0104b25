//! `hvrs freq`: frequency responses relative to road velocity of one configuration (free and
//! stroke-limited, beside the traditional layout) or of every configuration of a sweep.

use std::io::Write;
use std::path::PathBuf;

use hvrs_integrator::freq::{
    crossings, log_grid, peaks, response, stroke_limited, Response, CHANNELS,
};
use hvrs_model::config::Kind;

use crate::atomic::AtomicFile;
use crate::settings::{read_toml_file, ConfigArgs};
use crate::CliError;

/// Arguments of `hvrs freq`.
#[derive(Debug, clap::Args)]
pub struct FreqArgs {
    #[command(flatten)]
    /// Configuration.
    pub cfg: ConfigArgs,
    /// Responses of every configuration of this sweep spec instead (long format).
    #[arg(long)]
    pub sweep: Option<String>,
    /// Lowest frequency, Hz.
    #[arg(long, default_value_t = 0.1)]
    pub f_min: f64,
    /// Highest frequency, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub f_max: f64,
    /// Points on the log grid.
    #[arg(long, default_value_t = 400)]
    pub points: usize,
    /// Suspension stroke L_s for P(H), m.
    #[arg(long, default_value_t = 0.1)]
    pub l_s: f64,
    /// Output CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn write_line(f: &mut AtomicFile, line: &str) -> Result<(), CliError> {
    writeln!(f.writer(), "{line}").map_err(|e| CliError::input(format!("cannot write: {e}")))
}

/// Runs the command.
pub fn run(args: &FreqArgs) -> Result<(), CliError> {
    if !(args.f_min > 0.0 && args.f_max > args.f_min && args.f_max.is_finite()) {
        return Err(CliError::input(format!(
            "--f-min = {} / --f-max = {} out of range: need 0 < f_min < f_max",
            args.f_min, args.f_max
        )));
    }
    if !(2..=1_000_000).contains(&args.points) {
        return Err(CliError::input(format!(
            "--points = {} is out of range: 2..=1000000",
            args.points
        )));
    }
    if !(args.l_s > 0.0 && args.l_s.is_finite()) {
        return Err(CliError::input(format!(
            "--l-s = {} is out of range: must be > 0",
            args.l_s
        )));
    }
    let f = log_grid(args.f_min, args.f_max, args.points);
    let names: Vec<&str> = CHANNELS.iter().map(|c| c.0).collect();
    if let Some(spec) = &args.sweep {
        let sweep = hvrs_sweep::Sweep::from_toml(&read_toml_file(spec)?)
            .map_err(|e| CliError::input(format!("{spec}: {e}")))?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("freq.csv"));
        let mut file = AtomicFile::create(&out).map_err(CliError::input)?;
        write_line(&mut file, &format!("index,freq_hz,{},p_h", names.join(",")))?;
        for i in 0..sweep.count {
            let Ok(cfg) = sweep.config_at(i) else {
                continue;
            };
            let (r, p) = stroke_limited(&cfg, &f, args.l_s);
            for k in 0..f.len() {
                let vals: Vec<String> = r.mag.iter().map(|m| format!("{}", m[k])).collect();
                write_line(
                    &mut file,
                    &format!("{i},{},{},{}", f[k], vals.join(","), p[k]),
                )?;
            }
        }
        file.commit().map_err(CliError::input)?;
        println!(
            "frequency responses of {} configurations -> {}",
            sweep.count,
            out.display()
        );
        return Ok(());
    }
    let (_, cfg) = args.cfg.config()?;
    let (lim, p) = stroke_limited(&cfg, &f, args.l_s);
    let free = response(&cfg, &f);
    let mut trad_cfg = cfg.clone();
    trad_cfg.kind = Kind::Traditional;
    let trad = response(&trad_cfg, &f);
    let mut o = std::io::stdout().lock();
    let _ = writeln!(o, "{}", crate::simulate::describe(&cfg));
    let show = |o: &mut dyn Write, label: &str, r: &Response| {
        let acc = r.channel("body_acc").unwrap_or(&[]);
        let pk: Vec<String> = peaks(&r.freq, acc)
            .iter()
            .take(3)
            .map(|(f, v)| format!("{f:.2} Hz (|H| = {v:.2} 1/s)"))
            .collect();
        let _ = writeln!(
            o,
            "  {label:<28} main frequencies of z̈_s/ż_r: {}",
            pk.join(", ")
        );
    };
    show(&mut o, "traditional", &trad);
    if cfg.kind == Kind::Hvrs {
        show(&mut o, "HVRS free", &free);
        show(&mut o, "HVRS stroke-limited (P(H))", &lim);
        for (ch, label) in [
            ("body_acc", "z̈_s"),
            ("rel_dynamic_load", "F_d/G_j"),
            ("suspension_deflection", "s_d"),
        ] {
            let (a, b) = (
                lim.channel(ch).unwrap_or(&[]),
                trad.channel(ch).unwrap_or(&[]),
            );
            let x: Vec<String> = crossings(&f, a, b)
                .iter()
                .map(|f| format!("{f:.2}"))
                .collect();
            let _ = writeln!(
                o,
                "  crossings of {label:<8} HVRS vs traditional, Hz: {}",
                x.join(", ")
            );
        }
    }
    if let Some(out) = &args.out {
        let mut file = AtomicFile::create(out).map_err(CliError::input)?;
        let mut head = vec!["freq_hz".to_string()];
        for pre in ["trad", "hvrs", "limited"] {
            head.extend(names.iter().map(|n| format!("{pre}_{n}")));
        }
        head.push("p_h".into());
        write_line(&mut file, &head.join(","))?;
        for k in 0..f.len() {
            let mut row = vec![format!("{}", f[k])];
            for r in [&trad, &free, &lim] {
                row.extend(r.mag.iter().map(|m| format!("{}", m[k])));
            }
            row.push(format!("{}", p[k]));
            write_line(&mut file, &row.join(","))?;
        }
        file.commit().map_err(CliError::input)?;
        let _ = writeln!(o, "  responses written to {}", out.display());
    }
    Ok(())
}
