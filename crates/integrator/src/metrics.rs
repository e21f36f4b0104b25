//! What a user compares between runs (SPEC §5), defined once: each metric's name, unit,
//! meaning and the analyses that produce it. The [`Metrics`] struct, the sweep's time-domain
//! and stationary columns and their relative changes, the Python dictionaries and the default
//! Pareto objectives are all derived from [`METRICS`]. RMS values are about zero (the static
//! equilibrium).

use serde::Serialize;

/// Produced by a time-domain run.
pub const TIME: u8 = 1;
/// Produced by the exact stationary analysis of the linear system (`stat_*` columns).
pub const STAT: u8 = 2;
/// Its relative change against the sweep's reference is reported (the paper's "Changed").
pub const CHANGED: u8 = 4;
/// A default Pareto objective, lower is better.
pub const MINIMIZE: u8 = 8;
/// A default Pareto objective, higher is better.
pub const MAXIMIZE: u8 = 16;
/// Higher is better (the direction of an objective a spec names without one).
pub const HIGHER: u8 = 32;
/// May be absent from an ok row: an analysis the configuration switched off (no cell, NaN).
pub const OPTIONAL: u8 = 64;

/// One metric of the schema.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricDef {
    /// The metric.
    pub id: Metric,
    /// Column and dictionary name.
    pub name: &'static str,
    /// Short label for tables (`σ body acceleration z̈_s`).
    pub label: &'static str,
    /// SI unit ("–" for a ratio or a count).
    pub unit: &'static str,
    /// What it is, in one line.
    pub doc: &'static str,
    /// [`TIME`], [`STAT`], [`CHANGED`], [`MINIMIZE`], [`MAXIMIZE`].
    pub flags: u8,
}

impl MetricDef {
    /// True when the metric has all of `flags`.
    pub fn has(&self, flags: u8) -> bool {
        self.flags & flags == flags
    }

    /// True when higher values are better (power, energy): an objective's direction when a
    /// spec names the metric without one.
    pub fn higher_is_better(&self) -> bool {
        self.has(MAXIMIZE) || self.has(HIGHER)
    }

    /// The default Pareto direction: Some(true) when higher is better.
    pub fn objective(&self) -> Option<bool> {
        if self.has(MAXIMIZE) {
            Some(true)
        } else if self.has(MINIMIZE) {
            Some(false)
        } else {
            None
        }
    }
}

/// Equality of a metric's value: the same bits.
trait SameBits {
    fn same(&self, o: &Self) -> bool;
}

impl SameBits for f64 {
    fn same(&self, o: &Self) -> bool {
        self.to_bits() == o.to_bits()
    }
}

impl SameBits for u64 {
    fn same(&self, o: &Self) -> bool {
        self == o
    }
}

macro_rules! metrics {
    ($(
        $(#[doc = $doc:literal])+
        $name:ident: $ty:ty [$unit:literal] $label:literal, $($flag:ident)|+;
    )*) => {
        /// The metrics of one run (or, for the fields flagged [`STAT`], of the stationary
        /// analysis), named as in [`METRICS`]. Equal means the same bits (a metric not
        /// computed, NaN, equals itself).
        #[derive(Debug, Clone, Copy, Serialize, Default)]
        pub struct Metrics {
            /// Samples counted (after warm-up).
            pub samples: u64,
            $( $(#[doc = $doc])+ pub $name: $ty, )*
        }

        /// A metric (index into [`METRICS`]).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[allow(non_camel_case_types)]
        pub enum Metric {
            $( $(#[doc = $doc])+ $name, )*
        }

        /// Every metric, in column order.
        pub static METRICS: &[MetricDef] = &[
            $( MetricDef {
                id: Metric::$name,
                name: stringify!($name),
                label: $label,
                unit: $unit,
                doc: concat!($($doc),+),
                flags: $($flag)|+,
            }, )*
        ];

        impl PartialEq for Metrics {
            fn eq(&self, o: &Self) -> bool {
                self.samples == o.samples $( && SameBits::same(&self.$name, &o.$name) )*
            }
        }

        impl Metrics {
            /// The value of a metric, as a number.
            pub fn get(&self, m: Metric) -> f64 {
                match m {
                    $( Metric::$name => self.$name as f64, )*
                }
            }
        }
    };
}

metrics! {
    /// σ of the sprung-mass acceleration z̈_s.
    rms_body_acc: f64 ["m/s²"] "σ body acceleration z̈_s", TIME | STAT | CHANGED | MINIMIZE;
    /// σ of the relative dynamic tyre load F_d/G_j.
    rms_rel_dynamic_load: f64 ["–"] "σ relative dynamic load F_d/G_j", TIME | STAT | CHANGED | MINIMIZE;
    /// σ of the suspension dynamic deflection s_d = z_s − z_u.
    rms_suspension_deflection: f64 ["m"] "σ suspension deflection s_d", TIME | STAT | CHANGED | MINIMIZE;
    /// σ of the inertial force F_r of the inerter (Eq. 2).
    rms_inertial_force: f64 ["N"] "σ inertial force F_r", TIME | STAT;
    /// Peak |F_r|.
    peak_inertial_force: f64 ["N"] "peak inertial force |F_r|", TIME;
    /// σ of the damper's relative velocity.
    rms_damper_velocity: f64 ["m/s"] "σ damper velocity", TIME | STAT;
    /// σ of the HVRS deformation s = z_h − z_u (0 without HVRS).
    rms_hvrs_deflection: f64 ["m"] "σ HVRS deformation", TIME | STAT;
    /// Fraction of samples with the HVRS at (or in) its end stop.
    stop_time_fraction: f64 ["–"] "time at the end stop", TIME;
    /// Number of rigid end-stop impacts.
    impacts: u64 ["–"] "impacts", TIME;
    /// Sum of the impact impulses.
    impact_impulse: f64 ["N·s"] "impact impulse", TIME;
    /// Kinetic energy lost in the impacts.
    impact_energy: f64 ["J"] "impact energy loss", TIME;
    /// Mean electrical power c_s v_d² of the damper.
    mean_power: f64 ["W"] "mean electrical power", TIME | STAT | HIGHER;
    /// Mean power reaching R_d (recoverable).
    mean_recoverable_power: f64 ["W"] "mean recoverable power", TIME | STAT | CHANGED | MAXIMIZE;
    /// Mean power heating the winding R_m.
    mean_winding_loss: f64 ["W"] "mean winding loss", TIME;
    /// Recoverable energy over the counted time.
    recoverable_energy: f64 ["J"] "recoverable energy", TIME | HIGHER;
    /// Mean PWM duty (semi-active; the passive duty otherwise).
    duty_mean: f64 ["–"] "mean duty", TIME;
    /// Standard deviation of the PWM duty.
    duty_std: f64 ["–"] "duty standard deviation", TIME;
    /// Number of duty changes.
    duty_switches: u64 ["–"] "duty switches", TIME;
    /// Mean damping coefficient c_s.
    c_s_mean: f64 ["N·s/m"] "mean damping c_s", TIME;
    /// RMS of the W_k-weighted sprung-mass acceleration a_w (ISO 2631-1, vertical, seated).
    rms_body_acc_wk: f64 ["m/s²"] "weighted acceleration a_w (ISO 2631-1)", TIME | STAT | CHANGED | OPTIONAL;
    /// Vibration dose value (∫ a_w⁴ dt)^¼ (ISO 2631-1).
    vdv_wk: f64 ["m/s^1.75"] "vibration dose value VDV", TIME | OPTIONAL;
    /// Maximum transient vibration value: the largest running RMS of a_w over τ = 1 s (the
    /// standard's linear integration, zero before the first sample; none for a run counted for
    /// less than τ after a warm-up, whose zeros would stand for vibration that happened).
    mtvv_wk: f64 ["m/s²"] "maximum transient vibration value MTVV", TIME | OPTIONAL;
    /// Crest factor max |a_w| / a_w.
    crest_factor_wk: f64 ["–"] "crest factor of a_w", TIME | OPTIONAL;
    /// Peak |z̈_s| over the samples.
    peak_body_acc: f64 ["m/s²"] "peak body acceleration |z̈_s|", TIME;
    /// Largest tyre force F_st + F_d (static load included).
    peak_tyre_load: f64 ["N"] "peak tyre force", TIME;
    /// Smallest tyre force F_st + F_d: below zero the linear tyre pulls on the road.
    min_tyre_load: f64 ["N"] "minimum tyre force", TIME | HIGHER;
    /// Peak |s_d| over the samples.
    peak_suspension_deflection: f64 ["m"] "peak suspension deflection |s_d|", TIME;
    /// Share of the samples with a negative tyre force (the linear tyre pulling on the road; a
    /// unilateral tyre never does).
    tyre_tension_fraction: f64 ["–"] "time the tyre pulls (linear model)", TIME;
    /// Share of the samples with the wheel off the road (unilateral tyre).
    airborne_fraction: f64 ["–"] "time airborne", TIME;
    /// Times the wheel left the road.
    liftoffs: u64 ["–"] "lift-offs", TIME;
    /// Longest time off the road, events located inside steps.
    longest_flight: f64 ["s"] "longest flight", TIME;
    /// Entries into a bump stop.
    bump_hits: u64 ["–"] "bump-stop hits", TIME;
    /// Largest bump-stop force over the samples.
    peak_bump_force: f64 ["N"] "peak bump-stop force", TIME;
    /// After the first obstacle of a transient road: the time until |z̈_s| last exceeds 5 % of
    /// its peak (none for stationary roads, or when it has not settled by the end).
    settling_time: f64 ["s"] "settling time after the obstacle", TIME | OPTIONAL;
}

impl Metric {
    /// The metric's row.
    pub fn def(self) -> &'static MetricDef {
        &METRICS[self as usize]
    }

    /// The metric of a name.
    pub fn lookup(name: &str) -> Option<Metric> {
        METRICS.iter().find(|d| d.name == name).map(|d| d.id)
    }
}

impl Metric {
    /// Why no run of `cfg` has this metric (an analysis the configuration switches off, a
    /// quantity its road or its counted time does not define), None when a run may: a sweep or
    /// an optimisation refuses an objective that no configuration can have instead of ranking
    /// empty cells. [`Metric::decided_by`] names the parameters this reads.
    pub fn never_in(self, cfg: &hvrs_model::Config) -> Option<String> {
        use crate::window::{window_fits, window_samples};
        let weighted = matches!(
            self,
            Metric::rms_body_acc_wk | Metric::vdv_wk | Metric::mtvv_wk | Metric::crest_factor_wk
        );
        let sim = &cfg.sim;
        if weighted && !sim.comfort {
            return Some("the comfort metrics are off (sim.comfort = false)".into());
        }
        match self {
            Metric::mtvv_wk if !window_fits(sim.dt) => Some(format!(
                "sim.dt = {} s is too short for MTVV's 1 s window (at least 1e-7 s)",
                hvrs_model::fmt::num(sim.dt)
            )),
            Metric::mtvv_wk
                if sim.warmup_steps > 0
                    && sim.steps - sim.warmup_steps < window_samples(sim.dt) as u64 =>
            {
                Some(format!(
                    "the run is counted for {} s after its warm-up, less than MTVV's 1 s window",
                    hvrs_model::fmt::num((sim.steps - sim.warmup_steps) as f64 * sim.dt)
                ))
            }
            Metric::settling_time if cfg.road.obstacle_time().is_none() => Some(format!(
                "the road (road.kind = {}) has no obstacle, and a settling time is measured after one",
                cfg.road.kind_word()
            )),
            _ => None,
        }
    }

    /// The parameters [`Metric::never_in`] reads: an axis or variable over one of them may
    /// make the metric appear in some configurations.
    pub fn decided_by(self) -> &'static [hvrs_model::Param] {
        use hvrs_model::Param;
        match self {
            Metric::rms_body_acc_wk | Metric::vdv_wk | Metric::crest_factor_wk => &[Param::Comfort],
            Metric::mtvv_wk => &[Param::Comfort, Param::Dt, Param::TEnd, Param::TWarmup],
            Metric::settling_time => &[Param::RoadKind, Param::Segments],
            _ => &[],
        }
    }
}

impl Metrics {
    /// (name, value) of every metric with all of `flags`, in column order.
    pub fn fields(&self, flags: u8) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        METRICS
            .iter()
            .filter(move |d| d.has(flags))
            .map(|d| (d.name, self.get(d.id)))
    }
}

impl Metrics {
    /// The first time-domain metric a run must not report, with its value: one that is
    /// infinite, or NaN where the run measures it (NaN stands for "not measured" only in the
    /// comfort metrics of a run without them, an MTVV without a whole window and a settling
    /// time not reached). Such a value means the run's sums overflowed or a filter's step
    /// was unstable, and none of its metrics can be trusted.
    pub fn non_finite(&self, comfort: bool) -> Option<(&'static str, f64)> {
        METRICS.iter().filter(|d| d.has(TIME)).find_map(|d| {
            let v = self.get(d.id);
            let absent = match d.id {
                Metric::mtvv_wk | Metric::settling_time => true,
                Metric::rms_body_acc_wk | Metric::vdv_wk | Metric::crest_factor_wk => !comfort,
                _ => false,
            };
            (v.is_infinite() || (v.is_nan() && !absent)).then_some((d.name, v))
        })
    }

    /// These metrics, or why a run must not report them ([`Metrics::non_finite`]); `t` is
    /// the run's end, s.
    pub fn checked(self, comfort: bool, t: f64) -> Result<Metrics, crate::SimError> {
        match self.non_finite(comfort) {
            None => Ok(self),
            Some((metric, value)) => Err(crate::SimError::NotFinite { metric, value, t }),
        }
    }
}

/// Exact energy balance of a run, J: road work = Δ stored + dissipated + impact loss + residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct EnergyAudit {
    /// Work done by the road on the tyre.
    pub road_work: f64,
    /// Stored energy at the end minus at the start.
    pub stored_change: f64,
    /// Dissipated in c_s, c_h, c_u and the buffer.
    pub dissipated: f64,
    /// Of which in c_s (electrical), exact.
    pub damper: f64,
    /// Lost in plastic impacts.
    pub impact_loss: f64,
    /// Left at regime switches: the tyre's spring energy ½ k_u δ² when it leaves the road
    /// compressed (its damper pulling) or meets it so (zero when c_u = 0).
    pub contact_loss: f64,
    /// road_work − stored_change − dissipated − impact_loss − contact_loss.
    pub residual: f64,
}

/// Largest |residual|, relative to the largest term, at which an audit counts as balanced. The
/// exact method closes the balance to rounding (1e-12 to 1e-9 of the road's work on the paper's
/// cases), so more means rounding dominates the configuration (dampers or springs too far
/// apart), or, with RK4, its step error.
pub const BALANCE_TOLERANCE: f64 = 1e-6;

impl EnergyAudit {
    /// |residual| relative to the largest term of the balance (0 for a run with no energy).
    pub fn relative_residual(&self) -> f64 {
        let largest = [
            self.road_work,
            self.stored_change,
            self.dissipated,
            self.impact_loss,
            self.contact_loss,
        ]
        .iter()
        .fold(0.0, |m: f64, v| m.max(v.abs()));
        if largest > 0.0 {
            self.residual.abs() / largest
        } else {
            self.residual.abs()
        }
    }

    /// True when the balance closes within [`BALANCE_TOLERANCE`]: its terms can be trusted.
    pub fn balanced(&self) -> bool {
        self.relative_residual() <= BALANCE_TOLERANCE
    }

    /// (name, joules) of every term, in declaration order.
    pub fn fields(&self) -> [(&'static str, f64); 7] {
        [
            ("road_work", self.road_work),
            ("stored_change", self.stored_change),
            ("dissipated", self.dissipated),
            ("damper", self.damper),
            ("impact_loss", self.impact_loss),
            ("contact_loss", self.contact_loss),
            ("residual", self.residual),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_is_its_own_index_with_a_unit_and_a_doc() {
        for (i, d) in METRICS.iter().enumerate() {
            assert_eq!(d.id as usize, i, "{}", d.name);
            assert_eq!(Metric::lookup(d.name), Some(d.id));
            assert!(!d.unit.is_empty() && d.doc.ends_with('.'), "{}", d.name);
            assert!(
                d.has(TIME) || d.has(STAT),
                "{}: produced by nothing",
                d.name
            );
            assert!(!(d.has(MINIMIZE) && d.has(MAXIMIZE)), "{}", d.name);
        }
        let m = Metrics {
            impacts: 7,
            rms_body_acc: 1.5,
            ..Metrics::default()
        };
        assert_eq!(m.get(Metric::impacts), 7.0);
        assert_eq!(m.fields(STAT).next(), Some(("rms_body_acc", 1.5)));
    }

    #[test]
    fn a_run_reports_no_infinity_and_no_nan_where_it_measures() {
        // What a run without comfort metrics and without an obstacle gives: NaN where nothing
        // is measured.
        let absent = Metrics {
            rms_body_acc_wk: f64::NAN,
            vdv_wk: f64::NAN,
            mtvv_wk: f64::NAN,
            crest_factor_wk: f64::NAN,
            settling_time: f64::NAN,
            ..Metrics::default()
        };
        assert_eq!(absent.non_finite(false), None);
        assert!(absent.checked(false, 1.0).is_ok());
        // With the comfort metrics on, a NaN a_w is a failed filter, not an absent one; an MTVV
        // without a whole window and a settling time not reached stay absent.
        assert_eq!(
            absent.non_finite(true).map(|(n, _)| n),
            Some("rms_body_acc_wk")
        );
        let measured = Metrics {
            rms_body_acc_wk: 1.0,
            vdv_wk: 2.0,
            crest_factor_wk: 3.0,
            ..absent
        };
        assert_eq!(measured.non_finite(true), None);
        let cases = [
            (
                "rms_body_acc",
                Metrics {
                    rms_body_acc: f64::INFINITY,
                    ..measured
                },
            ),
            (
                "peak_tyre_load",
                Metrics {
                    peak_tyre_load: f64::NAN,
                    ..measured
                },
            ),
            (
                "vdv_wk",
                Metrics {
                    vdv_wk: f64::NAN,
                    ..measured
                },
            ),
            (
                "mtvv_wk",
                Metrics {
                    mtvv_wk: f64::INFINITY,
                    ..measured
                },
            ),
            (
                "crest_factor_wk",
                Metrics {
                    crest_factor_wk: f64::INFINITY,
                    ..measured
                },
            ),
            (
                "settling_time",
                Metrics {
                    settling_time: f64::NEG_INFINITY,
                    ..measured
                },
            ),
            (
                "mean_recoverable_power",
                Metrics {
                    mean_recoverable_power: f64::NAN,
                    ..measured
                },
            ),
        ];
        for (name, m) in cases {
            let e = m.checked(true, 2.0).expect_err(name);
            assert!(
                e.to_string().starts_with(&format!("{name} came out ")),
                "{e}"
            );
            assert!(e.to_string().contains("t = 2 s"), "{e}");
        }
    }
}
