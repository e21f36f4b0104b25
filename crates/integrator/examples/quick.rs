use hvrs_integrator::{lyapunov, simulate};
use hvrs_model::{presets, Config};
fn main() {
    for name in [
        "paper-bench-traditional",
        "paper-bench",
        "paper-bench-skyhook",
    ] {
        let mut raw = presets::preset(name).unwrap();
        for lh in ["0.01", "inf"] {
            raw.set_str("l_h", lh).unwrap();
            raw.set_str("energy_audit", "true").unwrap();
            let cfg = Config::from_raw(&raw).unwrap();
            let t = std::time::Instant::now();
            let r = simulate(&cfg).unwrap();
            let m = r.metrics;
            println!("{name} l_h={lh}: acc {:.4} load {:.4} sd {:.5} Fr {:.1} stop {:.3} impacts {} Eimp {:.2} P {:.2} duty {:.3} ({:?}) audit {:?}", m.rms_body_acc, m.rms_rel_dynamic_load, m.rms_suspension_deflection, m.rms_inertial_force, m.stop_time_fraction, m.impacts, m.impact_energy, m.mean_power, m.duty_mean, t.elapsed(), r.audit);
            if let Ok(s) = lyapunov::stationary_rms(&cfg) {
                println!("   stationary {:?}", s);
            }
        }
    }
}
