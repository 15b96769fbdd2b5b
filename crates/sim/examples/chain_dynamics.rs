//! The dynamics of a URDF chain ([`motorskill_sim::chain`]) at given states, and a free
//! integration under given torques, as JSON, for cross-checking against another simulator
//! (`tests/mujoco_chain_crosscheck.py`).
//!
//! ```text
//! echo '{"urdf": "robots/ur5/ur5.urdf", "tool": "tool0", "base": null, "gravity": 9.81,
//!        "queries": [{"q": [0, -1, 1, 0, 0.5, 0], "qd": [0, 0, 0, 0, 0, 0]}]}' |
//!     cargo run --quiet --example chain_dynamics
//! ```
//!
//! Input (stdin): `urdf` (path), `tool`, optional `base` (null: the URDF's root),
//! optional `gravity` (m/s², along −z; default 9.81), optional `queries`: each `q` with
//! optional `qd`, `qdd` (default zeros); optional `simulate`: `q0`, optional `qd0`,
//! `dt`, optional `damping` (default 0), and either `torques` (one row per step, held
//! over it) or `steps` (zero torque). The simulation integrates `M q̈ = τ − h − d q̇`
//! semi-implicitly (velocity first) as `ChainSim::episode` does, without its limits.
//!
//! Output (stdout): `{"joint_names", "body_masses", "queries": [{"mass" (row-major),
//! "bias" (h = C q̇ + g), "inverse" (τ for q̈), "tool_pose" (4x4 row-major)}],
//! "simulate": {"q", "qd"}}` (rows from t = 0). Errors: one line on stderr, exit 2.

use std::io::Read as _;

use motorskill_sim::chain::{Chain, Dynamics};
use serde::{Deserialize, Serialize};

/// The input (a `null` field counts as absent).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    urdf: Option<String>,
    tool: Option<String>,
    base: Option<String>,
    gravity: Option<f64>,
    queries: Option<Vec<Query>>,
    simulate: Option<Simulate>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    q: Option<Vec<f64>>,
    qd: Option<Vec<f64>>,
    qdd: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Simulate {
    q0: Option<Vec<f64>>,
    qd0: Option<Vec<f64>>,
    dt: Option<f64>,
    damping: Option<f64>,
    torques: Option<Vec<Vec<f64>>>,
    steps: Option<f64>,
}

#[derive(Serialize)]
struct Output {
    joint_names: Vec<String>,
    body_masses: Vec<f64>,
    queries: Vec<QueryOut>,
    #[serde(skip_serializing_if = "Option::is_none")]
    simulate: Option<SimulateOut>,
}

#[derive(Serialize)]
struct QueryOut {
    mass: Vec<f64>,
    bias: Vec<f64>,
    inverse: Vec<f64>,
    tool_pose: Vec<f64>,
}

#[derive(Serialize)]
struct SimulateOut {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
}

/// `v` as a joint vector of the chain's `n` joints.
fn vector(v: Vec<f64>, what: &str, n: usize) -> Result<Vec<f64>, String> {
    if v.len() != n {
        return Err(format!(
            "`{what}` has {} numbers, the chain {n} joints",
            v.len()
        ));
    }
    Ok(v)
}

/// An optional joint vector, zeros when absent.
fn joints(v: Option<Vec<f64>>, what: &str, n: usize) -> Result<Vec<f64>, String> {
    v.map_or(Ok(vec![0.0; n]), |v| vector(v, what, n))
}

fn run() -> Result<String, String> {
    let mut text = String::new();
    std::io::stdin()
        .read_to_string(&mut text)
        .map_err(|e| format!("stdin: {e}"))?;
    let input: Input = serde_json::from_str(&text).map_err(|e| format!("JSON: {e}"))?;
    let path = input.urdf.ok_or("`urdf` is missing")?;
    let tool = input.tool.ok_or("`tool` is missing")?;
    let urdf = std::fs::read_to_string(&path).map_err(|e| format!("{path}: {e}"))?;
    let chain =
        Chain::from_urdf_str(&urdf, input.base.as_deref(), &tool).map_err(|e| e.to_string())?;
    let g = input.gravity.unwrap_or(9.81);
    let n = chain.dof();
    let mut dynamics = Dynamics::default();
    let mut queries = Vec::new();
    for query in input.queries.unwrap_or_default() {
        let q = vector(query.q.ok_or("a query needs `q`")?, "q", n)?;
        let (qd, qdd) = (joints(query.qd, "qd", n)?, joints(query.qdd, "qdd", n)?);
        dynamics.update(&chain, &q);
        let (mut bias, mut tau) = (vec![0.0; n], vec![0.0; n]);
        dynamics.bias(&chain, &qd, g, &mut bias);
        dynamics.inverse(&chain, &qd, &qdd, g, &mut tau);
        let pose = chain.tool_pose(&q).to_homogeneous();
        queries.push(QueryOut {
            mass: dynamics.mass.transpose().iter().copied().collect(),
            bias,
            inverse: tau,
            tool_pose: pose.transpose().iter().copied().collect(),
        });
    }
    let simulate = match input.simulate {
        None => None,
        Some(sim) => {
            let mut q = vector(sim.q0.ok_or("`simulate` needs `q0`")?, "q0", n)?;
            let mut qd = joints(sim.qd0, "qd0", n)?;
            let h = sim.dt.ok_or("`dt` is missing")?;
            let damping = sim.damping.unwrap_or(0.0);
            if !(h > 0.0 && h.is_finite() && damping >= 0.0) {
                return Err("`dt` must be positive and `damping` non-negative".into());
            }
            let torques: Vec<Vec<f64>> = match sim.torques {
                Some(t) => t
                    .into_iter()
                    .map(|r| vector(r, "torques[k]", n))
                    .collect::<Result<_, _>>()?,
                None => {
                    let steps = sim.steps.ok_or("`steps` is missing")?;
                    vec![vec![0.0; n]; steps.max(0.0) as usize]
                }
            };
            let (mut bias, mut rhs, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let (mut qs, mut qds) = (vec![q.clone()], vec![qd.clone()]);
            for (k, tau) in torques.iter().enumerate() {
                dynamics.update(&chain, &q);
                dynamics.bias(&chain, &qd, g, &mut bias);
                for j in 0..n {
                    rhs[j] = tau[j] - bias[j] - damping * qd[j];
                }
                dynamics
                    .forward(&rhs, &mut qdd)
                    .ok_or_else(|| format!("step {k}: the mass matrix is not positive definite"))?;
                for j in 0..n {
                    qd[j] += h * qdd[j];
                    q[j] += h * qd[j];
                }
                if !q.iter().chain(&qd).all(|v| v.is_finite()) {
                    return Err(format!("step {k}: the state is not finite"));
                }
                qs.push(q.clone());
                qds.push(qd.clone());
            }
            Some(SimulateOut { q: qs, qd: qds })
        }
    };
    let out = Output {
        joint_names: chain.joint_names(),
        body_masses: chain.joints.iter().map(|j| j.body.mass).collect(),
        queries,
        simulate,
    };
    serde_json::to_string(&out).map_err(|e| format!("JSON: {e}"))
}

fn main() {
    match run() {
        Ok(out) => println!("{out}"),
        Err(e) => {
            eprintln!("chain_dynamics: {}", e.replace('\n', " "));
            std::process::exit(2);
        }
    }
}
