//! The reliability suite (issue 6): one table of bad inputs across the CLI, configuration and
//! sweep TOML, road CSV and output paths — each must give one line naming the field and value,
//! exit code 2, no panic and no file left behind — plus bounded fuzzing of the parsers and a
//! sweep in which a known fraction of configurations diverges. Counts go to
//! `$CARGO_TARGET_TMPDIR/reliability-*.txt`; `scripts/test.sh` prints them at the end.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::{bin, listing, report, tmpdir};

/// Files the table's cases read. `{D}` in a case stands for this folder.
fn fixtures(d: &Path) {
    let w = |n: &str, b: &[u8]| std::fs::write(d.join(n), b).expect("fixture");
    w(
        "unknown.toml",
        b"preset = \"paper-bench\"\n[vehicle]\nmass = 3\n",
    );
    w(
        "type.toml",
        b"preset = \"paper-bench\"\n[vehicle]\nm_s = \"heavy\"\n",
    );
    w("syntax.toml", b"[vehicle\n");
    w("binary.toml", &[0, 159, 146, 150, 255, 0]);
    w("empty.csv", b"");
    w("binary.csv", &[0, 159, 146, 150, 255]);
    w("back.csv", b"distance,height\n0,0\n2,0.01\n1,0.0\n");
    w("onecol.csv", b"0\n1\n");
    w("short.csv", b"0,0\n1,0.001\n");
    w("nan.csv", b"0,0\n1,nan\n");
    w("words.csv", b"distance,height\n0,0\nten,1\n");
    w("feet.csv", b"x (ft),z (in)\n0,0\n1000,0.1\n");
    // A user's own files named as outputs, and another sweep's table.
    w("mine.csv", b"time,my measurement\n0,1\n");
    w("mine.png", b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR a photograph");
    w("opt.toml", b"population = 4\ngenerations = 0\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n");
    w("seed_opt.toml", b"population = 4\ngenerations = 0\n[baseline]\npreset = \"paper-bench\"\n[[variable]]\nparam = \"seed\"\nmin = 1\nmax = 50\nscale = \"integer\"\n[[objective]]\nmetric = \"rms_body_acc\"\n");
    w("repeat.toml", b"combine = \"zip\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4, 2e4]\n[[axis]]\nparam = \"c_h\"\nvalues = [300, 300, 300]\n");
    w("trace.csv", b"t,z_s\n0,0\n0.001,0.1\n0.002,0\n");
    w(
        "one_row.csv",
        b"# hvrs-sweep v1 spec=00000000000000aa configs=1\nindex,k_h,status\n0,1,ok\n",
    );
    // A spec in another folder naming the road beside it, with an error on its line 8.
    std::fs::create_dir_all(d.join("sub")).expect("dir");
    w("sub/lines.toml", b"# comment\n[baseline]\npreset = \"paper-bench\"\nroad = { kind = \"csv\", file = \"r.csv\" }\n\n[[axis]]\nparam = \"k_h\"\nvaluez = [2e4]\n");
    w(
        "other.csv",
        b"# hvrs-sweep v1 spec=0123456789abcdef configs=2\nindex,k_h,status\n0,1,ok\n",
    );
    w("unmeasured.toml", b"objectives = [\"settling_time\", \"rms_body_acc\"]\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    w("unmeasured_opt.toml", b"[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\ncomfort = false\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n[[constraint]]\nexpr = \"vdv_wk <= 5\"\n");
    w(
        "empty_axis.toml",
        b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = []\n",
    );
    w("huge.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nstart = 1.0\nstop = 2.0\ncount = 1000\n[[axis]]\nparam = \"c_h\"\nstart = 1.0\nstop = 2.0\ncount = 1000\n[[axis]]\nparam = \"m_h\"\nstart = 0.1\nstop = 1.0\ncount = 1000\n");
    w("zero_count.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nstart = 1.0\nstop = 2.0\ncount = 0\n");
    w(
        "bad_axis.toml",
        b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_q\"\nvalues = [1.0]\n",
    );
    w("nonphys.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"m_s\"\nstart = -100.0\nstop = 100.0\ncount = 3\n");
    w(
        "spec_typo.toml",
        b"[baseline]\npreset = \"paper-bench\"\nsweep_size = 3\n",
    );
    w("ok.toml", b"[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"k_h\"\nvalues = [20000.0, 30000.0]\n");
    w("not_sweep.csv", b"a,b\n1,2\n");
    w("evals.toml", b"population = 100000\ngenerations = 10\n[baseline]\npreset = \"paper-bench\"\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n");
    w("sky_screen.toml", b"screen = \"stationary\"\n[baseline]\npreset = \"paper-bench-skyhook\"\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n[[objective]]\nmetric = \"rms_suspension_deflection\"\n");
    w("many.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nstart = 1e4\nstop = 1e5\ncount = 200\n");
    // Inputs named as what an output writes beside itself: its Pareto front, its lock file.
    w("y.pareto.csv", b"a,b\n1,2\n");
    w("z.pareto.csv", b"[baseline]\npreset = \"paper-bench\"\n");
    w("w.csv.lock", b"[baseline]\npreset = \"paper-bench\"\n");
    w("fake.parquet", b"PAR1 this is not a parquet file PAR1");
    // Optimisation files edited or mixed up: a history with a hypervolume that cannot be, or
    // whose evaluations go back; a front beside another run's evaluations, or beside its own
    // with one of the front's rows gone.
    let history = "# hypervolume of the front below the reference point (rms_body_acc) = (2)\ngeneration,evaluations,front_size,hypervolume\n";
    w(
        "nan.history.csv",
        format!("{history}0,8,6,NaN\n").as_bytes(),
    );
    w(
        "back.history.csv",
        format!("{history}0,8,6,0.5\n1,4,3,0.6\n").as_bytes(),
    );
    let table = |spec: &str, what: &str, rows: &str| {
        format!("# hvrs-sweep v1 optimize spec={spec} {what}\nindex,generation,k_h,status,rms_body_acc,rms_rel_dynamic_load\n{rows}")
    };
    for dir in ["mixed", "cut"] {
        std::fs::create_dir_all(d.join(dir)).expect("dir");
        w(
            &format!("{dir}/f.csv"),
            table("00000000000000aa", "front", "1,0,2e4,ok,1.5,0.3\n").as_bytes(),
        );
    }
    let evals = "0,0,1e4,ok,1.7,0.2\n1,0,2e4,ok,1.5,0.3\n";
    w(
        "mixed/f.evals.csv",
        table("00000000000000bb", "evals", evals).as_bytes(),
    );
    w(
        "cut/f.evals.csv",
        table("00000000000000aa", "evals", "0,0,1e4,ok,1.7,0.2\n").as_bytes(),
    );
    // Traces and responses no hvrs run writes: time going back, a value that is not finite,
    // a negative magnitude, a fractional configuration index.
    w("t_back.csv", b"t,z_s\n0,0\n0.002,0.1\n0.001,0\n");
    w("t_inf.csv", b"t,z_s\n0,0\n0.001,inf\n");
    w(
        "f_neg.csv",
        b"freq_hz,trad_body_acc,hvrs_body_acc,limited_body_acc\n0.1,1,1,1\n0.2,-1,1,1\n",
    );
    w(
        "f_frac.csv",
        b"index,freq_hz,body_acc\n0,0.1,1\n1.5,0.1,1\n",
    );
    w("hm.csv", b"# hvrs-sweep v1 spec=00000000000000cc configs=4\nindex,k_h,c_h,m_h,status,rms_body_acc\n0,2e4,200,0.2,ok,1.5\n1,3e4,200,0.2,ok,1.4\n2,2e4,300,0.3,ok,1.3\n3,3e4,300,0.3,ok,1.2\n");
    // A sweep table beside another sweep's Pareto front.
    std::fs::create_dir_all(d.join("sw")).expect("dir");
    w("sw/a.csv", b"# hvrs-sweep v1 spec=00000000000000cc configs=1\nindex,k_h,status,rms_body_acc,rms_rel_dynamic_load\n0,2e4,ok,1.5,0.3\n");
    w("sw/a.pareto.csv", b"# hvrs-sweep v1 spec=00000000000000dd configs=1\nindex,k_h,status,rms_body_acc,rms_rel_dynamic_load\n0,3e4,ok,1.2,0.3\n");
    w("stat_seed.toml", b"analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[[axis]]\nparam = \"seed\"\nvalues = [1, 2]\n");
    w("stat_rk4.toml", b"analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[baseline.sim]\nmethod = \"rk4\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    // Values no configuration reads (a rigid stop's stiffness, an axis under the passive law…).
    w(
        "kstop.toml",
        b"preset = \"paper-bench\"\n[hvrs]\nk_stop = 1e6\n",
    );
    w(
        "unread_axis.toml",
        b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"c_sky\"\nvalues = [1e3, 2e3]\n",
    );
    w("unread_base.toml", b"[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nheight = 0.05\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    w("unread_seed.toml", b"road_per_config = true\n[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"bump\"\nheight = 0.05\nlength = 1.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    w("unread_ref.toml", b"[baseline]\npreset = \"paper-bench\"\n[reference]\ncontrol.c_ground = 500.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    w("unread_zip.toml", b"combine = \"zip\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"l_h\"\nvalues = [0.01, \"inf\"]\n[[axis]]\nparam = \"c_stop\"\nvalues = [100, 200]\n");
    w("unread_opt.toml", b"population = 4\ngenerations = 0\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\nend_stop = \"compliant\"\n[[variable]]\nparam = \"k_h\"\nmin = 1e4\nmax = 1e5\n[[objective]]\nmetric = \"rms_body_acc\"\n");
    w("listed_log.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [1e4, 2e4]\nscale = \"log\"\n");
    w("seed_unsampled.toml", b"seed = 7\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [1e4, 2e4]\n");
    w("choice_log.toml", b"population = 4\ngenerations = 0\n[baseline]\npreset = \"paper-bench\"\n[[variable]]\nparam = \"k_h\"\nvalues = [1e4, 2e4]\nscale = \"log\"\n[[objective]]\nmetric = \"rms_body_acc\"\n");
    w(
        "one_freq.csv",
        b"freq_hz,trad_body_acc,hvrs_body_acc,limited_body_acc\n0.1,0.6,0.6,0.6\n0.2,0.7,0.7,0.7\n",
    );
    w("stat_lh.toml", b"analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"l_h\"\nvalues = [0.005, 0.01]\n");
    w("stat_bump.toml", b"analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.vehicle]\nbump_stops = true\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n");
    w("freq_tyre.toml", b"[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"tyre\"\nvalues = [\"linear\", \"unilateral\"]\n");
    std::fs::create_dir_all(d.join("ro")).expect("ro");
}

/// (arguments with {D} for the fixture folder, text the message must contain)
const TABLE: &[(&str, &str)] = &[
    ("simulate --set m_s=-1", "vehicle.m_s = -1"),
    ("simulate --set m_u=0", "vehicle.m_u = 0"),
    ("simulate --set m_h=0", "hvrs.m_h = 0"),
    ("simulate --set k_s=nan", "vehicle.k_s = NaN"),
    ("simulate --set k_u=inf", "vehicle.k_u = inf"),
    ("simulate --set k_h=-3e4", "hvrs.k_h = -30000"),
    ("simulate --set c_u=-1", "vehicle.c_u = -1"),
    ("simulate --set d_u=0", "absorber.d_u = 0"),
    ("simulate --set d_u=1.5", "absorber.d_u = 1.5"),
    ("simulate --set r_d=5", "absorber.r_d = 5"),
    ("simulate --set c_s=1e9", "absorber.c_s = 1000000000"),
    ("simulate --set l_h=0", "hvrs.l_h = 0"),
    ("simulate --set l_h=-0.01", "hvrs.l_h = -0.01"),
    (
        "simulate --set inertance_split=2",
        "hvrs.inertance_split = 2",
    ),
    ("simulate --dt 0", "sim.dt = 0"),
    ("simulate --dt -1e-3", "sim.dt = -0.001"),
    ("simulate --t-end 0.0001", "sim.t_end = 0.0001"),
    ("simulate --t-end 1e12", "sim.t_end = 1000000000000"),
    (
        "simulate --t-end 2 --set t_warmup=1.9999",
        "sim.t_warmup = 1.9999 is out of range: must be < 1.9995 s, to leave a sample",
    ),
    (
        "simulate --set road.kind=bump --set road.height=0.05 --set road.length=0.5 --t-end 0.2",
        "sim.t_end = 0.2 is out of range: must be ≥ 0.63 s, to drive the bump",
    ),
    (
        "simulate --set road.kind=pothole --set road.height=0.05 --set road.length=0.5 --set t_warmup=1",
        "sim.t_warmup = 1 is out of range: must be ≤ 0.6 s, when the first pothole begins",
    ),
    (
        "simulate --set road.kind=sequence --set road.segments=C:200,step:1 --set road.height=0.02 --t-end 5",
        "sim.t_end = 5 is out of range: must be ≥ 12.06 s, to drive the whole sequence",
    ),
    ("simulate --method rk4 --set m_r=0", "RK4 stability limit"),
    (
        "simulate --set road.kind=step --set road.height=0 --set road.length=0.5",
        "road.height = 0 is out of range: must be ≠ 0 m: an obstacle of zero height is a flat road",
    ),
    ("simulate --method rk4 --dt 0.05", "RK4 stability limit"),
    (
        "simulate --method rk4 --dt 0.005",
        "sim.dt = 0.005 s is beyond the RK4 stability limit 4.3041e-3 s of this configuration (fastest mode λ = -444.3+444.3i 1/s, ISO 2631-1 W_k filter mode)",
    ),
    (
        "simulate --method rk4 --dt 0.004",
        "sim.dt = 0.004 s is beyond the RK4 accuracy limit 1.6924e-3 s of this configuration: its step is off the exact transition of the ISO 2631-1 W_k filter mode (λ = -444.3+444.3i 1/s) by 6.248e-1, more than 0.01",
    ),
    (
        "simulate --method rk4 --set end_stop=compliant --set k_stop=2e7 --set comfort=false --dt 0.002",
        "beyond the RK4 accuracy limit 1.1177e-3 s of this configuration: its step is off the exact transition of the contact-upper mode",
    ),
    (
        "simulate --dt 0.005 --set end_stop=compliant --set k_stop=2e15 --set c_stop=1e9",
        "sim.dt = 0.005 s is too long to follow the contact-",
    ),
    (
        "simulate --dt 0.005 --set end_stop=compliant --set k_stop=2e15",
        "sim.dt = 0.005 s samples the contact-upper mode, which rings at 1477000 Hz",
    ),
    (
        "simulate --set end_stop=compliant --set k_stop=1e8 --set l_h=0.002",
        "use dt ≤ 2.407e-4 s (at most 0.5 rad per step) or a softer hvrs.k_stop",
    ),
    (
        "simulate --set bump_stops=true --set k_bump=1e8",
        "bump-upper mode, which rings at",
    ),
    (
        "simulate --set bump_stops=true --set k_bump=1e300",
        "vehicle.k_bump = 1e300 is out of range: must be ≤ 2000000000000000 N/m",
    ),
    (
        "simulate --set k_h=1e18",
        "hvrs.k_h = 1000000000000000000 is out of range: must be ≤",
    ),
    (
        "freq --set k_s=1e-9",
        "vehicle.k_s = 0.000000001 is out of range: must be ≥",
    ),
    ("simulate --set period=0.0015", "control.period = 0.0015"),
    ("simulate --set pwm_levels=0", "control.pwm_levels = 0"),
    (
        "simulate --set duty_min=0.9 --set duty_max=0.5",
        "control.duty_max = 0.5",
    ),
    ("simulate --set nonsense=1", "unknown parameter 'nonsense'"),
    ("simulate --set k_h", "expected KEY=VALUE"),
    (
        "simulate --set k_h=abc",
        "hvrs.k_h = 'abc': expected a number",
    ),
    ("simulate --set seed=-4", "road.seed = '-4'"),
    ("simulate --set road.class=Z", "road.class = 'Z'"),
    ("simulate --set speed_kmh=0", "road.speed_kmh = 0"),
    (
        "simulate --set speed_kmh=1e9",
        "road.speed_kmh = 1000000000 is out of range: must be below 163600 km/h",
    ),
    ("simulate --method euler", "sim.method = 'euler'"),
    ("simulate --preset nope", "preset = 'nope'"),
    ("simulate --decimate 0", "--decimate = 0"),
    ("simulate {D}/unknown.toml", "unknown field `mass`"),
    ("simulate {D}/type.toml", "m_s"),
    ("simulate {D}/syntax.toml", "syntax.toml"),
    ("simulate {D}/binary.toml", "not a text file"),
    ("simulate {D}/missing.toml", "cannot read"),
    ("simulate {D}", "is a directory"),
    (
        "simulate --set road.kind=csv --set road.file={D}/empty.csv",
        "at least 2 data rows",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/binary.csv",
        "not a text file",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/feet.csv",
        "header field 'x (ft)': unit 'ft' is not one hvrs reads",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/back.csv",
        "line 4: distance 1 m is not greater",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/onecol.csv",
        "expected 2 columns",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/short.csv",
        "profile covers 1.000 m",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/nan.csv",
        "non-finite",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/words.csv",
        "line 3: 'ten,1' is not two numbers",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}",
        "is a directory",
    ),
    (
        "simulate --set road.kind=csv --set road.file={D}/none.csv",
        "cannot read",
    ),
    (
        "simulate --set road.kind=csv --set road.file=hvrs-no-such-profile.csv",
        "a relative path is read from the current folder",
    ),
    ("simulate --out {D}/nofolder/run.csv", "does not exist"),
    (
        "simulate --t-end 1e5 --out {D}/long.csv",
        "about 45 GB; at most 20 GB (44444444 samples): pass --decimate 3 or more",
    ),
    (
        "simulate --t-end 1e5 --decimate 2 --out {D}/long.mcap",
        "50000000 samples, about 50 GB; at most 20 GB (20000000 samples): pass --decimate 5 or more",
    ),
    (
        "simulate --out {D}/run.txt",
        "extension must be .csv or .mcap",
    ),
    ("simulate --out {D}", "is a directory"),
    (
        "simulate --t-end 1 --out {D}/mine.csv",
        "/mine.csv: exists and is not a file hvrs wrote (it begins 'time,my measurement",
    ),
    (
        "sweep {D}/ok.toml --out {D}/mine.csv",
        "mine.csv: exists and is not a file hvrs wrote",
    ),
    (
        "sweep {D}/ok.toml --out {D}/other.csv",
        "other.csv: holds the rows of another sweep (its first line '# hvrs-sweep v1 spec=0123456789abcdef",
    ),
    (
        "sweep {D}/ok.toml --out {D}/fake.parquet",
        "fake.parquet: exists and is not a table hvrs wrote",
    ),
    (
        "optimize {D}/opt.toml --out {D}/mine.csv",
        "mine.csv: exists and is not a file hvrs wrote",
    ),
    (
        "plot series {D}/trace.csv --columns z_s --out {D}/mine.svg",
        "mine.png: exists and is not a file hvrs wrote (it begins '�PNG",
    ),
    (
        "simulate --set road.kind=sine --set road.amplitude=0.01 --set road.frequency=1e9",
        "road.frequency = 1000000000 is out of range: must be below 1/(2 sim.dt) = 500 Hz",
    ),
    ("sweep {D}/empty_axis.toml --out {D}/o.csv", "is empty"),
    (
        "sweep {D}/huge.toml --out {D}/o.csv",
        "1000000000 configurations",
    ),
    ("sweep {D}/zero_count.toml --out {D}/o.csv", "count = 0"),
    (
        "sweep {D}/unmeasured.toml --out {D}/o.csv",
        "objectives[0]: settling_time is never measured in this sweep: the road (road.kind = iso-filtered) has no obstacle",
    ),
    (
        "optimize {D}/seed_opt.toml --out {D}/f.csv",
        "variable[0].param: road.seed is a setting of the run, not of the suspension",
    ),
    (
        "sweep {D}/sub/lines.toml --out {D}/f.csv",
        "unknown field `valuez`, expected one of `param`, `values`, `start`, `stop`, `count`, `step`, `scale`, `sample` (line 8, column 1)",
    ),
    (
        "sweep {D}/repeat.toml --out {D}/f.csv",
        "zipped configurations #0 and #2 are the same (k_h = 20000, c_h = 300)",
    ),
    (
        "optimize {D}/unmeasured_opt.toml --out {D}/f.csv",
        "constraint[0].expr: vdv_wk is never measured in this problem: the comfort metrics are off",
    ),
    (
        "sweep {D}/bad_axis.toml --out {D}/o.csv",
        "unknown parameter 'k_q'",
    ),
    (
        "sweep {D}/nonphys.toml --out {D}/o.csv",
        "vehicle.m_s = -100",
    ),
    (
        "sweep {D}/spec_typo.toml --out {D}/o.csv",
        "unknown field `sweep_size`",
    ),
    ("sweep --shard 3/2 --out {D}/o.csv", "must be < n = 2"),
    ("sweep --shard 1/0 --out {D}/o.csv", "n must be ≥ 1"),
    ("sweep --threads 0 --out {D}/o.csv", "--threads = 0"),
    (
        "sweep --threads 100000 --out {D}/o.csv",
        "--threads = 100000 is out of range: must be a whole number in 1..=4096",
    ),
    (
        "optimize --threads 4097 --out {D}/o.csv",
        "--threads = 4097",
    ),
    (
        "optimize {D}/sky_screen.toml --out {D}/o.csv",
        "baseline.control.law = skyhook: a semi-active law has no exact stationary RMS",
    ),
    ("bench --threads 5000", "--threads = 5000"),
    ("sweep --out {D}/o.txt", "use .csv or .parquet"),
    ("merge {D}/y.pareto.csv --out {D}/y.csv", "its Pareto front"),
    (
        "optimize {D}/opt.toml --out {D}/other.csv",
        "other.csv: holds the rows of a sweep (its first line '# hvrs-sweep v1 spec=0123456789abcdef",
    ),
    (
        "simulate --t-end 1 --out {D}/other.csv",
        "other.csv: holds the rows of a sweep or an optimisation, which this command's output would replace",
    ),
    (
        "freq --out {D}/one_row.csv",
        "holds the rows of a sweep or an optimisation",
    ),
    (
        "dyno --out {D}/other.csv",
        "holds the rows of a sweep or an optimisation",
    ),
    (
        "merge {D}/one_row.csv --out {D}/other.csv",
        "other.csv: holds the rows of another sweep (its first line '# hvrs-sweep v1 spec=0123456789abcdef",
    ),
    ("sweep {D}/z.pareto.csv --out {D}/z.csv", "would write over"),
    (
        "sweep {D}/w.csv.lock --out {D}/w.csv",
        "which this command reads",
    ),
    ("merge {D}/fake.parquet --out {D}/m.csv", "fake.parquet"),
    (
        "sweep {D}/ok.toml --out {D}/nofolder/o.csv",
        "does not exist",
    ),
    (
        "sweep {D}/ok.toml --resume --out {D}/not_sweep.csv",
        "not_sweep.csv: exists and is not a file hvrs wrote",
    ),
    (
        "merge {D}/not_sweep.csv --out {D}/m.csv",
        "not an hvrs sweep output",
    ),
    ("freq --f-min 0", "--f-min = 0"),
    ("freq --points 1", "--points = 1"),
    (
        "freq --preset paper-bench-skyhook",
        "control.law: 'skyhook' switches the damping with the state: the frequency response needs the passive law",
    ),
    (
        "freq --sweep {D}/many.toml --points 1000000 --out {D}/f.csv",
        "= 200000000 rows is out of range",
    ),
    (
        "plot heatmap {D}/not_sweep.csv --x a --y b --out {D}/h.svg",
        "not an hvrs sweep output",
    ),
    (
        "plot series {D}/not_sweep.csv --columns z --out {D}/h.svg",
        "column 't' is not in",
    ),
    (
        "plot heatmap {D}/not_sweep.csv --x k_h --y k_h --out {D}/h.svg",
        "--x and --y are both k_h",
    ),
    (
        "plot series /dev/zero --columns z_s --out {D}/h.svg",
        "/dev/zero: a line longer than 1 MiB",
    ),
    (
        "plot convergence --out {D}/c.svg {D}/nan.history.csv",
        "line 3: hypervolume = 'NaN' must be a finite number ≥ 0",
    ),
    (
        "plot convergence --out {D}/c.svg {D}/back.history.csv",
        "line 4: evaluations = 4 is fewer than the 8",
    ),
    (
        "plot pareto --out {D}/p.svg {D}/mixed/f.csv",
        "f.evals.csv: not of the run that wrote",
    ),
    (
        "plot pareto --out {D}/p.svg {D}/cut/f.csv",
        "the front's row #1 is not among the rows with the same rms_body_acc",
    ),
    (
        "plot series {D}/t_back.csv --columns z_s --out {D}/s.svg",
        "row 3 of column 't' is '0.001', expected a finite number above the row before (0.002)",
    ),
    (
        "plot series {D}/t_inf.csv --columns z_s --out {D}/s.svg",
        "row 2 of column 'z_s' is 'inf', expected a finite number",
    ),
    (
        "plot freq {D}/f_neg.csv --channel body_acc --out {D}/s.svg",
        "row 2 of column 'trad_body_acc' is '-1', expected a finite number ≥ 0",
    ),
    (
        "plot freq {D}/f_frac.csv --index 1 --channel body_acc --out {D}/s.svg",
        "row 2 of column 'index' is '1.5', expected a whole number ≥ 0",
    ),
    (
        "plot heatmap {D}/hm.csv --x k_h --y c_h --metric rms_body_acc --where m_h=0.25 --out {D}/h.svg",
        "hm.csv: m_h takes 0.2, 0.3",
    ),
    (
        "plot heatmap {D}/hm.csv --x rms_body_acc --y c_h --metric m_h --out {D}/h.svg",
        "--x rms_body_acc is not a swept parameter",
    ),
    (
        "plot heatmap {D}/hm.csv --x k_h --y c_h --metric rms_body_acc --where m_h=0.2 --where m_h=0.3 --out {D}/h.svg",
        "--where m_h is given twice",
    ),
    (
        "plot pareto --out {D}/p.svg {D}/sw/a.csv",
        "a.pareto.csv: not of the run that wrote",
    ),
    ("freq --dt 0.001", "--dt: freq does not use it"),
    (
        "freq --set road.class=D",
        "--set road.class: freq does not use [road] parameters",
    ),
    (
        "freq --sweep {D}/ok.toml --set k_h=1 --out {D}/f.csv",
        "--set with --sweep: the sweep spec gives every configuration",
    ),
    (
        "sweep {D}/stat_seed.toml --out {D}/s.csv",
        "axis[0].param: road.seed does not enter a stationary sweep",
    ),
    (
        "sweep {D}/stat_rk4.toml --out {D}/s.csv",
        "baseline.sim.method = \"rk4\" does not enter a stationary sweep",
    ),
    ("dyno --backlash 1", "--backlash = 1"),
    (
        "dyno --backlash 0.001 --set m_r=1e-6",
        "absorber.m_r = 0.000001 kg is too light for the rig with backlash at 1 Hz",
    ),
    (
        "dyno --backlash 0.001 --set m_r=0",
        "absorber.m_r = 0 kg is too light for the rig",
    ),
    (
        "dyno --backlash 0.001 --set m_h=1e-7",
        "hvrs.m_h = 0.0000001 kg is too light for the rig",
    ),
    ("dyno --figure {D}/nofolder/x", "output folder"),
    (
        "dyno --frequency 1e-9",
        "--frequency = 0.000000001 is out of range: must be in [0.05, 1000] Hz",
    ),
    ("reproduce --out {D}", "is not an earlier hvrs report"),
    (
        "plot freq {D}/one_freq.csv --index 3 --out {D}/f.svg",
        "one_freq.csv holds one configuration's responses (traditional, HVRS free and stroke-limited), not a sweep's",
    ),
    (
        "sweep {D}/repeat.toml --print-default",
        "--print-default prints the embedded default spec, not",
    ),
    (
        "optimize {D}/opt.toml --print-default",
        "--print-default prints the embedded default problem, not",
    ),
    (
        "sweep {D}/stat_lh.toml --out {D}/s.csv",
        "axis[0].param: hvrs.l_h does not enter a stationary sweep (the exact stationary RMS is the free linear system's",
    ),
    (
        "sweep {D}/stat_bump.toml --out {D}/s.csv",
        "baseline.vehicle.bump_stops = true does not enter a stationary sweep",
    ),
    (
        "freq --set bump_stops=true",
        "vehicle.bump_stops = true is not used: a frequency response is the linear system's",
    ),
    (
        "freq --sweep {D}/freq_tyre.toml --out {D}/f.csv",
        "axis[0].param: tyre does not enter a frequency response",
    ),
    (
        "simulate --decimate 5",
        "--decimate = 5 thins the time series of --out, and no --out is given",
    ),
    (
        "simulate --set road.height=0.1",
        "road.height = 0.1 is not used: the iso-filtered road does not read it",
    ),
    (
        "simulate --set road.kind=bump --set height=0.05 --set length=2 --seed 4",
        "road.seed = 4 is not used: the bump road does not read it",
    ),
    (
        "simulate {D}/kstop.toml",
        "kstop.toml: hvrs.k_stop = 1000000 is not used: the end stops are rigid",
    ),
    (
        "simulate --set kind=traditional --set c_h=300",
        "hvrs.c_h = 300 is not used: the traditional layout has no HVRS",
    ),
    (
        "simulate --set m_r=5 --set j_m=0.1",
        "absorber.j_m = 0.1 is not used: absorber.m_r is given directly",
    ),
    (
        "freq --set c_sky=1000",
        "control.c_sky = 1000 is not used: the passive law commands no duty",
    ),
    (
        "dyno --set k_stop=1e6",
        "--set hvrs.k_stop: dyno does not use it (the rig drives the HVRS node through m_h, k_h and c_h alone",
    ),
    (
        "dyno --open-circuit --set d_u=0.5",
        "--set absorber.d_u: dyno does not use it (--open-circuit disconnects the load resistor",
    ),
    (
        "simulate --set k_bump=1e6",
        "vehicle.k_bump = 1000000 is not used: the car has no bump stops",
    ),
    (
        "sweep {D}/unread_axis.toml --out {D}/s.csv",
        "axis[0].param: control.c_sky is read by no configuration",
    ),
    (
        "sweep {D}/unread_base.toml --out {D}/s.csv",
        "baseline.road.height = 0.05 is read by no configuration",
    ),
    (
        "sweep {D}/unread_seed.toml --out {D}/s.csv",
        "road_per_config = true gives each configuration its own road.seed, which no configuration reads",
    ),
    (
        "sweep {D}/unread_ref.toml --out {D}/s.csv",
        "reference: control.c_ground = 500 is not used",
    ),
    (
        "sweep {D}/unread_zip.toml --out {D}/s.csv",
        "axis[1].param: hvrs.c_stop is read by no configuration",
    ),
    (
        "sweep {D}/listed_log.toml --out {D}/s.csv",
        "axis[0].scale = \"log\" spaces a range (start, stop, count or step); listed values are taken as listed",
    ),
    (
        "sweep {D}/seed_unsampled.toml --out {D}/s.csv",
        "seed = 7 seeds the draws of sampled axes",
    ),
    (
        "optimize {D}/choice_log.toml --out {D}/o.csv",
        "variable[0].scale = \"log\" spaces the range between min and max",
    ),
    (
        "optimize {D}/unread_opt.toml --out {D}/o.csv",
        "baseline.hvrs.end_stop = compliant is read by no configuration: hvrs.l_h = inf",
    ),
];

/// Bad thread counts from the environment: (arguments, RAYON_NUM_THREADS, text of the message).
const ENV_TABLE: &[(&str, &str, &str)] = &[
    (
        "sweep --out {D}/o.csv",
        "100000",
        "RAYON_NUM_THREADS = '100000' is out of range",
    ),
    (
        "optimize --out {D}/o.csv",
        "two",
        "RAYON_NUM_THREADS = 'two'",
    ),
    ("bench", "-1", "RAYON_NUM_THREADS = '-1'"),
];

/// Bad inputs through the Python API (run when HVRS_PYTHON names an interpreter with hvrs
/// installed, as scripts/test.sh arranges): (call, text of the ValueError).
const PY_TABLE: &[(&str, &str)] = &[
    ("hvrs.simulate(m_s=-1)", "vehicle.m_s = -1"),
    ("hvrs.simulate(d_u=0)", "absorber.d_u = 0"),
    ("hvrs.simulate(l_h=0)", "hvrs.l_h = 0"),
    ("hvrs.simulate(dt=0)", "sim.dt = 0"),
    ("hvrs.simulate(t_end=1e-5)", "sim.t_end = 0.00001"),
    ("hvrs.simulate(t_end=0.0024, t_warmup=0.0023)", "sim.t_warmup = 0.0023"),
    (
        "hvrs.simulate(road__kind='bump', road__height=0.05, road__length=0.5, t_end=0.5)",
        "sim.t_end = 0.5 is out of range: must be ≥ 0.63 s",
    ),
    ("hvrs.simulate(method='rk4', m_r=0)", "RK4 stability limit"),
    ("hvrs.simulate(method='rk4', dt=0.005)", "W_k filter mode"),
    // A missing configuration file had been taken for a preset's name.
    (
        "hvrs.simulate('nowhere/run.toml')",
        "cannot read nowhere/run.toml: No such file",
    ),
    (
        "hvrs.evaluate('paper-bench', {'l_h': [0.005, 0.01]}, analysis='stationary')",
        "points[0]: hvrs.l_h does not enter a stationary sweep (the exact stationary RMS is the free linear system's",
    ),
    (
        "hvrs.evaluate({'preset': 'paper-bench', 'tyre': 'unilateral'}, {'k_h': [2e4, 3e4]}, analysis='stationary')",
        "baseline.tyre = unilateral does not enter a stationary sweep",
    ),
    (
        "hvrs.simulate(method='rk4', dt=0.003, l_h=0.01)",
        "beyond the RK4 accuracy limit 1.6924e-3 s",
    ),
    (
        "hvrs.simulate(end_stop='compliant', k_stop=2e15, c_stop=1e9, dt=0.005)",
        "sim.dt = 0.005 s is too long to follow",
    ),
    (
        "hvrs.simulate(end_stop='compliant', k_stop=1e8, l_h=0.002)",
        "samples the contact-upper mode, which rings at 330.5 Hz",
    ),
    ("hvrs.simulate(nonsense=1)", "unknown parameter 'nonsense'"),
    ("hvrs.simulate('nope')", "preset = 'nope'"),
    ("hvrs.simulate(road=__import__('numpy').zeros(3))", "road: 3 heights given"),
    ("hvrs.simulate(road='abc')", "road: expected a dict of road parameters or a 1-D array"),
    ("hvrs.simulate(t_end=2, road=__import__('numpy').zeros(2001, dtype=complex))", "road: heights must be real numbers in m, got complex values"),
    ("hvrs.simulate(decimate=0)", "decimate = 0"),
    ("hvrs.simulate(record=False, decimate=5)", "decimate = 5 thins the recorded series, and record=False records none"),
    ("hvrs.sweep('[baseline]\\npreset = \"paper-bench\"\\n[[axis]]\\nparam = \"k_h\"\\nvalues = []\\n')", "is empty"),
    ("hvrs.sweep(None, shard=(3, 2))", "must be < n = 2"),
    ("hvrs.sweep('/dev/zero')", "/dev/zero is larger than 4 MB: not a configuration file"),
    ("hvrs.sweep('no_such_spec.toml')", "cannot read no_such_spec.toml"),
    ("hvrs.sweep(3)", "spec: expected TOML text or a path to a .toml file, got int"),
    ("hvrs.sweep(None, threads=0)", "threads = 0"),
    ("hvrs.sweep(None, threads=100000)", "threads = 100000"),
    ("hvrs.sweep(None, threads=True)", "threads: expected a whole number in 1..=4096, got bool"),
    ("hvrs.sweep(None, shard=(True, 2))", "shard[0]: expected a whole number"),
    (
        "__import__('hvrs.distributed').distributed.sweep(None, None, shards=True)",
        "shards: expected a whole number in 1..=4294967296, got bool",
    ),
    (
        "__import__('hvrs.distributed').distributed.sweep('no_such_spec.toml', None, shards=2)",
        "cannot read no_such_spec.toml",
    ),
    (
        "hvrs.stationary_rms('paper-bench-skyhook')",
        "control.law: 'skyhook' switches the damping",
    ),
    (
        "__import__('os').environ.__setitem__('RAYON_NUM_THREADS', '100000') or hvrs.sweep(None)",
        "RAYON_NUM_THREADS = '100000'",
    ),
    ("hvrs.freq_response(freqs=[0.0])", "every frequency"),
    (
        "hvrs.stationary_rms('paper-bench', l_h=float('inf'), method='rk4')",
        "method: stationary_rms does not use sim.method",
    ),
    (
        "hvrs.freq_response('paper-bench', [1.0], t_end=3.0)",
        "t_end: freq_response does not use sim.t_end",
    ),
    ("hvrs.freq_response(freqs=['a'])", "freqs: expected an iterable of frequencies in Hz"),
    ("hvrs.freq_response(freqs=[[1.0, 2.0]])", "freqs: expected a 1-D list"),
    ("hvrs.freq_response(stroke_limited=True, l_s='x')", "l_s: expected a stroke in m, got str"),
    ("hvrs.freq_response(l_s=0.05)", "l_s = 0.05 is the stroke of the stroke-limited response, and stroke_limited is False"),
    ("hvrs.freq_response(stroke_limited='no')", "stroke_limited: expected True or False, got str"),
    ("hvrs.simulate(energy_audit='no')", "energy_audit: expected True or False, got str 'no'"),
    ("hvrs.simulate(record=0)", "record: expected True or False, got int"),
    ("hvrs.sweep(None, as_pandas='no')", "as_pandas: expected True or False"),
    ("hvrs.evaluate('paper-bench', {'k_h': [2e4]}, as_pandas=1)", "as_pandas: expected True or False"),
    ("hvrs.optimize(resume='yes')", "resume: expected True or False, got str"),
    ("hvrs.stationary_rms(l_h=0.005)", "l_h: stationary_rms does not use hvrs.l_h = 0.005 (the exact stationary RMS is the free linear system's"),
    ("hvrs.stationary_rms(tyre='unilateral')", "tyre: stationary_rms does not use tyre = unilateral"),
    ("hvrs.freq_response(tyre='unilateral')", "tyre: freq_response does not use tyre = unilateral"),
    ("hvrs.optimize(resume=True)", "resume=True continues the files of out, and no out is given"),
    (
        "hvrs.freq_response('paper-bench-skyhook', [1.0])",
        "control.law: 'skyhook' switches the damping",
    ),
    ("hvrs.stationary_rms(road__kind='sine', road__amplitude=0.01, road__frequency=1.0)", "needs the iso-filtered road"),
    ("hvrs.simulate(road__height=0.1)", "road.height = 0.1 is not used: the iso-filtered road"),
    ("hvrs.simulate(t_end=1, seed=3, road=__import__('numpy').zeros(1001))", "road.seed = 3 is not used: the heights given as road are the road"),
    ("hvrs.freq_response('paper-bench', [1.0], k_stop=1e6)", "hvrs.k_stop = 1000000 is not used"),
    ("hvrs.stationary_rms(law='passive', c_ground=1.0)", "control.c_ground = 1 is not used"),
    ("hvrs.evaluate('paper-bench', {'c_sky': [1e3, 2e3]})", "points[0]: control.c_sky is read by no configuration"),
    ("hvrs.evaluate({'preset': 'paper-bench', 'road.harmonics': 10}, {'k_h': [2e4]})", "baseline.road.harmonics = 10 is read by no configuration"),
];

/// The error is one line, followed (for a TOML file) only by the excerpt that shows the
/// place: a gutter, the source line, a caret.
fn one_line_with_excerpt(err: &str) -> bool {
    let mut lines = err.trim_end().lines();
    let first = lines.next().unwrap_or("");
    first.starts_with("hvrs: error: ")
        && lines.all(|l| {
            l.trim_start().starts_with('|')
                || l.split_once(" | ")
                    .is_some_and(|(n, _)| n.trim().parse::<u32>().is_ok())
        })
}

fn run_case(args: &str, d: &Path) -> Output {
    let argv: Vec<String> = args
        .split_whitespace()
        .map(|a| a.replace("{D}", &d.display().to_string()))
        .collect();
    Command::new(bin()).args(&argv).output().expect("run")
}

#[test]
fn every_bad_input_is_one_line_exit_2_and_leaves_nothing() {
    let d = tmpdir("table");
    fixtures(&d);
    let before = listing(&d);
    let mut tried = 0;
    for (args, want) in TABLE {
        let o = run_case(args, &d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args}: {err}");
        assert!(one_line_with_excerpt(&err), "{args}: one line, got {err}");
        assert!(err.contains(want), "{args}: expected '{want}' in {err}");
        assert!(!err.contains("panicked"), "{args}");
        assert_eq!(listing(&d), before, "{args} left a file behind");
        tried += 1;
    }
    for (args, threads, want) in ENV_TABLE {
        let argv = args.replace("{D}", &d.display().to_string());
        let o = Command::new(bin())
            .args(argv.split_whitespace())
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args} with {threads}: {err}");
        assert!(
            one_line_with_excerpt(&err) && err.contains(want),
            "{args}: {err}"
        );
        assert_eq!(listing(&d), before, "{args} left a file behind");
        tried += 1;
    }
    // An unwritable folder (permission bits bind only non-root users) and a full disk.
    let ro = d.join("ro");
    let mut perm = std::fs::metadata(&ro).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).expect("chmod");
    let o = Command::new(bin())
        .args(["simulate", "--t-end", "0.1", "--out"])
        .arg(ro.join("x.csv"))
        .output()
        .expect("run");
    if o.status.code() == Some(2) {
        assert!(String::from_utf8_lossy(&o.stderr).contains("cannot write in folder"));
        tried += 1;
    }
    // File-size limit with SIGXFSZ ignored: writes fail with EFBIG, as on a full disk.
    let full = d.join("full.csv");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 16; exec '{}' simulate --t-end 5 --out '{}'",
            bin(),
            full.display()
        ))
        .output()
        .expect("sh");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "full disk: {err}");
    assert!(
        err.contains("cannot write") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    assert!(
        !full.exists() && listing(&d).iter().all(|f| !f.contains("full.csv")),
        "no partial output: {:?}",
        listing(&d)
    );
    tried += 1;
    let mut python = 0;
    if let Ok(py) = std::env::var("HVRS_PYTHON") {
        for (call, want) in PY_TABLE {
            let code = format!("import hvrs\ntry:\n    {call}\nexcept ValueError as e:\n    print(e); raise SystemExit(2)\n");
            let o = Command::new(&py)
                .arg("-c")
                .arg(&code)
                .current_dir(&d)
                .output()
                .expect("python");
            let msg = String::from_utf8_lossy(&o.stdout);
            assert_eq!(
                o.status.code(),
                Some(2),
                "{call}: {msg} {}",
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(
                msg.contains(want) && msg.trim_end().lines().count() == 1,
                "{call}: expected '{want}' in {msg}"
            );
            python += 1;
        }
        assert_eq!(listing(&d), before, "Python calls left a file behind");
    }
    report(
        "bad-inputs",
        &format!(
            "bad inputs tried: {} ({tried} CLI/TOML/CSV/output, {python} Python API): one line, exit code 2 or ValueError, no file left, no panic",
            tried + python
        ),
    );
}

/// A small xorshift generator: the fuzzer is deterministic for a seed.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[axis]]",
    "\"",
    "inf",
    "nan",
    "-1e308",
    "1e400",
    "0",
    "-0",
    "preset",
    "\"paper-bench\"",
    "k_h",
    "values = []",
    "count = 18446744073709551615",
    "\n",
    ",",
    "#",
    "\u{0}",
    "é",
    "start = 1.0",
    "stop = -1.0",
    "scale = \"log\"",
    "sample = \"lhs\"",
];

fn mutate(rng: &mut Rng, seed: &str) -> String {
    let mut s: Vec<char> = seed.chars().collect();
    for _ in 0..=rng.below(6) {
        match rng.below(5) {
            0 if !s.is_empty() => {
                let i = rng.below(s.len());
                s.remove(i);
            }
            1 => {
                let i = rng.below(s.len() + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                for (k, c) in t.chars().enumerate() {
                    s.insert(i + k, c);
                }
            }
            2 if !s.is_empty() => {
                let i = rng.below(s.len());
                s[i] = char::from_u32((rng.next() % 0x80) as u32).unwrap_or('x');
            }
            3 if !s.is_empty() => s.truncate(rng.below(s.len())),
            _ => {
                let i = rng.below(s.len() + 1);
                s.insert(i, char::from(b'0' + (rng.next() % 10) as u8));
            }
        }
    }
    s.into_iter().collect()
}

/// Inputs the fuzzer once crashed on: replayed first, every run.
const REGRESSIONS: &[&str] = &[
    // A sampled second axis overflowed the per-axis seed multiplication (fixed: wrapping_mul).
    // A sweep without axes indexed axes[0] (fixed: it is its baseline alone).
    "[baseline]\npreset = \"paper-bench\"\n",
    "[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"m_r\"\nstart = 0.30\nstop = 60.0\nstep = 20.0\n[[axis]]\nparam = \"k_h\"\nsample = \"lhs\"\nstart = 1e4\nstop = 5e4\ncount = 4\n",
];

fn fuzz(name: &str, seeds: &[&str], target: &dyn Fn(&str)) -> (u64, f64) {
    for r in REGRESSIONS {
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| target(r))).is_err() {
            panic!("{name}: regression input panics again: {r:?}");
        }
    }
    let secs: f64 = std::env::var("HVRS_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3.0);
    let mut rng = Rng(0x5EED_0000 ^ name.len() as u64);
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed() < Duration::from_secs_f64(secs) {
        let pick = rng.below(seeds.len());
        let input = mutate(&mut rng, seeds[pick]);
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| target(&input))).is_err() {
            panic!("{name}: panic on input {input:?}");
        }
        n += 1;
    }
    (n, start.elapsed().as_secs_f64())
}

const CONFIG_SEEDS: &[&str] = &[
    "preset = \"paper-bench\"\n[hvrs]\nk_h = 40000.0\nl_h = 0.01\n[road]\nkind = \"sine\"\namplitude = 0.01\nfrequency = 2.0\n[sim]\nt_end = 1.0\n",
    "kind = \"traditional\"\n[vehicle]\nm_s = 300.0\nm_u = 40.0\nk_s = 2e4\nk_u = 1.8e5\nc_u = 50.0\n[absorber]\nc_s = 1200.0\nm_r = 50.0\ni_r = 16.0\nr_g = 0.03\nk_e = 0.05\nk_t = 0.4\nr_m = 1.0\nr_r = 20.0\n[sim]\ndt = 0.001\nt_end = 1.0\n",
    "preset = \"paper-bench-skyhook\"\n[control]\npwm_levels = 8\nduty_min = 0.1\nperiod = 0.002\n",
];

const SWEEP_SEEDS: &[&str] = &[
    "analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nstart = 1e4\nstop = 1e5\ncount = 3\nscale = \"log\"\n",
    "combine = \"zip\"\n[baseline]\npreset = \"paper-bench\"\n[reference]\nkind = \"traditional\"\n[[axis]]\nparam = \"c_h\"\nvalues = [100.0, 200.0]\n[[axis]]\nparam = \"l_h\"\nvalues = [\"inf\", 0.01]\n",
    "[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"m_r\"\nstart = 0.0\nstop = 60.0\nstep = 20.0\n[[axis]]\nparam = \"k_h\"\nsample = \"lhs\"\nstart = 1e4\nstop = 5e4\ncount = 4\n",
];

const CSV_SEEDS: &[&str] = &[
    "distance,height\n0,0\n1,0.001\n2,-0.002\n3,0.0005\n",
    "# measured\n0;0\n0.5;0.01\n1.0;0.02\n",
    "0\t0\n10\t1e-3\n20\t-1e-3\n",
];

#[test]
fn fuzzed_configs_sweeps_and_road_csvs_never_panic() {
    let (n1, t1) = fuzz("config", CONFIG_SEEDS, &|s| {
        if let Ok(raw) = hvrs_model::RawConfig::from_toml(s) {
            if let Ok(cfg) = hvrs_model::Config::from_raw(&raw) {
                let _ = cfg.describe();
            }
        }
    });
    let (n2, t2) = fuzz("sweep", SWEEP_SEEDS, &|s| {
        if let Ok(sw) = hvrs_sweep::Sweep::from_toml(s) {
            for i in 0..sw.count.min(3) {
                let _ = sw.config_at(i);
            }
        }
    });
    let (n3, t3) = fuzz("road-csv", CSV_SEEDS, &|s| {
        if let Ok(p) = hvrs_model::road::Profile::parse(s) {
            let _ = p.resample(10.0, 0.01, 20);
        }
    });
    // The readers of sweep tables: a partial file resumed, shards merged, tables read back.
    let d = tmpdir("fuzz-tables");
    let spec_text = "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.2\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4, 4e4]\n[[axis]]\nparam = \"l_h\"\nvalues = [0.01, \"inf\"]\n";
    let spec = d.join("s.toml");
    std::fs::write(&spec, spec_text).expect("spec");
    let whole = d.join("whole.csv");
    let o = Command::new(bin())
        .args(["sweep", "--quiet", "--out"])
        .arg(&whole)
        .arg(&spec)
        .output()
        .expect("sweep");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(&whole).expect("table");
    let sweep = hvrs_sweep::Sweep::from_toml(spec_text).expect("sweep");
    let range = 0..sweep.count;
    let (f, out) = (d.join("f.csv"), d.join("o.csv"));
    let partial = hvrs_sweep::sink::partial_path(&out);
    let seeds = [table.as_str()];
    let (n4, t4) = fuzz("partial", &seeds, &|t| {
        std::fs::write(&partial, t).expect("partial");
        let _ = std::fs::remove_file(&out);
        let _ = hvrs_sweep::sink::Sink::resume(&out, &sweep, &range);
    });
    let (n5, t5) = fuzz("merge", &seeds, &|t| {
        std::fs::write(&f, t).expect("shard");
        let _ = hvrs_sweep::merge::merge(std::slice::from_ref(&f), &d.join("m.csv"));
        if let Ok(r) = hvrs_sweep::table::TableReader::open(&f) {
            for rec in r {
                let _ = rec;
            }
        }
    });
    println!("fuzz: config {n1} inputs in {t1:.1} s, sweep {n2} in {t2:.1} s, road CSV {n3} in {t3:.1} s, partial {n4} in {t4:.1} s, merge {n5} in {t5:.1} s");
    report(
        "fuzz",
        &format!("fuzzing: {:.0} s, {} executions (config {n1}, sweep spec {n2}, road CSV {n3}, partial file {n4}, merge and table reader {n5}), 0 crashes", t1 + t2 + t3 + t4 + t5, n1 + n2 + n3 + n4 + n5),
    );
    assert!(n1 > 100 && n2 > 10 && n3 > 100 && n4 > 10 && n5 > 10);
}

#[test]
fn a_sweep_with_a_known_fraction_of_diverging_roads_completes_with_the_right_counts() {
    let d = tmpdir("diverge");
    // A measured profile that blows up: heights of 1e300 m overflow the tyre force to infinity.
    let mut bad = String::from("distance,height\n");
    let mut good = bad.clone();
    for i in 0..=400 {
        let x = i as f64;
        good.push_str(&format!("{x},{}\n", 0.002 * (x / 3.0).sin()));
        bad.push_str(&format!("{x},{}\n", if i > 50 { 1e300 } else { 0.0 }));
    }
    // Copies under their own names: a sweep refuses a value given twice.
    for (name, text) in [
        ("good", &good),
        ("bad", &bad),
        ("good2", &good),
        ("bad2", &bad),
        ("good3", &good),
    ] {
        std::fs::write(d.join(format!("{name}.csv")), text).expect("w");
    }
    let file = |name: &str| d.join(format!("{name}.csv")).display().to_string();
    let spec = format!(
        "[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"{g}\"\n[baseline.sim]\nt_end = 10.0\n[[axis]]\nparam = \"road.file\"\nvalues = [\"{g}\", \"{b}\", \"{g2}\", \"{b2}\", \"{g3}\"]\n[[axis]]\nparam = \"k_h\"\nvalues = [20000.0, 30000.0, 40000.0, 50000.0]\n",
        g = file("good"),
        b = file("bad"),
        g2 = file("good2"),
        b2 = file("bad2"),
        g3 = file("good3"),
    );
    std::fs::write(d.join("s.toml"), spec).expect("w");
    let out = d.join("o.csv");
    let o = Command::new(bin())
        .args(["sweep", "--quiet", "--out"])
        .arg(&out)
        .arg(d.join("s.toml"))
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("csv");
    let diverged = text
        .lines()
        .filter(|l| l.contains("diverged: diverged at t = "))
        .count();
    let ok = text.lines().skip(2).filter(|l| l.contains(",ok,")).count();
    assert_eq!(
        (diverged, ok),
        (8, 12),
        "2 of 5 roads diverge for each of 4 k_h"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("12 ok, 8 diverged"));
}
