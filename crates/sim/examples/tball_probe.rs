//! Probes the T-ball reward landscape: runs the demonstration swing and simple
//! perturbations of it (time-scaled, amplitude-scaled, contact-height-shifted, faster bat)
//! and prints hit, distance p_x, tracking error and acceleration cost.
//!
//! `cargo run --release -p motorskill-sim --example tball_probe [-- <urdf>]`

use motorskill_sim::tball::{
    DemoParams, JointTrajectory, SwingDesign, TballConfig, TballSim, demonstration_swing,
};

fn report(name: &str, sim: &TballSim, traj: &JointTrajectory) {
    match sim.episode(traj, false) {
        Ok(ep) => {
            let cost: f64 = traj.acceleration_cost().iter().sum();
            let c = ep.contact.as_ref();
            println!(
                "{name:<28} hit={:<5} link={:<10} p_x={:>6.2} m  v={:?}  bat_speed={:>5.2}  from_tip={:>5.3}  dz={:>6.3}  track_rms={:.4} max={:.4} sat={} acc_cost={:.0} steps={}",
                ep.hit,
                c.map(|c| c.link.as_str()).unwrap_or("-"),
                ep.distance,
                ep.ball_velocity.map(|v| [
                    (v[0] * 100.0).round() / 100.0,
                    (v[1] * 100.0).round() / 100.0,
                    (v[2] * 100.0).round() / 100.0
                ]),
                c.and_then(|c| c.bat_speed).unwrap_or(f64::NAN),
                c.and_then(|c| c.from_tip).unwrap_or(f64::NAN),
                c.and_then(|c| c.height_offset).unwrap_or(f64::NAN),
                ep.tracking_rms,
                ep.tracking_max,
                ep.saturated,
                cost,
                ep.physics_steps
            );
        }
        Err(e) => println!("{name:<28} error: {e}"),
    }
}

fn scaled(design: &SwingDesign, time: f64, amp: f64) -> SwingDesign {
    let mut d = design.clone();
    d.t_down *= time;
    d.t_follow *= time;
    for j in 0..7 {
        d.start[j] = d.contact[j] + amp * (design.start[j] - design.contact[j]);
        d.end[j] = d.contact[j] + amp * (design.end[j] - design.contact[j]);
        d.contact_velocity[j] = design.contact_velocity[j] * amp / time;
    }
    d
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| motorskill_sim::tball::DEFAULT_URDF.to_string());
    let urdf = std::fs::read_to_string(&path)?;
    let mut config = TballConfig::default();
    if let Ok(w) = std::env::var("TBALL_OMEGA") {
        config.gains.omega = [w.parse()?; 7];
    }
    if let Ok(dt) = std::env::var("TBALL_DT") {
        config.physics_dt = dt.parse()?;
    }
    if std::env::var("TBALL_NO_CCD").is_ok() {
        config.ball_ccd = false;
    }
    if let Ok(f) = std::env::var("TBALL_FF") {
        config.gains.feedforward = f.parse()?;
    }
    let mut demo_params = DemoParams::default();
    if let Ok(dz) = std::env::var("TBALL_DZ") {
        demo_params.contact_height_offset = dz.parse()?;
    }
    if let Ok(v) = std::env::var("TBALL_SPEED") {
        demo_params.bat_speed = v.parse()?;
    }
    let sim = TballSim::with_demo_params(&urdf, config.clone(), &demo_params)?;
    println!("joints: {:?}", sim.joint_names());
    println!("nominal inertia: {:?}", sim.nominal_inertia());
    let d = sim.demo_design();
    println!(
        "demo contact pose: {:?}\nstart: {:?}\nend: {:?}\ncontact vel: {:?}",
        d.contact, d.start, d.end, d.contact_velocity
    );
    println!(
        "sweet spot at contact pose: {:?}",
        sim.sweet_spot(&d.contact)
    );
    let demo = demonstration_swing(&sim);
    report("demo (tracked)", &sim, &demo);
    if let Ok(n) = std::env::var("TBALL_TIME") {
        // CPU time (not wall time) of n episodes, read from /proc/self/stat (Linux).
        let n: usize = n.parse()?;
        let cpu = || -> f64 {
            let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
            let f: Vec<&str> = stat
                .rsplit(')')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .collect();
            let ticks = |i: usize| {
                f.get(i)
                    .and_then(|v| v.parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            };
            (ticks(11) + ticks(12)) / 100.0
        };
        let (c0, w0) = (cpu(), std::time::Instant::now());
        let mut steps = 0;
        for _ in 0..n {
            steps += sim.episode(&demo, false)?.physics_steps;
        }
        let (c, w) = (cpu() - c0, w0.elapsed().as_secs_f64());
        println!(
            "{n} episodes: cpu {:.2} ms/episode, wall {:.2} ms/episode, {:.0} physics steps/s (cpu)",
            1e3 * c / n as f64,
            1e3 * w / n as f64,
            steps as f64 / c
        );
    }
    // The same swing with perfect-ish tracking (high gains, full feedforward).
    let mut stiff = config.clone();
    stiff.gains.omega = [80.0; 7];
    stiff.gains.feedforward = 1.0;
    let stiff_sim = TballSim::with_demo_params(&urdf, stiff, &demo_params)?;
    report("demo (stiff controller)", &stiff_sim, &demo);
    for time in [0.7, 0.8, 0.9, 1.1] {
        report(
            &format!("time x{time}"),
            &sim,
            &scaled(d, time, 1.0).trajectory(0.01),
        );
    }
    for amp in [0.8, 0.9, 1.1, 1.2] {
        report(
            &format!("amplitude x{amp}"),
            &sim,
            &scaled(d, 1.0, amp).trajectory(0.01),
        );
    }
    for (off, speed) in [
        (0.0, 6.0),
        (0.02, 6.0),
        (0.03, 6.0),
        (0.04, 6.0),
        (0.02, 8.0),
        (0.03, 8.0),
        (0.03, 10.0),
    ] {
        let p = DemoParams {
            contact_height_offset: off,
            bat_speed: speed,
            ..DemoParams::default()
        };
        let s = TballSim::with_demo_params(&urdf, config.clone(), &p)?;
        report(
            &format!("design dz={off} v={speed}"),
            &s,
            &demonstration_swing(&s),
        );
        if std::env::var("TBALL_STIFF").is_ok() {
            let stiff = TballConfig {
                gains: motorskill_sim::tball::ControllerGains {
                    omega: [80.0; 7],
                    zeta: [1.0; 7],
                    feedforward: 1.0,
                },
                ..config.clone()
            };
            report(
                &format!("  (stiff) dz={off} v={speed}"),
                &TballSim::with_demo_params(&urdf, stiff, &p)?,
                &demonstration_swing(&s),
            );
        }
    }
    Ok(())
}
