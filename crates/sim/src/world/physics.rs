//! The physics of a step: the command's checks, the joint drives and the
//! Cartesian impedance law, and the wrist sensor's measurement.

use super::*;

impl World {
    pub(super) fn validate_command(&self, command: &Command) -> Result<(), SimError> {
        match (command, self.config.control) {
            (Command::JointPosition { q }, ControlMode::JointPosition { .. }) => {
                finite("joint position command", q)?;
                check_limits(
                    &self.kin,
                    self.arm.joint_names(),
                    q,
                    "joint position command",
                )
            }
            (Command::CartesianImpedance(c), ControlMode::TorqueImpedance { .. }) => {
                finite("impedance position", &c.position)?;
                finite("impedance orientation", &c.orientation)?;
                finite("impedance stiffness", &c.stiffness)?;
                finite("impedance feed-forward wrench", &c.feedforward_wrench)?;
                crate::config::range("impedance damping_ratio", c.damping_ratio, 0.0, 10.0)?;
                for k in &c.stiffness[..3] {
                    crate::config::range("impedance stiffness (N/m)", *k, 0.0, 2.0e4)?;
                }
                for k in &c.stiffness[3..] {
                    crate::config::range("impedance stiffness (N m/rad)", *k, 0.0, 500.0)?;
                }
                for f in &c.feedforward_wrench {
                    crate::config::range("impedance feed-forward wrench", *f, -500.0, 500.0)?;
                }
                let n2: f64 = c.orientation.iter().map(|v| v * v).sum();
                crate::config::range("impedance orientation norm²", n2, 0.98, 1.02)
            }
            (Command::JointPosition { .. }, _) => Err(SimError::CommandMismatch {
                reason: "joint position command in torque/impedance mode",
            }),
            (Command::CartesianImpedance(_), _) => Err(SimError::CommandMismatch {
                reason: "impedance command in joint position mode",
            }),
        }
    }

    pub(super) fn set_position_targets(&mut self, q: &[f64; MAX_DOF]) {
        // Motor targets do not move the links: `_internal` leaves rapier's
        // forward kinematics of the last step current (third_party/rapier3d
        // PERIMO_PATCHES.md, 9), where `get_multibody_mut` would mark it
        // stale for the next step to redo.
        if let Some(mb) = self
            .physics
            .multibody_joints
            .get_multibody_mut_internal(self.multibody)
        {
            for (i, &qi) in q.iter().enumerate().take(self.dof) {
                if let Some(link) = mb.link_mut(self.joint_links[i]) {
                    let m = link.joint.data.motors[3];
                    link.joint.data.set_motor_position(
                        JointAxis::AngX,
                        qi as f32,
                        m.stiffness,
                        m.damping,
                    );
                }
            }
        }
    }

    /// Reads q and q̇ from the multibody.
    pub(super) fn read_joints(&self) -> ([f64; MAX_DOF], [f64; MAX_DOF], f64, f64) {
        let mut q = [0.0; MAX_DOF];
        let mut qd = [0.0; MAX_DOF];
        let mut s = 0.0;
        let mut sd = 0.0;
        if let Some(mb) = self.physics.multibody_joints.get_multibody(self.multibody) {
            let v = mb.generalized_velocity();
            for i in 0..self.dof {
                if let Some(link) = mb.link(self.joint_links[i]) {
                    q[i] = f64::from(link.joint().coords()[3]);
                    qd[i] = f64::from(v[self.joint_dofs[i]]);
                }
            }
            if let Some(link) = mb.link(self.sponge_link) {
                s = f64::from(link.joint().coords()[0]);
                sd = f64::from(v[link.assembly_id()]);
            }
        }
        (q, qd, s, sd)
    }

    /// The tool frames at the joint angles `q`, and their Jacobian in
    /// `self.jacobian`: computed once per configuration, so that the law of
    /// a step reuses what the measurement of the step before computed at the
    /// same angles (bit for bit the same; one pass of the chain for both).
    pub(super) fn kinematics_at(&mut self, q: &[f64; MAX_DOF]) -> ToolFrames {
        let bits = q.map(f64::to_bits);
        match self.kinematics {
            Some((at, frames)) if at == bits => frames,
            _ => {
                let frames = self.kin.frames_and_jacobian(q, &mut self.jacobian);
                self.kinematics = Some((bits, frames));
                frames
            }
        }
    }

    /// Sets the generalized forces for one physics step: the impedance law
    /// (torque mode) and the coach's push.
    ///
    /// Every joint torque enters rapier as an implicit joint spring on that
    /// joint, `τ = −k (q − rest)`, with `rest = q + τ_i / k` re-set each step,
    /// so the spring exerts exactly τ_i now while its stiffness k (the
    /// diagonal of Jᵀ K J, or 1 N m/rad) is integrated implicitly. No rigid
    /// body is touched, which keeps rapier's change tracking (and its heap
    /// allocations) out of the loop.
    pub(super) fn apply_forces(&mut self, command: &Command) {
        const SPRING_MIN: f64 = 1.0;
        let (q, qd, s, _) = self.read_joints();
        let frames = self.kinematics_at(&q);
        let j = self.jacobian;
        let n = self.dof;
        let mut tau = SVector::<f64, MAX_DOF>::zeros();
        let mut k_spring = [SPRING_MIN; MAX_DOF];
        let mut damping_diag = [0.0; MAX_DOF];
        let mut torque_mode = false;
        if let (
            Command::CartesianImpedance(c),
            ControlMode::TorqueImpedance {
                nullspace_stiffness,
                joint_damping,
            },
        ) = (command, self.config.control)
        {
            torque_mode = true;
            let x = frames.tool_tip.translation.vector;
            let [i, jq, k, w] = c.orientation;
            let rd = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, jq, k));
            let e_rot = (rd * frames.tool_tip.rotation.inverse()).scaled_axis();
            let e_pos = Vector3::from(c.position) - x;
            let (m_lin, m_rot) = self.tool_inertia;
            let mut wrench = Vector6::from(c.feedforward_wrench);
            let mut damping = Vector6::zeros();
            for a in 0..3 {
                let kl = c.stiffness[a];
                let kr = c.stiffness[a + 3];
                wrench[a] += kl * e_pos[a];
                wrench[a + 3] += kr * e_rot[a];
                damping[a] = 2.0 * c.damping_ratio * (kl * m_lin).sqrt();
                damping[a + 3] = 2.0 * c.damping_ratio * (kr * m_rot).sqrt();
            }
            // τ = Jᵀ (K e + W_ff − D J q̇): the same joint torques as the
            // wrench applied at the tool_tip of the last arm link's body. The diagonal
            // of the damping Jᵀ D J goes into rapier's implicit joint damping
            // and the diagonal of Jᵀ K J is the implicit spring stiffness: a
            // purely explicit law is unstable at 500 Hz in low-inertia
            // directions (rotation about the tool axis).
            let qd_v = SVector::<f64, MAX_DOF>::from(qd);
            tau += j.transpose() * wrench;
            let jd = SMatrix::<f64, 6, MAX_DOF>::from_fn(|r, col| damping[r] * j[(r, col)]);
            let b = j.transpose() * jd;
            tau -= b * qd_v;
            for col in 0..n {
                let mut kd = 0.0;
                for r in 0..6 {
                    kd += c.stiffness[r] * j[(r, col)] * j[(r, col)];
                }
                k_spring[col] = kd.max(SPRING_MIN);
                tau[col] += b[(col, col)] * qd[col];
                damping_diag[col] = joint_damping + b[(col, col)];
            }
            // Null-space posture torque (I − Jᵀ J⁺ᵀ) K_n (q_home − q), with
            // J⁺ᵀ = (J Jᵀ + λ² I)⁻¹ J: it exerts no wrench at the tool.
            if nullspace_stiffness > 0.0 {
                let tau0 = SVector::<f64, MAX_DOF>::from_fn(|r, _| {
                    if r < n {
                        nullspace_stiffness * (self.home[r] - q[r])
                    } else {
                        0.0
                    }
                });
                let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * 1e-6;
                if let Some(chol) = jjt.cholesky() {
                    tau += tau0 - j.transpose() * chol.solve(&(j * tau0));
                }
            }
        }
        // The coach's push acts on the sponge at its (compressed) contact
        // face: joint torques J_pᵀ F, and F along the tool axis on the
        // sponge's own prismatic coordinate (a shift of its spring's rest).
        let tool_axis = frames.ft_sensor.rotation * Vector3::z();
        let mut sponge_rest = 0.0;
        if self.external_force != Vector3::zeros() {
            let f = self.external_force;
            let p_minus_tip = tool_axis * s;
            for col in 0..n {
                let lin = Vector3::new(j[(0, col)], j[(1, col)], j[(2, col)]);
                let ang = Vector3::new(j[(3, col)], j[(4, col)], j[(5, col)]);
                tau[col] += (lin + ang.cross(&p_minus_tip)).dot(&f);
            }
            sponge_rest = f.dot(&tool_axis) / self.config.sponge.stiffness_n_per_m;
        }
        let apply_springs = torque_mode || self.external_force != Vector3::zeros();
        // Damping and springs do not move the links (see `set_position_targets`).
        if let Some(mb) = self
            .physics
            .multibody_joints
            .get_multibody_mut_internal(self.multibody)
        {
            for i in 0..n {
                if torque_mode {
                    mb.damping_mut()[self.joint_dofs[i]] = damping_diag[i] as f32;
                }
                if let Some(link) = mb.link_mut(self.joint_links[i]) {
                    if apply_springs {
                        let rest = q[i] + tau[i] / k_spring[i];
                        link.joint.set_spring(3, k_spring[i] as f32, rest as f32);
                    } else {
                        link.joint.set_spring(3, 0.0, 0.0);
                    }
                }
            }
            if let Some(link) = mb.link_mut(self.sponge_link) {
                link.joint.set_spring(
                    0,
                    self.config.sponge.stiffness_n_per_m as f32,
                    sponge_rest as f32,
                );
            }
        }
    }

    /// Updates [`Self::state`] from the simulation: joints, tool pose, the
    /// contact wrench from rapier's contact impulses, and the sensor model.
    pub(super) fn measure(&mut self) {
        let (q, qd, s, _) = self.read_joints();
        let frames = self.kinematics_at(&q);
        let twist = self.jacobian * SVector::<f64, MAX_DOF>::from(qd);
        let origin = frames.ft_sensor.translation.vector;

        // Contact wrench on the sponge: sum of the solver's per-step impulses
        // (normal + friction) divided by the physics dt, about the sensor origin.
        let dt = self.physics_dt;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        let mut in_contact = false;
        for pair in self
            .physics
            .narrow_phase
            .contact_pairs_with(self.sponge_collider)
        {
            let sign = if pair.collider1 == self.sponge_collider {
                1.0
            } else {
                -1.0
            };
            let Some(co1) = self.physics.colliders.get(pair.collider1) else {
                continue;
            };
            let co1_pose = *co1.position();
            for m in pair.solver_manifolds() {
                // The solver pushes body 1 along −normal.
                let dir1 = -from_rapier(m.data.normal);
                // Only the points the solver used this step: a manifold point
                // it left out (beyond the prediction distance, or dropped by
                // the 4-point reduction) keeps the impulse of the last step
                // it was solved in, so summing every point would count stale
                // forces (a phantom contact after lift-off).
                for sc in &m.data.solver_contacts {
                    let Some(p) = m.points.get(sc.contact_indices()[0] as usize) else {
                        continue;
                    };
                    let imp = f64::from(p.data.impulse);
                    let ws = p.data.warmstart_tangent_impulse.norm();
                    let tangent = if ws > 0.0 {
                        from_rapier(p.data.warmstart_tangent_world)
                            * f64::from(p.data.tangent_impulse.norm() / ws)
                    } else {
                        Vector3::zeros()
                    };
                    let f = (dir1 * imp + tangent) * (sign / dt);
                    if imp > 0.0 {
                        in_contact = true;
                    }
                    let point = from_rapier(co1_pose * p.local_p1);
                    force += f;
                    torque += (point - origin).cross(&f);
                }
            }
        }
        if self.external_force != Vector3::zeros() {
            let tip = frames.tool_tip.translation.vector
                + frames.tool_tip.rotation * Vector3::new(0.0, 0.0, s);
            force += self.external_force;
            torque += (tip - origin).cross(&self.external_force);
        }
        let r = frames.ft_sensor.rotation;
        let true_base = Vector6::new(force.x, force.y, force.z, torque.x, torque.y, torque.z);
        let f_s = r.inverse() * force;
        let t_s = r.inverse() * torque;
        let mut sensed = Vector6::new(f_s.x, f_s.y, f_s.z, t_s.x, t_s.y, t_s.z);
        let p = self.config.sensor;
        for a in 0..6 {
            let std = if a < 3 { p.noise_std_n } else { p.noise_std_nm };
            let n: f64 = if std > 0.0 {
                StandardNormal.sample(&mut self.sensor_rng)
            } else {
                0.0
            };
            sensed[a] += p.bias[a] + std * n;
        }
        if p.lowpass_cutoff_hz > 0.0 && self.sensor_primed {
            let alpha =
                1.0 - (-std::f64::consts::TAU * p.lowpass_cutoff_hz * self.config.dt()).exp();
            self.sensor_filtered += (sensed - self.sensor_filtered) * alpha;
        } else {
            self.sensor_filtered = sensed;
        }
        self.sensor_primed = true;
        let fs = self.sensor_filtered;
        let fb = r * Vector3::new(fs[0], fs[1], fs[2]);
        let tb = r * Vector3::new(fs[3], fs[4], fs[5]);

        self.state = RobotState {
            time: self.time,
            q,
            qd,
            tool_position: frames.tool_tip.translation.vector.into(),
            tool_orientation: quat_xyzw(&frames.tool_tip.rotation),
            tool_velocity: twist.into(),
            wrench_base: [fb.x, fb.y, fb.z, tb.x, tb.y, tb.z],
            wrench_sensor: fs.into(),
            wrench_true_base: true_base.into(),
            sponge_compression_m: -s,
            in_contact,
        };
    }

    pub(super) fn non_finite(&self) -> Option<&'static str> {
        let s = &self.state;
        let ok = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() < 1.0e6);
        if !ok(&s.q) {
            Some("joint angles")
        } else if !ok(&s.qd) {
            Some("joint velocities")
        } else if !ok(&s.wrench_true_base) {
            Some("contact wrench")
        } else if !ok(&[s.sponge_compression_m]) {
            Some("sponge compression")
        } else if !ok(&s.tool_position) {
            Some("tool position")
        } else {
            None
        }
    }
}
