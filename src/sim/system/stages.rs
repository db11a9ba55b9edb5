//! The right-hand side as named stages, in the order [`ClosedLoop::evaluate`] runs them:
//! kinematics → paths → muscles → generalised forces → passive and contact → sensors →
//! controller → rates ([`Stage`]). Each stage is one function with its `inputs => outputs`
//! line, reading the state and the fields earlier stages wrote and writing its own fields of
//! the workspace ([`Work`]). The paths, muscle and generalised-force stages are free functions
//! of a plant workspace, so the same three serve the state at t and each delayed state
//! y(t − δ) the sensors read. Timing wraps the stages ([`StageTimer`]); it is not a second
//! copy of the pipeline.

use super::*;

/// How [`ClosedLoop::evaluate`] times its stages: [`Untimed`] for the integrator's
/// evaluations, [`PhaseTimes`] when the times are measured. The evaluation is generic over the
/// timer, so the untimed one reads no clock and tests no flag.
pub(super) trait StageTimer {
    /// Runs `f`, the work of `stage`.
    fn stage<R>(&mut self, stage: Stage, f: impl FnOnce() -> R) -> R;
}

/// Runs the stages without timing them.
pub(super) struct Untimed;

impl StageTimer for Untimed {
    #[inline(always)]
    fn stage<R>(&mut self, _stage: Stage, f: impl FnOnce() -> R) -> R {
        f()
    }
}

impl StageTimer for PhaseTimes {
    fn stage<R>(&mut self, stage: Stage, f: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = f();
        self.stage_s[stage.index()] += t0.elapsed().as_secs_f64();
        r
    }
}

impl ClosedLoop {
    /// Kinematics: `(q, q̇) => body poses and velocities` in `data.skel`. With `reuse`, skipped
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

    /// The whole right-hand side `(t, y) => dydt`, stage by stage; errors as values.
    pub(super) fn evaluate<T: StageTimer>(
        &mut self,
        t: f64,
        y: &[f64],
        dydt: &mut [f64],
        history: &History,
        timer: &mut T,
    ) -> Result<(), SimError> {
        self.plant_stages(t, y, history, timer)?;
        timer.stage(Stage::Controller, || self.run_controller(t, y))?;
        timer.stage(Stage::Rates, || self.rates(t, y, dydt, true))
    }

    /// The stages before the controller: kinematics, paths, muscles, generalised forces,
    /// passive and contact forces, sensors.
    pub(super) fn plant_stages<T: StageTimer>(
        &mut self,
        t: f64,
        y: &[f64],
        history: &History,
        timer: &mut T,
    ) -> Result<(), SimError> {
        let l = &self.layout;
        let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
        let (l_ce, gamma) = (&y[l.l_ce.clone()], &y[l.gamma.clone()]);
        timer
            .stage(Stage::Kinematics, || self.kinematics(q, qd, false))
            .map_err(|source| SimError::Runtime {
                t,
                stage: Stage::Kinematics,
                source,
            })?;
        timer.stage(Stage::Paths, || self.paths(qd));
        timer.stage(Stage::Muscles, || self.muscles(t, l_ce, gamma))?;
        timer.stage(Stage::GeneralisedForces, || self.generalised_forces());
        timer.stage(Stage::PassiveAndContact, || self.passive_and_contact(q, qd));
        timer.stage(Stage::Sensors, || self.sensors(t, y, history))
    }

    /// Paths: `(poses, q̇) => l_MTU, R (, ∂R/∂θ with the full joint stiffness), l̇_MTU = R q̇`
    /// (8) into `data.routing`.
    fn paths(&mut self, qd: &[f64]) {
        paths_at(&self.plant, &mut self.data, qd, self.full_stiffness);
    }

    /// Muscles: `(l_CE, γ, l_MTU, l̇_MTU) => l̇_CE, f_MTU, ∂f_MTU/∂l_CE, ∂f_SEE/∂l_SEE, a,
    /// branch` (57), (5), (4) into `ws.mtu`.
    fn muscles(&mut self, t: f64, l_ce: &[f64], gamma: &[f64]) -> Result<(), SimError> {
        let mtu = &mut self.ws.mtu;
        let quasi = QuasiOut {
            df: &mut mtu.df_mtu,
            dsee: &mut mtu.df_see,
            a: &mut mtu.activity,
            branch: &mut mtu.branch,
        };
        muscles_at(
            &self.plant,
            &self.data,
            (l_ce, gamma),
            (&mut mtu.l_ce_dot, &mut mtu.f_mtu),
            Some(quasi),
            self.forced_branches.as_deref(),
        )
        .map_err(|e| e.at(t, &self.plant))
    }

    /// Generalised forces: `(R, f_MTU) => τ_MTU = −Rᵀ f` (9) on all q, and on the controlled
    /// DoFs for the controller.
    fn generalised_forces(&mut self) {
        let ws = &mut self.ws;
        generalised_forces_at(&self.plant, &self.data, &ws.mtu.f_mtu, &mut ws.tau_mtu_q);
        for (tau, &qi) in ws.tau_mtu.iter_mut().zip(&self.actuated) {
            *tau = ws.tau_mtu_q[qi];
        }
    }

    /// Passive and contact forces: `(q, q̇, poses, contact states, τ_MTU) => T = τ_MTU +
    /// τ_lmt + τ_bsh + Σ Jᵀ f_contact` (61–67), and each contact's force.
    fn passive_and_contact(&mut self, q: &[f64], qd: &[f64]) {
        let ws = &mut self.ws;
        ws.tau_q.copy_from_slice(&ws.tau_mtu_q);
        self.plant.passive.add_torques(q, qd, &mut ws.tau_q);
        self.plant.add_contact_forces(
            &self.data,
            &self.contacts,
            &mut ws.contact_out,
            &mut ws.tau_q,
        );
    }

    /// Sensors: `(y, history, poses, l̇_CE, τ_MTU; delays) => θ, θ̇, θ_τ, l_CE, l̇_CE, l_CE,θ,
    /// τ_MTU at their delays, x_COM, x_ankle` (15). Undelayed, only θ and θ̇ are gathered (the
    /// controller reads the rest in place). l̇_CE and τ_MTU are not states: at each distinct
    /// delay δ the paths, muscle and generalised-force stages run again at y(t − δ), on the
    /// delayed workspace, and the entries with that delay are taken from there.
    fn sensors(&mut self, t: f64, y: &[f64], history: &History) -> Result<(), SimError> {
        let l = &self.layout;
        let (q, qd, l_ce) = (&y[l.q.clone()], &y[l.qd.clone()], &y[l.l_ce.clone()]);
        let ws = &mut self.ws;
        let sensed = &mut ws.sensed;
        sensed.x_com = com_of(&self.data.skel);
        sensed.x_ankle = self.ankles.map_or([0.0; 2], |[l, r]| {
            [self.data.skel.o_m_i[l].pos.x, self.data.skel.o_m_i[r].pos.x]
        });
        let Some(dw) = self.delayed.as_mut() else {
            let angles = sensed.theta.iter_mut().zip(&mut sensed.theta_dot);
            for ((theta, theta_dot), &qi) in angles.zip(&self.actuated) {
                *theta = q[qi];
                *theta_dot = qd[qi];
            }
            return Ok(());
        };
        let delays = self.controller.delays();
        let read = |d: f64, i: usize, now: f64| {
            if d > 0.0 {
                history.eval_component(t - d, i)
            } else {
                now
            }
        };
        for (j, &qi) in self.actuated.iter().enumerate() {
            sensed.theta[j] = read(delays.theta[j], l.q.start + qi, q[qi]);
            sensed.theta_dot[j] = read(delays.theta[j], l.qd.start + qi, qd[qi]);
            sensed.theta_tau[j] = read(delays.tau[j], l.q.start + qi, q[qi]);
        }
        sensed.tau_mtu.copy_from_slice(&ws.tau_mtu);
        let mtu_dof = &self.controller.layout().mtu_dof;
        for k in 0..l_ce.len() {
            sensed.l_ce[k] = read(delays.lambda[k], l.l_ce.start + k, l_ce[k]);
            sensed.l_ce_theta[k] = read(delays.theta[mtu_dof[k]], l.l_ce.start + k, l_ce[k]);
        }
        sensed.l_ce_dot.copy_from_slice(&ws.mtu.l_ce_dot);
        let plant = &self.plant;
        for &d in &dw.distinct {
            history.eval(t - d, &mut dw.y);
            let y = &dw.y;
            let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
            let stage = |source| SimError::Runtime {
                t: t - d,
                stage: Stage::Sensors,
                source,
            };
            forward_kinematics(&plant.skeleton, &mut dw.data.skel, q).map_err(stage)?;
            paths_at(plant, &mut dw.data, qd, false);
            muscles_at(
                plant,
                &dw.data,
                (&y[l.l_ce.clone()], &y[l.gamma.clone()]),
                (&mut dw.l_ce_dot, &mut dw.f_mtu),
                None,
                self.forced_branches.as_deref(),
            )
            .map_err(|e| e.at(t - d, plant))?;
            generalised_forces_at(plant, &dw.data, &dw.f_mtu, &mut dw.tau_mtu_q);
            let lambda = delays.lambda.iter().zip(&dw.l_ce_dot);
            for (sensed, (&dk, &v)) in sensed.l_ce_dot.iter_mut().zip(lambda) {
                if dk == d {
                    *sensed = v;
                }
            }
            let tau = delays.tau.iter().zip(&self.actuated);
            for (sensed, (&dj, &qi)) in sensed.tau_mtu.iter_mut().zip(tau) {
                if dj == d {
                    *sensed = dw.tau_mtu_q[qi];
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
        r.map_err(|source| SimError::Control { t, source })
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

    /// Rates: `(u, p^rnd, γ, l̇_CE, q̇, T, ż) => dydt`: the noise (44), the activation
    /// dynamics (56), q̈ by the articulated body algorithm (1), and the controller state rates
    /// ż of the last controller evaluation copied through. With ideal torques, T carries the
    /// last evaluation's τ^des instead of τ_MTU on the torque concepts' DoFs.
    ///
    /// Without `accelerations` the ABA is skipped and `dydt`'s q̈ part is left as it was (for
    /// [`observe`](Self::observe), whose signals need no q̈).
    fn rates(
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
        let gamma_dot = &mut dydt[l.gamma.clone()];
        for ((u_noise, (&u, &p)), (g_dot, &g)) in ws
            .u_noise
            .iter_mut()
            .zip(ws.u.iter().zip(&self.noise_p))
            .zip(gamma_dot.iter_mut().zip(gamma))
        {
            *u_noise = (1.0 + p) * u;
            *g_dot = act.gamma_dot(*u_noise, g);
        }
        dydt[l.l_ce.clone()].copy_from_slice(&ws.mtu.l_ce_dot);
        dydt[l.q.clone()].copy_from_slice(qd);
        if accelerations {
            // Eq. (1): q̈ by the articulated body algorithm, on the poses of the kinematics.
            let ddq = aba_at(&plant.skeleton, &mut self.data.skel, qd, &ws.tau_q, None).map_err(
                |source| SimError::Runtime {
                    t,
                    stage: Stage::Rates,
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
        self.plant_stages(t, y, history, &mut Untimed)?;
        self.rates(t, y, dydt, true)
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
            .plant_stages(t, y, history, &mut Untimed)
            .and_then(|()| self.run_controller(t, y))
            .and_then(|()| self.rates(t, y, &mut dydt, false));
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
        self.evaluate(t, y, dydt, history, &mut Untimed)
    }
}

/// Paths at one state: `(poses in data.skel, q̇) => l_MTU, R (, ∂R/∂θ), l̇_MTU = R q̇` (8) into
/// `data.routing`, on the poses of the last kinematics in `data.skel`.
pub(super) fn paths_at(plant: &Plant, data: &mut PlantData, qd: &[f64], with_derivatives: bool) {
    plant.update_paths_at(data, with_derivatives);
    plant.routing.rates_from_moment_arms(qd, &mut data.routing);
}

/// Where [`muscles_at`] writes at the current state, per MTU, what the controller and the reports
/// read besides l̇_CE and f_MTU: ∂f_MTU/∂l_CE, ∂f_SEE/∂l_SEE, the activity and the
/// force–velocity branch.
pub(super) struct QuasiOut<'a> {
    df: &'a mut [f64],
    dsee: &'a mut [f64],
    a: &'a mut [f64],
    branch: &'a mut [Branch],
}

/// An MTU the muscle stage could not evaluate: its index and the error.
pub(super) struct MtuFailure {
    k: usize,
    source: crate::plant::muscle::MtuError,
}

impl MtuFailure {
    /// Out of line, so that the muscle loop keeps its registers for the MTU laws (measured:
    /// 78 fewer instructions per right-hand side than the failure built in the loop).
    #[cold]
    #[inline(never)]
    fn new(k: usize, source: crate::plant::muscle::MtuError) -> Self {
        Self { k, source }
    }

    /// The failure as the simulation's error at time `t`, naming the MTU.
    pub(super) fn at(self, t: f64, plant: &Plant) -> SimError {
        SimError::Mtu {
            t,
            mtu: plant.muscles.mtus[self.k].name.clone(),
            source: self.source,
        }
    }
}

/// Muscles at one state, for all MTUs: `(l_CE, γ; l_MTU, l̇_MTU in data.routing) => (l̇_CE, f_MTU[, ∂f/∂l_CE,
/// k_SEE, a, branch])` (57), (5), (4), each MTU on the force–velocity branch `branches` holds
/// it to, if given ([`ClosedLoop::force_branches`]).
pub(super) fn muscles_at(
    plant: &Plant,
    data: &PlantData,
    (l_ce, gamma): (&[f64], &[f64]),
    (l_ce_dot, f_mtu): (&mut [f64], &mut [f64]),
    mut quasi: Option<QuasiOut<'_>>,
    branches: Option<&[Branch]>,
) -> Result<(), MtuFailure> {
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
            .map_err(|source| MtuFailure::new(k, source))?;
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

/// Generalised forces at one state: `(R in data.routing, f_MTU) => τ_MTU = −Rᵀ f` (9) on all q.
pub(super) fn generalised_forces_at(
    plant: &Plant,
    data: &PlantData,
    f_mtu: &[f64],
    tau_mtu_q: &mut [f64],
) {
    tau_mtu_q.fill(0.0);
    plant
        .routing
        .add_generalised_forces(&data.routing, f_mtu, tau_mtu_q);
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
    let (s, m) = (&ws.sensed, &ws.mtu);
    let (theta_tau, l_ce, l_ce_dot, l_ce_theta, tau_mtu) = if undelayed {
        let l_ce = &y[layout.l_ce.clone()];
        (&s.theta[..], l_ce, &m.l_ce_dot[..], l_ce, &ws.tau_mtu[..])
    } else {
        (
            &s.theta_tau[..],
            &s.l_ce[..],
            &s.l_ce_dot[..],
            &s.l_ce_theta[..],
            &s.tau_mtu[..],
        )
    };
    ControlInputs {
        t,
        states: &y[layout.ctrl.clone()],
        theta: &s.theta,
        theta_dot: &s.theta_dot,
        theta_tau,
        l_ce,
        l_ce_dot,
        l_ce_theta,
        tau_mtu,
        moment_arms: &data.routing.r_vals,
        moment_arm_derivatives: full_stiffness.then_some(&data.routing.dr_vals[..]),
        f_mtu: &m.f_mtu,
        df_mtu_dl_ce: &m.df_mtu,
        df_see_dl_see: &m.df_see,
        x_com: s.x_com[0],
        x_ankle_l: s.x_ankle[0],
        x_ankle_r: s.x_ankle[1],
    }
}

/// The whole-body centre of mass from the world inertias of the last kinematics pass.
pub(super) fn com_of(data: &Data) -> [f64; 3] {
    let c = crate::plant::kinematics::com_from(data);
    [c.x, c.y, c.z]
}
