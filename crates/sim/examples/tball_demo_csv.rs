//! Prints the T-ball's demonstration swing (paper Section 5.2, `demonstration_swing`) as
//! the CSV of a task file's `[demo]`: header `t` then the arm's URDF joint names, one row
//! per policy step. `tasks/tball_demo.csv` is its output (`cargo run --example
//! tball_demo_csv > tasks/tball_demo.csv`; `crates/experiments/tests/skill_tasks.rs` checks they agree).

use motorskill_sim::tball::{ARM7_URDF, TballConfig, TballSim, demonstration_swing};

fn main() {
    let sim = match TballSim::from_urdf_str(ARM7_URDF, TballConfig::default()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let demo = demonstration_swing(&sim);
    let mut out = String::from("t");
    for n in sim.joint_names() {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for (k, q) in demo.q.iter().enumerate() {
        out.push_str(&format!("{}", k as f64 * demo.dt));
        for v in q {
            out.push_str(&format!(",{v}"));
        }
        out.push('\n');
    }
    print!("{out}");
}
