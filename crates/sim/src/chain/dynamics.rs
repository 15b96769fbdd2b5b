//! Rigid-body dynamics of a [`Chain`] in f64: forward kinematics, the joint-space inertia
//! matrix M(q) and the inverse dynamics τ = M(q) q̈ + h(q, q̇) by the recursive
//! Newton–Euler algorithm (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, §5.3),
//! written here for a serial chain of any length because rapier's multibody is f32,
//! rebuilds its mass matrix at every solver iteration, and knows no effort or speed
//! limits; the T-ball's own arm dynamics (`tball::dynamics`) are fixed at seven joints.

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};

use super::model::{Chain, JointKind};

/// World-frame state of one body at a configuration.
#[derive(Clone, Copy, Debug)]
pub struct BodyFrame {
    /// Pose of the body frame (the joint frame after the joint's motion).
    pub pose: Isometry3<f64>,
    /// World joint axis.
    pub axis: Vector3<f64>,
    /// World centre of mass.
    pub com: Vector3<f64>,
    /// World inertia about the centre of mass.
    pub inertia: nalgebra::Matrix3<f64>,
}

impl Chain {
    /// The bodies' world frames at `q` (base at the identity).
    pub fn frames(&self, q: &[f64], out: &mut Vec<BodyFrame>) {
        out.clear();
        let mut pose = Isometry3::identity();
        for (j, &qj) in self.joints.iter().zip(q) {
            pose *= j.origin;
            let motion = match j.kind {
                JointKind::Prismatic => {
                    Isometry3::translation(j.axis.x * qj, j.axis.y * qj, j.axis.z * qj)
                }
                _ => Isometry3::rotation(j.axis.into_inner() * qj),
            };
            let axis = pose.rotation * j.axis.into_inner();
            pose *= motion;
            let r = pose.rotation.to_rotation_matrix();
            out.push(BodyFrame {
                pose,
                axis,
                com: (pose * Point3::from(j.body.com)).coords,
                inertia: r.matrix() * j.body.inertia * r.matrix().transpose(),
            });
        }
    }

    /// Pose of the tool link at `q`.
    pub fn tool_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut f = Vec::with_capacity(self.dof());
        self.frames(q, &mut f);
        f.last().map_or(Isometry3::identity(), |b| b.pose) * self.tool_offset
    }

    /// A point given in the tool link's frame, in the base frame at `q`.
    pub fn tool_point(&self, q: &[f64], point: &Vector3<f64>) -> Vector3<f64> {
        (self.tool_pose(q) * Point3::from(*point)).coords
    }

    /// World poses of every link [`Chain::links`] names, in that order, from the frames.
    pub fn link_poses(&self, frames: &[BodyFrame]) -> Vec<Isometry3<f64>> {
        self.links
            .iter()
            .map(|(_, b, p)| if *b == 0 { *p } else { frames[b - 1].pose * p })
            .collect()
    }

    /// Largest distance the tool point can reach from the first joint's axis origin: the
    /// sum of the chain's link lengths plus the prismatic travel (a bound, for refusing
    /// targets no configuration reaches).
    pub fn reach_bound(&self, point: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let first = self.joints[0].origin.translation.vector;
        let mut sum = 0.0;
        for (k, j) in self.joints.iter().enumerate().skip(1) {
            sum += j.origin.translation.vector.norm();
            if self.joints[k - 1].kind == JointKind::Prismatic {
                let p = &self.joints[k - 1];
                sum += p.lower.abs().max(p.upper.abs());
            }
        }
        let last = self.joints.last().expect("a chain has a joint");
        if last.kind == JointKind::Prismatic {
            sum += last.lower.abs().max(last.upper.abs());
        }
        sum += (self.tool_offset * Point3::from(*point)).coords.norm();
        (first, sum)
    }
}

/// Scratch space and results of the dynamics at one state; kept between steps so a step
/// allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Dynamics {
    /// The bodies' frames at the last [`Dynamics::update`].
    pub frames: Vec<BodyFrame>,
    /// M(q) (kg m², kg).
    pub mass: DMatrix<f64>,
    omega: Vec<Vector3<f64>>,
    alpha: Vec<Vector3<f64>>,
    acc: Vec<Vector3<f64>>,
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
}

impl Dynamics {
    /// Frames and M at `q`.
    pub fn update(&mut self, chain: &Chain, q: &[f64]) {
        chain.frames(q, &mut self.frames);
        let n = chain.dof();
        if self.mass.nrows() != n {
            self.mass = DMatrix::zeros(n, n);
        }
        // M = Σ_b m_b J_v,bᵀ J_v,b + J_ω,bᵀ I_b J_ω,b over the bodies (the Jacobians of
        // their centres of mass): column i of body b's Jacobians is a_i × (c_b − o_i)
        // and a_i for a hinge, a_i and 0 for a slider (i ≤ b).
        for i in 0..n {
            for k in i..n {
                let mut v = 0.0;
                for b in k..n {
                    let body = &self.frames[b];
                    let (vi, wi) = column(chain, &self.frames, i, &body.com);
                    let (vk, wk) = column(chain, &self.frames, k, &body.com);
                    v += chain.joints[b].body.mass * vi.dot(&vk) + wi.dot(&(body.inertia * wk));
                }
                self.mass[(i, k)] = v;
                self.mass[(k, i)] = v;
            }
        }
    }

    /// Inverse dynamics at the frames of the last update: τ = M q̈ + C(q, q̇) q̇ + g(q)
    /// (recursive Newton–Euler, world frame, gravity `g` along −z as a base acceleration
    /// of +g z), into `tau`.
    pub fn inverse(&mut self, chain: &Chain, qd: &[f64], qdd: &[f64], g: f64, tau: &mut [f64]) {
        let n = chain.dof();
        self.omega.resize(n, Vector3::zeros());
        self.alpha.resize(n, Vector3::zeros());
        self.acc.resize(n, Vector3::zeros());
        self.force.resize(n, Vector3::zeros());
        self.moment.resize(n, Vector3::zeros());
        let (mut w, mut dw, mut a) = (
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, g),
        );
        let mut o_prev = Vector3::zeros();
        for i in 0..n {
            let f = &self.frames[i];
            let o = f.pose.translation.vector;
            let r = o - o_prev;
            // The joint origin rides on the previous body.
            let mut ai = a + dw.cross(&r) + w.cross(&w.cross(&r));
            let (wi, dwi) = match chain.joints[i].kind {
                JointKind::Prismatic => {
                    ai += 2.0 * w.cross(&(f.axis * qd[i])) + f.axis * qdd[i];
                    (w, dw)
                }
                _ => (
                    w + f.axis * qd[i],
                    dw + w.cross(&(f.axis * qd[i])) + f.axis * qdd[i],
                ),
            };
            self.omega[i] = wi;
            self.alpha[i] = dwi;
            self.acc[i] = ai;
            (w, dw, a, o_prev) = (wi, dwi, ai, o);
        }
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut o_next = Vector3::zeros();
        for i in (0..n).rev() {
            let fr = &self.frames[i];
            let m = chain.joints[i].body.mass;
            let o = fr.pose.translation.vector;
            let c = fr.com - o;
            let (wi, dwi) = (self.omega[i], self.alpha[i]);
            let ac = self.acc[i] + dwi.cross(&c) + wi.cross(&wi.cross(&c));
            let big_f = ac * m;
            let big_n = fr.inertia * dwi + wi.cross(&(fr.inertia * wi));
            let f = big_f + f_next;
            let mom = big_n + c.cross(&big_f) + n_next + (o_next - o).cross(&f_next);
            tau[i] = match chain.joints[i].kind {
                JointKind::Prismatic => fr.axis.dot(&f),
                _ => fr.axis.dot(&mom),
            };
            self.force[i] = f;
            self.moment[i] = mom;
            (f_next, n_next, o_next) = (f, mom, o);
        }
    }

    /// The bias torques h(q, q̇) = C(q, q̇) q̇ + g(q) at the frames of the last update.
    pub fn bias(&mut self, chain: &Chain, qd: &[f64], g: f64, tau: &mut [f64]) {
        let zero = vec![0.0; chain.dof()];
        self.inverse(chain, qd, &zero, g, tau);
    }

    /// Forward dynamics at the last update: q̈ = M⁻¹ (τ − h), into `qdd` (Cholesky; `None`
    /// if M is not positive definite, a body without inertia about its axis).
    pub fn forward(&self, rhs: &[f64], qdd: &mut [f64]) -> Option<()> {
        let chol = self.mass.clone().cholesky()?;
        let x = chol.solve(&DVector::from_column_slice(rhs));
        qdd.copy_from_slice(x.as_slice());
        Some(())
    }
}

/// Column `i` of the linear and angular Jacobians of a point moved by joint `i`.
fn column(
    chain: &Chain,
    frames: &[super::dynamics::BodyFrame],
    i: usize,
    point: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let f = &frames[i];
    match chain.joints[i].kind {
        JointKind::Prismatic => (f.axis, Vector3::zeros()),
        _ => (f.axis.cross(&(point - f.pose.translation.vector)), f.axis),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar-ish 3-joint arm with a slider, an offset and a held finger.
    pub(crate) const ARM3: &str = r#"<robot name="arm3">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0 0.2"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.15 0 0" rpy="0.1 0.2 0.3"/><mass value="1.5"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.015" iyz="0" izz="0.012"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0.05 0.1"/><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="flange"/>
  <link name="finger"><inertial><origin xyz="0 0 0.03"/><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/><axis xyz="1 0 0"/><limit lower="-0.1" upper="0.2" effort="200" velocity="0.5"/></joint>
  <joint name="fix" type="fixed"><parent link="l3"/><child link="flange"/><origin xyz="0 0 0.12"/></joint>
  <joint name="fj" type="prismatic"><parent link="flange"/><child link="finger"/><origin xyz="0.02 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
</robot>"#;

    fn arm() -> Chain {
        Chain::from_urdf_str(ARM3, None, "flange").unwrap()
    }

    const Q: [f64; 3] = [0.3, -0.7, 0.05];
    const QD: [f64; 3] = [1.1, -0.4, 0.3];

    fn energy(c: &Chain, q: &[f64], qd: &[f64], g: f64) -> f64 {
        let mut d = Dynamics::default();
        d.update(c, q);
        let v = DVector::from_column_slice(qd);
        let kinetic = 0.5 * (v.transpose() * &d.mass * &v)[(0, 0)];
        let potential: f64 = d
            .frames
            .iter()
            .zip(&c.joints)
            .map(|(f, j)| j.body.mass * g * f.com.z)
            .sum();
        kinetic + potential
    }

    #[test]
    fn the_chain_merges_fixed_joints_and_holds_the_finger() {
        let c = arm();
        assert_eq!(c.joint_names(), ["j1", "j2", "j3"]);
        assert_eq!(
            c.tool_offset.translation.vector,
            Vector3::new(0.0, 0.0, 0.12)
        );
        // The finger's 0.1 kg joins l3's 0.5 kg.
        assert!((c.joints[2].body.mass - 0.6).abs() < 1e-12);
        assert!(c.link("finger").is_some());
        assert!(c.unused_links.is_empty());
    }

    #[test]
    fn mass_matrix_columns_are_the_inverse_dynamics_of_unit_accelerations() {
        let c = arm();
        let mut d = Dynamics::default();
        d.update(&c, &Q);
        let mut tau = [0.0; 3];
        for k in 0..3 {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            d.inverse(&c, &[0.0; 3], &e, 0.0, &mut tau);
            for (i, t) in tau.iter().enumerate() {
                assert!((t - d.mass[(i, k)]).abs() < 1e-12, "M[{i},{k}]");
            }
        }
    }

    #[test]
    fn gravity_torques_are_the_potential_gradient() {
        let c = arm();
        let mut d = Dynamics::default();
        d.update(&c, &Q);
        let mut tau = [0.0; 3];
        d.bias(&c, &[0.0; 3], 9.81, &mut tau);
        for k in 0..3 {
            let h = 1e-6;
            let mut qp = Q;
            let mut qm = Q;
            qp[k] += h;
            qm[k] -= h;
            let grad =
                (energy(&c, &qp, &[0.0; 3], 9.81) - energy(&c, &qm, &[0.0; 3], 9.81)) / (2.0 * h);
            assert!(
                (tau[k] - grad).abs() < 1e-6,
                "joint {k}: {} vs {grad}",
                tau[k]
            );
        }
    }

    #[test]
    fn bias_power_is_half_the_inertia_rate() {
        // q̇ᵀ (C q̇) = ½ q̇ᵀ Ṁ q̇ (the skew-symmetry of Ṁ − 2C).
        let c = arm();
        let mut d = Dynamics::default();
        d.update(&c, &Q);
        let mut h = [0.0; 3];
        d.bias(&c, &QD, 0.0, &mut h);
        let power: f64 = h.iter().zip(QD).map(|(a, b)| a * b).sum();
        let s = 1e-6;
        let at = |sign: f64| {
            let q: Vec<f64> = Q.iter().zip(QD).map(|(q, v)| q + sign * s * v).collect();
            let mut d = Dynamics::default();
            d.update(&c, &q);
            let v = DVector::from_column_slice(&QD);
            (v.transpose() * &d.mass * &v)[(0, 0)]
        };
        let rate = (at(1.0) - at(-1.0)) / (2.0 * s);
        assert!(
            (power - 0.5 * rate).abs() < 1e-6,
            "{power} vs {}",
            0.5 * rate
        );
    }
}
