//! Turns raw command-line arguments into one validated configuration, in one place: preset,
//! then file, then `--set` overrides, then the dedicated flags.

use std::path::Path;

use hvrs_model::{presets, Config};

use crate::CliError;

/// Where a configuration comes from on the command line.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConfigArgs {
    /// TOML configuration file (may itself name a `preset`).
    pub config: Option<String>,
    /// Built-in parameter set (see `hvrs presets`); default paper-bench when no file is given.
    #[arg(long)]
    pub preset: Option<String>,
    /// Override any parameter, e.g. --set k_h=40000 --set road.class=D (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Time step, s.
    #[arg(long, allow_hyphen_values = true)]
    pub dt: Option<String>,
    /// Duration, s.
    #[arg(long = "t-end", allow_hyphen_values = true)]
    pub t_end: Option<String>,
    /// Road seed.
    #[arg(long, allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// Method: exact (default) or rk4.
    #[arg(long, allow_hyphen_values = true)]
    pub method: Option<String>,
}

/// Reads a TOML file (at most [`hvrs_model::files::MAX_SPEC_FILE`] bytes) with a one-line
/// error naming the file.
pub fn read_toml_file(path: &str) -> Result<String, CliError> {
    hvrs_model::files::read_spec_file(Path::new(path)).map_err(CliError::input)
}

impl ConfigArgs {
    /// Refuses what `command` would silently ignore: the run settings `--dt`, `--t-end`,
    /// `--seed`, `--method`, and `--set` of a parameter outside the sections it `uses`
    /// (`why` says what it does instead).
    pub fn refuse_unused(
        &self,
        command: &str,
        why: &str,
        uses: impl Fn(hvrs_model::params::Section) -> bool,
    ) -> Result<(), CliError> {
        for (flag, given) in [
            ("--dt", self.dt.is_some()),
            ("--t-end", self.t_end.is_some()),
            ("--seed", self.seed.is_some()),
            ("--method", self.method.is_some()),
        ] {
            if given {
                return Err(CliError::input(format!(
                    "{flag}: {command} does not use it ({why}); leave it out"
                )));
            }
        }
        for s in &self.sets {
            let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k);
            let p = hvrs_model::RawConfig::resolve_key(key)?;
            let section = p.def().section;
            if !uses(section) {
                return Err(CliError::input(format!(
                    "--set {}: {command} does not use {} parameters ({why}); leave it out",
                    p.def().dotted(),
                    match section {
                        hvrs_model::params::Section::Top => "layout".to_string(),
                        s => format!("[{}]", s.name()),
                    }
                )));
            }
        }
        Ok(())
    }

    /// Refuses `--set` of a parameter `command` does not read within the sections it uses:
    /// `ignores(p)` says why it does not, or None.
    pub fn refuse_set(
        &self,
        command: &str,
        ignores: impl Fn(hvrs_model::Param) -> Option<&'static str>,
    ) -> Result<(), CliError> {
        for s in &self.sets {
            let key = s.split_once('=').map_or(s.as_str(), |(k, _)| k);
            let p = hvrs_model::RawConfig::resolve_key(key)?;
            if let Some(why) = ignores(p) {
                return Err(CliError::input(format!(
                    "--set {}: {command} does not use it ({why}); leave it out",
                    p.def().dotted()
                )));
            }
        }
        Ok(())
    }

    /// The configuration these arguments describe, with what they give on top of a preset
    /// (not yet validated).
    pub fn composed(&self) -> Result<presets::Composed, CliError> {
        let text = self.config.as_deref().map(read_toml_file).transpose()?;
        let mut overrides = Vec::new();
        for s in &self.sets {
            let (k, v) = s
                .split_once('=')
                .ok_or_else(|| CliError::input(format!("--set '{s}': expected KEY=VALUE")))?;
            overrides.push((k.to_string(), v.to_string()));
        }
        for (key, val) in [
            ("dt", &self.dt),
            ("t_end", &self.t_end),
            ("seed", &self.seed),
            ("method", &self.method),
        ] {
            if let Some(v) = val {
                overrides.push((key.to_string(), v.clone()));
            }
        }
        presets::compose_given(self.preset.as_deref(), text.as_deref(), &overrides).map_err(|e| {
            let in_file = matches!(e, hvrs_model::ModelError::Toml { .. });
            match &self.config {
                Some(file) if in_file => CliError::from(e).context(file),
                _ => e.into(),
            }
        })
    }

    /// The files a run of `cfg` reads: the configuration file and a measured road profile.
    pub fn reads(&self, cfg: &Config) -> Vec<std::path::PathBuf> {
        let mut r: Vec<std::path::PathBuf> = self.config.iter().map(Into::into).collect();
        if let hvrs_model::config::RoadSpec::Csv { file, .. } = &cfg.road {
            r.push(file.into());
        }
        r
    }

    /// The validated configuration; a `--set`, flag or file field over a preset that it does
    /// not read is refused ([`hvrs_model::uses`]).
    pub fn config(&self) -> Result<Config, CliError> {
        self.config_reading(hvrs_model::uses::ignored)
    }

    /// [`ConfigArgs::config`] for a command that reads a configuration its own way
    /// ([`presets::Composed::config_reading`]).
    pub fn config_reading(
        &self,
        ignored: impl Fn(&hvrs_model::RawConfig, &Config, hvrs_model::Param) -> Option<String>,
    ) -> Result<Config, CliError> {
        let c = self.composed()?;
        c.config_reading(ignored).map_err(|e| {
            // A field of the file, not of an override: name the file.
            let of_file = match &e {
                hvrs_model::ModelError::Unused { field, .. } => {
                    hvrs_model::Param::lookup(field).is_some_and(|p| c.from_file_alone(p))
                }
                _ => false,
            };
            match &self.config {
                Some(file) if of_file => CliError::from(e).context(file),
                _ => e.into(),
            }
        })
    }
}
