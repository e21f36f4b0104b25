//! Parameter formulas against the paper's numbers, and the configuration's input rules.

use hvrs_model::config::{equivalent_inertial_mass, motor_constant, Absorber, DampingSetting};
use hvrs_model::control::Controller;
use hvrs_model::{presets, Config, ModelError, RawConfig};

fn bench() -> Config {
    Config::from_raw(&presets::preset("paper-bench").expect("preset")).expect("valid")
}

#[test]
fn eq3_gives_the_table_1_equivalent_mass() {
    let m_r = equivalent_inertial_mass(16.0, 0.000136, 0.00005, 0.00013, 0.0285);
    assert!((m_r - 58.78).abs() < 0.005, "{m_r}");
    assert!((bench().absorber.m_r - 58.78).abs() < 0.005);
}

#[test]
fn eq26_gives_the_table_4_damping() {
    let a = bench().absorber;
    assert!(
        (a.c_s_at_resistance(60.0) - 1274.7).abs() < 0.05,
        "{}",
        a.c_s_at_resistance(60.0)
    );
    assert!(
        (a.c_s_at_duty(1.0) - 3691.2).abs() < 0.05,
        "{}",
        a.c_s_at_duty(1.0)
    );
    assert!((a.c_s() - 1274.7).abs() < 0.05);
    // Eq. 25: R_d = R_r / d_u, so d_u = 1/3 is the 60 Ω of Table 5.
    assert!((a.c_s_at_duty(1.0 / 3.0) - 1274.7).abs() < 0.05);
    assert_eq!(a.c_s_at_duty(0.0), 0.0, "open circuit");
    assert!((motor_constant(0.057, 0.454, 16.0, 0.0285) / 61.1 - 1274.7).abs() < 0.05);
}

#[test]
fn duty_inverse_round_trips_and_paper_ratios_follow_xi() {
    let a = bench().absorber;
    for d in [0.05, 0.2, 0.5, 0.9, 1.0] {
        let c = a.c_s_at_duty(d);
        assert!((a.duty_for(c) - d).abs() < 1e-12, "d = {d}");
    }
    let r = Config::from_raw(&presets::preset("paper-ratios").expect("p")).expect("v");
    let xi = r.absorber.c_s() / (2.0 * (r.vehicle.k_s * r.vehicle.m_s).sqrt());
    assert!((xi - 0.25).abs() < 1e-12);
    assert!((r.hvrs.c_h - 268.75).abs() < 1e-9);
}

#[test]
fn pwm_quantises_and_limits_the_wanted_damping() {
    let mut raw = presets::preset("paper-bench-skyhook").expect("p");
    raw.set_str("pwm_levels", "10").expect("s");
    raw.set_str("duty_min", "0.2").expect("s");
    let cfg = Config::from_raw(&raw).expect("v");
    let c = Controller::new(cfg.control, cfg.absorber);
    let (lo, hi) = c.c_range();
    assert!((lo - cfg.absorber.c_s_at_duty(0.2)).abs() < 1e-9 && (hi - 3691.2).abs() < 0.05);
    // v_s (v_s − v_h) ≤ 0 → c_min, the lowest level.
    assert_eq!(c.level(0.1, 0.3), 2);
    // Wanted damping far above c_max saturates at duty 1.
    assert_eq!(c.level(1.0, 0.999), 10);
    // A wanted value in range lands on the nearest of the 10 levels.
    let k = c.level(0.5, 0.0); // c_sky v_s / v_rel = 2500
    assert!((c.c_s(k) - 2500.0).abs() < (c.c_s(k + 1) - c.c_s(k)).abs());
}

#[test]
fn unknown_keys_and_conflicting_damping_are_refused() {
    let e = RawConfig::from_toml("[vehicle]\nms = 3\n").expect_err("unknown key");
    assert!(e.to_string().contains("unknown field `ms`"), "{e}");
    // A file that gives two damping settings at once conflicts.
    let raw = RawConfig::from_toml("preset = \"paper-bench\"\n[absorber]\nd_u = 0.5\nr_d = 60.0\n")
        .expect("toml");
    let e = Config::from_raw(&raw).expect_err("two damping settings");
    assert!(matches!(e, ModelError::Conflict { .. }), "{e}");
    // --set replaces the damping setting instead of conflicting with it.
    let mut raw = presets::preset("paper-bench").expect("p");
    raw.set_f64("d_u", 0.5).expect("set");
    let cfg = Config::from_raw(&raw).expect("valid");
    assert_eq!(cfg.absorber.damping, DampingSetting::Duty(0.5));
}

#[test]
fn a_file_can_start_from_a_preset_and_override_one_field() {
    let cfg =
        Config::from_toml("preset = \"paper-bench\"\n[hvrs]\nk_h = 45000.0\n").expect("valid");
    assert_eq!(cfg.hvrs.k_h, 45000.0);
    assert_eq!(cfg.vehicle.m_s, 312.5);
    let e = Config::from_toml("[vehicle]\nm_s = 300.0\n").expect_err("incomplete");
    assert!(
        e.to_string().contains("kind is missing") || e.to_string().contains("is missing"),
        "{e}"
    );
}

#[test]
fn every_preset_is_valid_and_round_trips_through_toml() {
    for p in presets::PRESETS {
        let name = p.name;
        let raw = presets::preset(name).expect("preset");
        let cfg = Config::from_raw(&raw).expect("valid");
        let back = RawConfig::from_toml(&raw.to_toml()).expect("toml");
        assert_eq!(Config::from_raw(&back).expect("valid"), cfg, "{name}");
    }
}

#[test]
fn recoverable_share_splits_power_between_load_and_winding() {
    assert!((Absorber::recoverable_share(60.0, 1.1) - 60.0 / 61.1).abs() < 1e-15);
    assert_eq!(Absorber::recoverable_share(f64::INFINITY, 1.1), 1.0);
}

/// The configuration of paper-bench with `road` (TOML lines of its [road] table) at step dt (s).
fn road(lines: &str, dt: f64) -> Result<Config, ModelError> {
    Config::from_toml(&format!(
        "preset = \"paper-bench\"\n[sim]\ndt = {dt}\n[road]\n{lines}\n"
    ))
}

#[test]
fn a_road_the_step_cannot_sample_is_refused_and_one_just_inside_is_kept() {
    let sine = |f: f64| format!("kind = \"sine\"\namplitude = 0.01\nfrequency = {f}");
    // Nyquist at dt = 1 ms is 500 Hz: a sine there or above is aliased.
    assert!(road(&sine(499.0), 1e-3).is_ok());
    for f in [500.0, 1e9] {
        let e = road(&sine(f), 1e-3).expect_err("aliased").to_string();
        assert!(
            e.starts_with("road.frequency = ") && e.contains("below 1/(2 sim.dt) = 500 Hz"),
            "{e}"
        );
    }
    assert!(road(&sine(500.0), 1e-4).is_ok(), "a finer step resolves it");
    // The filtered-noise road's corner n00·v: 0.011 cycle/m × 45 455 m/s = 500 Hz at
    // 163 636 km/h; above it held noise no longer stands for the ISO spectrum.
    let noise = |kmh: f64| format!("kind = \"iso-filtered\"\nspeed_kmh = {kmh}");
    assert!(road(&noise(163_000.0), 1e-3).is_ok());
    let e = road(&noise(1e9), 1e-3)
        .expect_err("above Nyquist")
        .to_string();
    assert!(
        e.starts_with("road.speed_kmh = 1000000000 is out of range: must be below 163600 km/h"),
        "{e}"
    );
    assert!(road(&noise(1e6), 1e-3).is_err() && road(&noise(1e6), 1e-4).is_ok());
    let random = "kind = \"sequence\"\nsegments = \"C:100\"\nheight = 0.05\nspeed_kmh = 1e6";
    assert!(road(random, 1e-3).is_err() && road(random, 1e-4).is_ok());
    // Harmonic content up to n_max × v: 2.83 cycle/m at 100 km/h is 78.6 Hz.
    let harmonic = "kind = \"iso-harmonic\"\nspeed_kmh = 100.0";
    assert!(road(harmonic, 1e-3).is_ok());
    let e = road(harmonic, 0.01).expect_err("aliased").to_string();
    assert!(
        e.starts_with("road.n_max = 2.83") && e.contains("1.800 cycle/m"),
        "{e}"
    );
    // A bump or pothole spans two steps' travel (100 km/h, 1 ms: 55.6 mm); a step's rise may
    // be shorter (it keeps its height), and a sequence's obstacles are held to the same rule.
    let obstacle = |kind: &str, l: f64| {
        format!("kind = \"{kind}\"\nheight = 0.05\nlength = {l}\nspeed_kmh = 100.0")
    };
    for kind in ["bump", "pothole"] {
        assert!(road(&obstacle(kind, 0.06), 1e-3).is_ok());
        let e = road(&obstacle(kind, 0.05), 1e-3)
            .expect_err("between samples")
            .to_string();
        assert!(
            e.starts_with("road.length = 0.05") && e.contains(kind),
            "{e}"
        );
    }
    assert!(road(&obstacle("step", 0.001), 1e-3).is_ok());
    let seq =
        "kind = \"sequence\"\nsegments = \"flat:10, bump:0.01\"\nheight = 0.05\nspeed_kmh = 100.0";
    let e = road(seq, 1e-3).expect_err("between samples").to_string();
    assert!(e.starts_with("road.segments = 0.01"), "{e}");
}

#[test]
fn a_warm_up_that_leaves_no_sample_is_refused_at_the_bound_it_names() {
    let sim = |t_end: f64, t_warmup: f64| {
        Config::from_toml(&format!(
            "preset = \"paper-bench\"\n[sim]\ndt = 0.001\nt_end = {t_end}\nt_warmup = {t_warmup}\n"
        ))
    };
    // 2000 steps: a warm-up of 1999.4 steps rounds to 1999 and leaves one sample; 1999.5
    // rounds to 2000 and would leave none (every metric a statistic of nothing).
    let kept = sim(2.0, 1.9994).expect("one sample left");
    assert_eq!((kept.sim.steps, kept.sim.warmup_steps), (2000, 1999));
    for t_warmup in [1.9995, 1.9999] {
        let e = sim(2.0, t_warmup).expect_err("no sample").to_string();
        assert!(
            e.starts_with(&format!(
                "sim.t_warmup = {t_warmup} is out of range: must be < 1.9995 s"
            )),
            "{e}"
        );
    }
    // Two steps (2.4 ms): 1.6 ms rounds to both.
    assert_eq!(sim(0.0024, 0.0014).expect("kept").sim.warmup_steps, 1);
    let e = sim(0.0024, 0.0016).expect_err("no sample").to_string();
    assert!(e.contains("must be < 0.0015 s"), "{e}");
}

#[test]
fn an_obstacle_of_zero_height_is_refused_it_is_a_flat_road() {
    // Every metric of such a run is zero (its settling time too): the best row of a sweep over
    // road.height, for an obstacle the car never met.
    let road = |kind: &str, height: &str| {
        Config::from_toml(&format!(
            "preset = \"paper-bench\"\n[road]\nkind = \"{kind}\"\nheight = {height}\nlength = 0.5\nsegments = \"C:20, bump, flat:5\"\n"
        ))
    };
    for kind in ["bump", "pothole", "step", "sequence"] {
        for zero in ["0", "0.0", "-0.0"] {
            let e = road(kind, zero).expect_err(kind).to_string();
            assert!(
                e.starts_with("road.height = ")
                    && e.contains("must be ≠ 0 m: an obstacle of zero height is a flat road"),
                "{kind} {zero}: {e}"
            );
        }
        for h in ["1e-6", "-0.05", "0.05"] {
            assert!(road(kind, h).is_ok(), "{kind} {h}");
        }
    }
}

#[test]
fn a_run_that_does_not_drive_its_transient_road_is_refused_at_the_bounds_it_names() {
    let run = |road: &str, t_end: f64, t_warmup: f64| {
        Config::from_toml(&format!(
            "preset = \"paper-bench\"\n[sim]\ndt = 0.001\nt_end = {t_end}\nt_warmup = {t_warmup}\n[road]\n{road}\n"
        ))
    };
    // A 0.5 m bump 10 m along the road at 60 km/h (16.67 m/s): from 0.6 s to 0.63 s. A run
    // that stops short of it saw a flat road: every metric zero and `ok`, a settling time of
    // 0 s; one that stops inside it misses part of the bump.
    let bump = "kind = \"bump\"\nheight = 0.05\nlength = 0.5\nspeed_kmh = 60.0";
    for t_end in [0.2, 0.615, 0.6294] {
        let e = run(bump, t_end, 0.0).expect_err("short").to_string();
        assert!(
            e.starts_with(&format!(
                "sim.t_end = {t_end} is out of range: must be ≥ 0.63 s, to drive the bump: it ends 10.50 m along the road"
            )),
            "{e}"
        );
    }
    assert_eq!(
        run(bump, 0.63, 0.0).expect("the named bound").sim.steps,
        630
    );
    // The warm-up must end by the bump's start, 600 steps in.
    assert_eq!(
        run(bump, 3.0, 0.6)
            .expect("the named bound")
            .sim
            .warmup_steps,
        600
    );
    for t_warmup in [0.6006, 0.7, 2.0] {
        let e = run(bump, 3.0, t_warmup).expect_err("warm-up").to_string();
        assert!(
            e.starts_with(&format!(
                "sim.t_warmup = {t_warmup} is out of range: must be ≤ 0.6 s, when the first bump begins (10 m along"
            )),
            "{e}"
        );
    }
    // A sequence is driven to its end (200.5 m: 12.03 s), and its warm-up ends by its first
    // obstacle (200 m: 12 s); one without an obstacle may warm up for as long as it likes.
    let seq =
        "kind = \"sequence\"\nsegments = \"C:200, bump:0.5\"\nheight = 0.05\nspeed_kmh = 60.0";
    let e = run(seq, 5.0, 0.0).expect_err("short").to_string();
    assert!(
        e.starts_with(
            "sim.t_end = 5 is out of range: must be ≥ 12.03 s, to drive the whole sequence"
        ),
        "{e}"
    );
    assert!(run(seq, 12.03, 12.0).is_ok());
    assert!(run(seq, 20.0, 12.1)
        .expect_err("warm-up")
        .to_string()
        .starts_with("sim.t_warmup = 12.1 is out of range: must be ≤ 12 s"));
    let noise_only = "kind = \"sequence\"\nsegments = \"C:100, flat:10\"\nspeed_kmh = 60.0";
    assert!(run(noise_only, 20.0, 15.0).is_ok());
    assert!(run(noise_only, 5.0, 0.0).is_err());
    // A trailing flat segment is the flat road that follows anyway: 100 m of class C is 6 s.
    assert!(run(noise_only, 6.0, 0.0).is_ok());
    // The stationary roads run on for as long as the run does.
    assert!(run("kind = \"iso-filtered\"", 0.2, 0.1).is_ok());
}

#[test]
fn a_profile_header_names_its_columns_in_any_order() {
    use hvrs_model::road::Profile;
    let want = Profile {
        distance: vec![0.0, 0.5, 1.0],
        height: vec![0.0, 0.002, -0.001],
    };
    // A `z,x` header had been read as distance, height: here the heights 0, 0.002, −0.001
    // would have been refused as distances, and increasing ones taken as the road.
    for text in [
        "distance,height\n0,0\n0.5,0.002\n1,-0.001\n",
        "height,distance\n0,0\n0.002,0.5\n-0.001,1\n",
        "z,x\n0,0\n0.002,0.5\n-0.001,1\n",
        "elevation (m);station (m)\n0;0\n0.002;0.5\n-0.001;1\n",
        "z_m,offset\n0,0\n0.002,0.5\n-0.001,1\n",
        "t,x,z\n9,0,0\n9,0.5,0.002\n9,1,-0.001\n",
        "x [m],flag,h [m]\n0,1,0\n0.5,1,0.002\n1,1,-0.001\n",
        "a,b\n0,0\n0.5,0.002\n1,-0.001\n",
        "0,0\n0.5,0.002\n1,-0.001\n",
    ] {
        assert_eq!(Profile::parse(text).as_ref(), Ok(&want), "{text}");
    }
    // Three columns none of which says which is which: refused, not guessed.
    let e = Profile::parse("a,b,c\n0,0,1\n1,0,1\n").expect_err("unnamed");
    assert!(e.contains("does not name the columns"), "{e}");
    // A unit in the header scales its column to metres (millimetres had been read as metres:
    // a road a thousand times rougher); one hvrs does not know is refused, not ignored.
    let mm = Profile::parse("x (m),z (mm)\n0,0\n0.5,2\n1,-1\n").expect("mm");
    let cm = Profile::parse("distance [cm];height_mm\n0;0\n50;2\n100;-1\n").expect("cm");
    for p in [&mm, &cm] {
        assert_eq!(p.distance, want.distance);
        for (a, b) in p.height.iter().zip(&want.height) {
            assert!((a - b).abs() <= 1e-18, "{a} vs {b}");
        }
    }
    let e = Profile::parse("x (ft),z (in)\n0,0\n1,1\n").expect_err("feet");
    assert!(
        e.starts_with("line 1: header field 'x (ft)': unit 'ft' is not one hvrs reads"),
        "{e}"
    );
    // A suffix that is not a unit is part of the name.
    assert_eq!(
        Profile::parse("x,z_r\n0,0\n0.5,0.002\n1,-0.001\n").as_ref(),
        Ok(&want)
    );
}
