//! The right-hand side's stages: kinematics, paths, MTUs, generalised forces and the sensed
//! and delayed signals (`sense`), the controller, the plant's rates, and the wrappers that
//! time them.

use super::*;

impl ClosedLoop {
    /// Forward kinematics with velocities of (q, q̇) into `data.skel`. With `reuse`, skipped
    /// when `data.skel` already holds exactly this state (the event functions, evaluated at
    /// the state of the step's last right-hand side).
    pub(super) fn kinematics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        reuse: bool,
    ) -> Result<(), crate::plant::SkeletonError> {
        let (aq, aqd) = self.kin_at.split_at_mut(q.len());
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        if reuse && self.kin_valid && same(aq, q) && same(aqd, qd) {
            return Ok(());
        }
        self.kin_valid = false;
        forward_kinematics_velocity(&self.plant.skeleton, &mut self.data.skel, q, qd)?;
        aq.copy_from_slice(q);
        aqd.copy_from_slice(qd);
        self.kin_valid = true;
        Ok(())
    }

    /// The plant stage at `(t, y)` up to the controller's inputs (kinematics, paths, MTUs,
    /// generalised forces without the controller, sensed and delayed signals).
    pub(super) fn sense(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        // (q, q̇) => poses, velocities (one kinematics pass, read again by the contacts and
        // ABA), then l_MTU, R (, ∂R/∂θ); l̇_MTU = R q̇.
        let (q, qd) = (&y[self.layout.q.clone()], &y[self.layout.qd.clone()]);
        self.kinematics(q, qd, false)
            .map_err(|source| SimError::Runtime {
                t,
                stage: Stage::Kinematics,
                source,
            })?;
        let l = &self.layout;
        let (l_ce, gamma) = (&y[l.l_ce.clone()], &y[l.gamma.clone()]);
        let plant = &self.plant;
        let ws = &mut self.ws;
        plant.update_paths_at(&mut self.data, self.full_stiffness);
        plant
            .routing
            .rates_from_moment_arms(qd, &mut self.data.routing);

        // (l_CE, l_MTU, l̇_MTU, γ) => a, l̇_CE, f_MTU, quasi-static stiffnesses.
        mtu_stage(
            plant,
            &self.data,
            l_ce,
            gamma,
            &mut ws.l_ce_dot,
            &mut ws.f_mtu,
            Some(QuasiOut {
                df: &mut ws.df_mtu,
                dsee: &mut ws.df_see,
                a: &mut ws.activity,
                branch: &mut ws.branch,
            }),
            self.forced_branches.as_deref(),
        )
        .map_err(|(k, e)| SimError::Mtu {
            t,
            mtu: plant.muscles.mtus[k].name.clone(),
            message: e,
        })?;

        // τ_MTU = −Rᵀ f; on the controlled DoFs for the controller.
        ws.tau_mtu_q.fill(0.0);
        plant
            .routing
            .add_generalised_forces(&self.data.routing, &ws.f_mtu, &mut ws.tau_mtu_q);
        for (j, &qi) in self.actuated.iter().enumerate() {
            ws.tau_mtu[j] = ws.tau_mtu_q[qi];
        }

        // Whole-body quantities for the concepts.
        ws.x_com = com_of(&self.data.skel);
        ws.x_ankle = self.ankles.map_or([0.0; 2], |[l, r]| {
            [self.data.skel.o_m_i[l].pos.x, self.data.skel.o_m_i[r].pos.x]
        });

        // Sensed signals, delayed as the controller prescribes.
        let delays = self.controller.delays();
        match self.delayed.as_mut() {
            None => {
                // Undelayed: θ and θ̇ gathered; l_CE, l̇_CE and τ_MTU are read in place by
                // `run_controller`.
                for (j, &qi) in self.actuated.iter().enumerate() {
                    ws.theta[j] = q[qi];
                    ws.theta_dot[j] = qd[qi];
                }
            }
            Some(dw) => {
                let read = |d: f64, i: usize, now: f64| {
                    if d > 0.0 {
                        history.eval_component(t - d, i)
                    } else {
                        now
                    }
                };
                for (j, &qi) in self.actuated.iter().enumerate() {
                    ws.theta[j] = read(delays.theta[j], l.q.start + qi, q[qi]);
                    ws.theta_dot[j] = read(delays.theta[j], l.qd.start + qi, qd[qi]);
                    ws.theta_tau[j] = read(delays.tau[j], l.q.start + qi, q[qi]);
                    ws.tau_mtu_s[j] = ws.tau_mtu[j];
                }
                let mtu_dof = &self.controller.layout().mtu_dof;
                for k in 0..l_ce.len() {
                    ws.l_ce_s[k] = read(delays.lambda[k], l.l_ce.start + k, l_ce[k]);
                    ws.l_ce_theta[k] = read(delays.theta[mtu_dof[k]], l.l_ce.start + k, l_ce[k]);
                    ws.l_ce_dot_s[k] = ws.l_ce_dot[k];
                }
                // l̇_CE and τ_MTU are not states: evaluate the plant at each distinct delayed
                // state y(t − δ) and take the entries with that delay.
                for &d in &dw.distinct {
                    history.eval(t - d, &mut dw.y);
                    let (qq, qqd) = (&dw.y[l.q.clone()], &dw.y[l.qd.clone()]);
                    plant
                        .update_paths(&mut dw.data, qq, false)
                        .map_err(|source| SimError::Runtime {
                            t: t - d,
                            stage: Stage::DelayedPaths,
                            source,
                        })?;
                    plant
                        .routing
                        .rates_from_moment_arms(qqd, &mut dw.data.routing);
                    mtu_stage(
                        plant,
                        &dw.data,
                        &dw.y[l.l_ce.clone()],
                        &dw.y[l.gamma.clone()],
                        &mut dw.l_ce_dot,
                        &mut dw.f,
                        None,
                        self.forced_branches.as_deref(),
                    )
                    .map_err(|(k, e)| SimError::Mtu {
                        t: t - d,
                        mtu: plant.muscles.mtus[k].name.clone(),
                        message: e,
                    })?;
                    dw.tau_q.fill(0.0);
                    plant
                        .routing
                        .add_generalised_forces(&dw.data.routing, &dw.f, &mut dw.tau_q);
                    for k in 0..l_ce.len() {
                        if delays.lambda[k] == d {
                            ws.l_ce_dot_s[k] = dw.l_ce_dot[k];
                        }
                    }
                    for (j, &qi) in self.actuated.iter().enumerate() {
                        if delays.tau[j] == d {
                            ws.tau_mtu_s[j] = dw.tau_q[qi];
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// How many past steps the integrator's history must keep for the controller's sensor
    /// delays, at maximum step `h_max` \[s\]: the longest delay covered at a mean step of a
    /// quarter of `h_max`, plus 256 steps for the short steps after event restarts; 0 without
    /// delays. Should the steps still be shorter, the read is reported as an underrun error
    /// with its time, never answered silently.
    #[must_use]
    pub fn history_steps_needed(&self, h_max: f64) -> usize {
        let d = self.controller.delays().max();
        if d <= 0.0 || !h_max.is_finite() || h_max <= 0.0 {
            return 0;
        }
        (4.0 * d / h_max).ceil() as usize + 256
    }

    /// The controller stage alone: `(sensed signals of the last plant stage, controller states
    /// in y) => (u, ż)`. [`ClosedLoop::observe`] (or a right-hand-side evaluation) must have run
    /// the plant stage at the same `(t, y)` first. Public for benchmarks of the controller on the
    /// human model.
    ///
    /// # Errors
    /// The controller's error, with the time.
    pub fn run_controller(&mut self, t: f64, y: &[f64]) -> Result<(), SimError> {
        // The outputs are moved out of the workspace for the call (no allocation), so that the
        // inputs can borrow the rest of it.
        let (mut u, mut state_dot) = (
            std::mem::take(&mut self.ws.u),
            std::mem::take(&mut self.ws.ctrl_dot),
        );
        let inputs = control_inputs(
            &self.ws,
            &self.data,
            &self.layout,
            self.delayed.is_none(),
            self.full_stiffness,
            t,
            y,
        );
        let r = self.controller.evaluate(&inputs, &mut u, &mut state_dot);
        self.ws.u = u;
        self.ws.ctrl_dot = state_dot;
        r.map_err(|e| SimError::Control {
            t,
            message: e.to_string(),
        })
    }

    /// The whole right-hand side `(t, y) => dydt`; errors as values.
    pub(super) fn evaluate(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.plant_forces(t, y, history)?;
        // Controller: sensed signals => u, ż (14).
        self.run_controller(t, y)?;
        self.plant_rates(t, y, dydt, true)
    }

    /// [`Self::evaluate`] with each stage's wall time added to `times`: the same calls in the
    /// same order, so the same result bit for bit.
    pub(super) fn evaluate_timed(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
        times: &mut PhaseTimes,
    ) -> Result<(), SimError> {
        let t0 = Instant::now();
        let r = self.plant_forces(t, y, history);
        let t1 = Instant::now();
        times.plant_forces_s += (t1 - t0).as_secs_f64();
        r?;
        let r = self.run_controller(t, y);
        let t2 = Instant::now();
        times.controller_s += (t2 - t1).as_secs_f64();
        r?;
        let r = self.plant_rates(t, y, dydt, true);
        let t3 = Instant::now();
        times.plant_rates_s += (t3 - t2).as_secs_f64();
        times.rhs_s += (t3 - t0).as_secs_f64();
        times.rhs_calls += 1;
        r
    }

    /// Measures from now on where the wall time goes ([`PhaseTimes`], read by
    /// [`Self::phase_times`]); `false` stops measuring and forgets the times.
    pub fn time_phases(&mut self, on: bool) {
        self.phases = on.then(PhaseTimes::default);
    }

    /// The times measured since [`Self::time_phases`], if it was asked for.
    #[must_use]
    pub fn phase_times(&self) -> Option<PhaseTimes> {
        self.phases
    }

    /// Adds an output sample's wall time \[s\] to the recorder's (when times are measured).
    pub fn add_recorder_time(&mut self, seconds: f64) {
        if let Some(p) = self.phases.as_mut() {
            p.recorder_calls += 1;
            p.recorder_s += seconds;
        }
    }

    /// The plant's forces: `(t, y, contact states) => τ_MTU, sensed (and delayed) signals,
    /// T = τ_MTU + τ_lmt + τ_bsh + Σ Jᵀ f_contact` (everything of the right-hand side before the
    /// controller).
    pub(super) fn plant_forces(
        &mut self,
        t: f64,
        y: &[f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.sense(t, y, history)?;
        let l = &self.layout;
        let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
        let plant = &self.plant;
        let ws = &mut self.ws;
        ws.tau_q.copy_from_slice(&ws.tau_mtu_q);
        plant.passive.add_torques(q, qd, &mut ws.tau_q);
        plant.add_contact_forces(
            &self.data,
            &self.contacts,
            &mut ws.contact_out,
            &mut ws.tau_q,
        );
        Ok(())
    }

    /// The plant's rates: `(u, p^rnd, γ, l̇_CE, q̇, T, ż) => dydt`: the noise (44), the
    /// activation dynamics (56), q̈ by the articulated body algorithm (1), and the controller
    /// state rates ż of the last controller evaluation copied through. With ideal torques, T
    /// carries the last evaluation's τ^des instead of τ_MTU on the torque concepts' DoFs.
    ///
    /// Without `accelerations` the ABA is skipped and `dydt`'s q̈ part is left as it was (for
    /// [`observe`](Self::observe), whose signals need no q̈).
    pub(super) fn plant_rates(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        accelerations: bool,
    ) -> Result<(), SimError> {
        let l = &self.layout;
        let qd = &y[l.qd.clone()];
        let plant = &self.plant;
        let ws = &mut self.ws;
        if !self.ideal_torques.is_empty() {
            // The torque concepts' τ^des (of the last controller evaluation) in place of τ_MTU
            // on the chosen DoFs they own.
            let tau_des = &self.controller.signals().tau_des;
            for &d in &self.ideal_torques {
                let qi = self.actuated[d];
                ws.tau_q[qi] += tau_des[d] - ws.tau_mtu_q[qi];
            }
        }
        let act = &plant.muscles.activation;
        let gamma = &y[l.gamma.clone()];
        for k in 0..ws.u.len() {
            ws.u_noise[k] = (1.0 + self.noise_p[k]) * ws.u[k];
            dydt[l.gamma.start + k] = act.gamma_dot(ws.u_noise[k], gamma[k]);
        }
        dydt[l.l_ce.clone()].copy_from_slice(&ws.l_ce_dot);
        dydt[l.q.clone()].copy_from_slice(qd);
        if accelerations {
            // Eq. (1): q̈ by the articulated body algorithm, on the kinematics of `sense`.
            let ddq = aba_at(&plant.skeleton, &mut self.data.skel, qd, &ws.tau_q, None).map_err(
                |source| SimError::Runtime {
                    t,
                    stage: Stage::Dynamics,
                    source,
                },
            )?;
            dydt[l.qd.clone()].copy_from_slice(ddq.as_slice());
        }
        dydt[l.ctrl.clone()].copy_from_slice(&ws.ctrl_dot);
        Ok(())
    }

    /// The right-hand side of the plant alone, with the controller's last output held: the
    /// kinematics, the 36 paths, the MTUs, the passive torques, the contacts, the sensed signals
    /// and the activation dynamics and ABA driven by the stimulation u (and ż) of the last
    /// evaluation — i.e. [`derivative`](Self::derivative) without the controller. For
    /// benchmarks of the plant stage; after a full evaluation at the same `(t, y)` it writes the
    /// same `dydt`.
    ///
    /// # Errors
    /// The [`SimError`] of the plant stage (an MTU that cannot be evaluated, a bad state).
    pub fn plant_derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.plant_forces(t, y, history)?;
        self.plant_rates(t, y, dydt, true)
    }

    /// Evaluates the right-hand side at `(t, y)` outside the integrator (for recorders and
    /// checks), leaving every signal of that evaluation readable: the kinematics, paths, MTU
    /// values, contact forces, the controller's signals and the noisy stimulation. It skips
    /// the articulated body algorithm, as no recorded signal needs q̈ (the accelerations in
    /// [`plant_data`](Self::plant_data) stay those of the last full evaluation); use
    /// [`derivative`](Self::derivative) for the rates.
    ///
    /// # Errors
    /// The [`SimError`] of the evaluation.
    pub fn observe(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        let mut dydt = std::mem::take(&mut self.scratch);
        let r = self
            .plant_forces(t, y, history)
            .and_then(|()| self.run_controller(t, y))
            .and_then(|()| self.plant_rates(t, y, &mut dydt, false));
        self.scratch = dydt;
        r
    }

    /// The right-hand side into `dydt`, for tests and diagnostics.
    ///
    /// # Errors
    /// The [`SimError`] of the evaluation.
    pub fn derivative(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
    ) -> Result<(), SimError> {
        self.evaluate(t, y, dydt, history)
    }
}

/// Where [`mtu_stage`] writes, per MTU, what the controller and the reports read besides l̇_CE
/// and f_MTU: ∂f_MTU/∂l_CE, ∂f_SEE/∂l_SEE, the activity and the force–velocity branch.
pub(super) struct QuasiOut<'a> {
    df: &'a mut [f64],
    dsee: &'a mut [f64],
    a: &'a mut [f64],
    branch: &'a mut [Branch],
}

/// The MTU stage for all MTUs: `(l_CE, l_MTU, l̇_MTU, γ) => (l̇_CE, f_MTU[, ∂f/∂l_CE, k_SEE, a,
/// branch])`, each MTU on the force–velocity branch `branches` holds it to, if given
/// ([`ClosedLoop::force_branches`]). Returns the failing MTU's index and message.
#[allow(clippy::too_many_arguments)]
pub(super) fn mtu_stage(
    plant: &Plant,
    data: &PlantData,
    l_ce: &[f64],
    gamma: &[f64],
    l_ce_dot: &mut [f64],
    f_mtu: &mut [f64],
    mut quasi: Option<QuasiOut<'_>>,
    branches: Option<&[Branch]>,
) -> Result<(), (usize, String)> {
    let act = &plant.muscles.activation;
    let pw = act.powers();
    let mtus = &plant.muscles.mtus[..];
    let n = mtus.len();
    let (l_ce, gamma) = (&l_ce[..n], &gamma[..n]);
    let (l_mtu, ld_mtu) = (&data.routing.l_mtu[..n], &data.routing.ld_mtu[..n]);
    let (l_ce_dot, f_mtu) = (&mut l_ce_dot[..n], &mut f_mtu[..n]);
    let branches = branches.map(|b| &b[..n]);
    for (k, m) in mtus.iter().enumerate() {
        let forced = branches.map(|b| b[k]);
        let e = m
            .params
            .evaluate_pow(act, pw, l_ce[k], l_mtu[k], ld_mtu[k], gamma[k], forced)
            .map_err(|e| (k, e.to_string()))?;
        l_ce_dot[k] = e.contraction.l_ce_dot;
        f_mtu[k] = e.contraction.f_mtu;
        if let Some(o) = quasi.as_mut() {
            o.df[k] = e.quasi_static.df_mtu_dl_ce;
            o.dsee[k] = e.quasi_static.df_see_dl_see;
            o.a[k] = e.activity.a;
            o.branch[k] = e.contraction.branch;
        }
    }
    Ok(())
}

/// The controller's inputs from the signals of the last plant stage (`sense`) at `(t, y)`.
/// Without delays every sensed signal is the current one and is read in place (l_CE from `y`,
/// l̇_CE and τ_MTU from the plant stage); with delays, the values `sense` read from the
/// history.
pub(super) fn control_inputs<'a>(
    ws: &'a Work,
    data: &'a PlantData,
    layout: &SimLayout,
    undelayed: bool,
    full_stiffness: bool,
    t: f64,
    y: &'a [f64],
) -> ControlInputs<'a> {
    let (theta_tau, l_ce, l_ce_dot, l_ce_theta, tau_mtu) = if undelayed {
        let l_ce = &y[layout.l_ce.clone()];
        (&ws.theta[..], l_ce, &ws.l_ce_dot[..], l_ce, &ws.tau_mtu[..])
    } else {
        (
            &ws.theta_tau[..],
            &ws.l_ce_s[..],
            &ws.l_ce_dot_s[..],
            &ws.l_ce_theta[..],
            &ws.tau_mtu_s[..],
        )
    };
    ControlInputs {
        t,
        states: &y[layout.ctrl.clone()],
        theta: &ws.theta,
        theta_dot: &ws.theta_dot,
        theta_tau,
        l_ce,
        l_ce_dot,
        l_ce_theta,
        tau_mtu,
        moment_arms: &data.routing.r_vals,
        moment_arm_derivatives: full_stiffness.then_some(&data.routing.dr_vals[..]),
        f_mtu: &ws.f_mtu,
        df_mtu_dl_ce: &ws.df_mtu,
        df_see_dl_see: &ws.df_see,
        x_com: ws.x_com[0],
        x_ankle_l: ws.x_ankle[0],
        x_ankle_r: ws.x_ankle[1],
    }
}

/// The whole-body centre of mass from the world inertias of the last kinematics pass.
pub(super) fn com_of(data: &Data) -> [f64; 3] {
    let c = crate::plant::kinematics::com_from(data);
    [c.x, c.y, c.z]
}
