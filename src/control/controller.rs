//! [`Controller`]: the preallocated controller and [`Controller::evaluate`], Fig. 4 in one
//! function, on the plain slices of [`ControlInputs`].

#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owner {
    None,
    Torque { concept: usize, slot: usize },
    Angle { concept: usize, slot: usize },
}

/// Everything one controller evaluation reads. Lengths: n_θ for DoF signals, n_MTU for MTU
/// signals, the pattern's nnz for `moment_arms`, its `dr_len` for the derivatives.
#[derive(Debug, Clone, Copy)]
pub struct ControlInputs<'a> {
    /// Time t \[s\].
    pub t: f64,
    /// The controller's ODE states ([`StateLayout`]).
    pub states: &'a [f64],
    /// θ(t, δ_θ) \[rad\] (15).
    pub theta: &'a [f64],
    /// θ̇(t, δ_θ) [rad/s], the derivative of θ^err (θ̇^des is not fed, Sect. 2.2.3).
    pub theta_dot: &'a [f64],
    /// θ(t, δ_τ) \[rad\], for (42) and the concepts.
    pub theta_tau: &'a [f64],
    /// l_CE(t, δ_λ) \[m\] (10, 23).
    pub l_ce: &'a [f64],
    /// l̇_CE(t, δ_λ) [m/s] (11, 23).
    pub l_ce_dot: &'a [f64],
    /// l_CE(t, δ_θ) \[m\] (21), also the l_CE of J^uλ (27).
    pub l_ce_theta: &'a [f64],
    /// τ_MTU(t, δ_τ) \[N m\] on the muscle-actuated DoFs (38).
    pub tau_mtu: &'a [f64],
    /// R \[m\] in the layout's pattern, at the current state (8).
    pub moment_arms: &'a [f64],
    /// ∂R/∂θ \[m/rad\] blocks in the pattern, needed only for (85).
    pub moment_arm_derivatives: Option<&'a [f64]>,
    /// f_MTU \[N\] (used by (85)).
    pub f_mtu: &'a [f64],
    /// Quasi-static ∂f_MTU/∂l_CE [N/m] at fixed γ (74, 86).
    pub df_mtu_dl_ce: &'a [f64],
    /// ∂f_SEE/∂l_SEE [N/m] (74).
    pub df_see_dl_see: &'a [f64],
    /// x_COM \[m\] for the concepts.
    pub x_com: f64,
    /// The left ankle's x \[m\].
    pub x_ankle_l: f64,
    /// The right ankle's x \[m\].
    pub x_ankle_r: f64,
}

/// The whole controller: configuration, concepts and preallocated workspace.
#[derive(Debug)]
pub struct Controller {
    layout: ControlLayout,
    pattern: SparsePattern,
    cfg: ControllerConfig,
    concepts: Vec<Box<dyn MovementConcept>>,
    concept_out: Vec<Vec<f64>>,
    owner: Vec<Owner>,
    torque_dofs: Vec<usize>,
    /// K_θ's block as terms over MTU entries ([`conceptional::stiffness_terms`]).
    stiffness_terms: Vec<conceptional::StiffnessTerm>,
    /// Per torque-controlled DoF, its filter state index, or `NOT_IN_BLOCK`.
    filter_of: Vec<usize>,
    states: StateLayout,
    cocon: CoContraction,
    ratio: Vec<f64>,
    /// K_θ⁻¹'s LU workspace (used when K_θ is not diagonal by structure).
    k_inverse: conceptional::StiffnessInverse,
    /// Whether no MTU spans two torque-controlled DoFs: K_θ's block is then diagonal by
    /// structure (its off-diagonal entries are never written).
    k_diagonal: bool,
    sig: Signals,
}

impl Controller {
    /// Builds the controller for a layout, with the movement concepts that own DoFs.
    ///
    /// # Errors
    /// The layout's and the configuration's errors ([`ControlLayout::pattern`],
    /// [`ControllerConfig::check`]); [`ControlError::DofIndex`] for a concept DoF out of range,
    /// [`ControlError::SharedDof`] for a DoF owned by two concepts, [`ControlError::NoTauGains`]
    /// for a torque concept's DoF without τ-PID gains (all three zero: its τ^des would act on
    /// nothing).
    pub fn new(
        config: &ControllerConfig,
        layout: &ControlLayout,
        concepts: Vec<Box<dyn MovementConcept>>,
    ) -> Result<Self, ControlError> {
        let pattern = layout.pattern()?;
        let (n, m) = (layout.n_dof(), layout.n_mtu());
        config.check(n, m)?;
        let mut owner = vec![Owner::None; n];
        let mut torque_dofs = Vec::new();
        let mut concept_out = Vec::new();
        for (ci, c) in concepts.iter().enumerate() {
            for (slot, &d) in c.dofs().iter().enumerate() {
                if d >= n {
                    return Err(ControlError::DofIndex {
                        of: IndexOf::Concept(c.name().to_string()),
                        dof: d,
                        n_dof: n,
                    });
                }
                if let Owner::Torque { concept, .. } | Owner::Angle { concept, .. } = owner[d] {
                    return Err(ControlError::SharedDof {
                        dof: layout.dof_names[d].clone(),
                        concepts: Box::new([
                            concepts[concept].name().to_string(),
                            c.name().to_string(),
                        ]),
                    });
                }
                owner[d] = match c.kind() {
                    ConceptKind::Torque => {
                        let g = &config.tau;
                        if g.p[d] == 0.0 && g.i[d] == 0.0 && g.d[d] == 0.0 {
                            return Err(ControlError::NoTauGains {
                                concept: c.name().to_string(),
                                dof: layout.dof_names[d].clone(),
                            });
                        }
                        torque_dofs.push(d);
                        Owner::Torque { concept: ci, slot }
                    }
                    ConceptKind::Angle => Owner::Angle { concept: ci, slot },
                };
            }
            concept_out.push(vec![0.0; c.dofs().len()]);
        }
        torque_dofs.sort_unstable();
        let c = torque_dofs.len();
        let mut block = vec![NOT_IN_BLOCK; n];
        for (i, &d) in torque_dofs.iter().enumerate() {
            block[d] = i;
        }
        let filtered: Vec<bool> = torque_dofs
            .iter()
            .map(|&d| config.tau.d[d] != 0.0)
            .collect();
        let states = StateLayout::new(&layout.dof_names, &torque_dofs, &filtered);
        // The filter block holds the filtered DoFs' states in the DoFs' order.
        let mut filter_states = states.tau_filter.clone();
        let filter_of: Vec<usize> = filtered
            .iter()
            .map(|&f| {
                if f {
                    filter_states.next().unwrap_or(NOT_IN_BLOCK)
                } else {
                    NOT_IN_BLOCK
                }
            })
            .collect();
        let cocon = CoContraction::new(&pattern, &layout.mtu_dof, config.rank_tolerance);
        let k_diagonal = (0..m).all(|k| {
            pattern
                .spans(k)
                .iter()
                .filter(|&&d| block[d] != NOT_IN_BLOCK)
                .count()
                <= 1
        });
        let nnz = pattern.nnz();
        let stiffness_terms = conceptional::stiffness_terms(&pattern, &block, c);
        Ok(Self {
            stiffness_terms,
            layout: layout.clone(),
            pattern,
            cfg: config.clone(),
            concepts,
            concept_out,
            owner,
            torque_dofs,
            filter_of,
            states,
            cocon,
            ratio: vec![0.0; m],
            k_inverse: conceptional::StiffnessInverse::new(c),
            k_diagonal,
            sig: {
                let mut sig = Signals::new(n, m, nnz, c);
                sig.u_ref_coc.copy_from_slice(&config.zeta_u);
                sig
            },
        })
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &ControlLayout {
        &self.layout
    }
    /// R's sparsity.
    #[must_use]
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }
    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }
    /// The sensor delays the caller must apply.
    #[must_use]
    pub fn delays(&self) -> &Delays {
        &self.cfg.delays
    }
    /// The delay of l_CE,k in (21): δ_θ of the MTU's DoF.
    #[must_use]
    pub fn l_ce_theta_delay(&self, mtu: usize) -> f64 {
        self.cfg.delays.theta[self.layout.mtu_dof[mtu]]
    }
    /// The controller's ODE states.
    #[must_use]
    pub fn state_layout(&self) -> &StateLayout {
        &self.states
    }
    /// The DoFs a torque concept owns (ascending): the rows/columns of K_θ and J^θτ.
    #[must_use]
    pub fn torque_dofs(&self) -> &[usize] {
        &self.torque_dofs
    }
    /// The signals of the last evaluation.
    #[must_use]
    pub fn signals(&self) -> &Signals {
        &self.sig
    }
    /// The co-contraction workspace: its components, and after
    /// [`compute_co_contraction_basis`](Self::compute_co_contraction_basis) its basis and
    /// pseudo-inverse.
    #[must_use]
    pub fn co_contraction(&self) -> &CoContraction {
        &self.cocon
    }

    /// Computes the whole co-contraction basis from the last evaluation's J^uθ, whatever ζ^θ.
    ///
    /// # Errors
    /// As [`CoContraction::compute_all`].
    pub fn compute_co_contraction_basis(&mut self) -> Result<&CoContraction, ControlError> {
        self.cocon
            .compute_all(&self.sig.j_u_theta, &self.layout.dof_names)?;
        Ok(&self.cocon)
    }

    /// Writes the initial controller states into `x0`: integrals 0, derivative filters at the
    /// initial τ^err (so that τ̇^err starts at 0). `inputs.states` is ignored.
    ///
    /// # Errors
    /// As [`evaluate`](Self::evaluate).
    pub fn initial_states(
        &mut self,
        inputs: &ControlInputs<'_>,
        x0: &mut [f64],
    ) -> Result<(), ControlError> {
        let zeros = vec![0.0; self.states.len()];
        let mut u = vec![0.0; self.layout.n_mtu()];
        let mut xd = vec![0.0; self.states.len()];
        let inp = ControlInputs {
            states: &zeros,
            ..*inputs
        };
        self.evaluate(&inp, &mut u, &mut xd)?;
        x0.fill(0.0);
        for (i, &d) in self.torque_dofs.iter().enumerate() {
            if self.filter_of[i] != NOT_IN_BLOCK {
                x0[self.filter_of[i]] = self.sig.tau_err[d];
            }
        }
        Ok(())
    }

    fn check_inputs(
        &self,
        inp: &ControlInputs<'_>,
        u: &[f64],
        xd: &[f64],
    ) -> Result<(), ControlError> {
        let (n, m) = (self.layout.n_dof(), self.layout.n_mtu());
        let nnz = self.pattern.nnz();
        let s = self.states.len();
        let checks: [(&'static str, usize, usize); 15] = [
            ("states", inp.states.len(), s),
            ("theta", inp.theta.len(), n),
            ("theta_dot", inp.theta_dot.len(), n),
            ("theta_tau", inp.theta_tau.len(), n),
            ("l_ce", inp.l_ce.len(), m),
            ("l_ce_dot", inp.l_ce_dot.len(), m),
            ("l_ce_theta", inp.l_ce_theta.len(), m),
            ("tau_mtu", inp.tau_mtu.len(), n),
            ("moment_arms", inp.moment_arms.len(), nnz),
            ("f_mtu", inp.f_mtu.len(), m),
            ("df_mtu_dl_ce", inp.df_mtu_dl_ce.len(), m),
            ("df_see_dl_see", inp.df_see_dl_see.len(), m),
            ("u (output)", u.len(), m),
            ("state_dot (output)", xd.len(), s),
            (
                "moment_arm_derivatives",
                inp.moment_arm_derivatives
                    .map_or(self.pattern.dr_len(), <[f64]>::len),
                self.pattern.dr_len(),
            ),
        ];
        for (name, got, expected) in checks {
            if got != expected {
                return Err(ControlError::InputLength {
                    name,
                    got,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// One evaluation of the whole architecture (Fig. 4): `inputs => (u, ż)`, with every
    /// intermediate signal kept in [`signals`](Self::signals). Allocation-free.
    ///
    /// # Errors
    /// A wrong input length, a singular stiffness ([`ControlError::SingularStiffness`],
    /// [`ControlError::SingularJointStiffness`]), (85) without ∂R/∂θ, a co-contraction basis
    /// that does not exist (only when some ζ^θ ≠ 0), or a non-finite stimulation.
    pub fn evaluate(
        &mut self,
        inp: &ControlInputs<'_>,
        u_out: &mut [f64],
        state_dot: &mut [f64],
    ) -> Result<(), ControlError> {
        self.check_inputs(inp, u_out, state_dot)?;
        self.transformational_jacobians(inp)?;
        self.concepts_to_set_points(inp);
        if !self.torque_dofs.is_empty() {
            self.torque_controller(inp, state_dot)?;
        }
        self.angle_controllers(inp, state_dot);
        self.structural_signals(inp)?;
        self.stimulation(inp, u_out)
    }

    /// Transformational Jacobians: `(∂f/∂l_CE, k_SEE, R, l_CE,θ) => ∂l_SEE/∂l_CE ratios, J^λθ
    /// (18), J^uλ (27), J^uθ (25)`.
    fn transformational_jacobians(&mut self, inp: &ControlInputs<'_>) -> Result<(), ControlError> {
        let cfg = &self.cfg;
        let sig = &mut self.sig;
        let m = self.ratio.len();
        let (d_sde, df, dsee) = (
            &cfg.d_sde[..m],
            &inp.df_mtu_dl_ce[..m],
            &inp.df_see_dl_see[..m],
        );
        for (k, ratio) in self.ratio.iter_mut().enumerate() {
            *ratio = transformational::length_ratio(cfg.see_ce_ratio, d_sde[k], df[k], dsee[k], k)
                .map_err(|e| match e {
                    ControlError::SingularStiffness { value, .. } => {
                        ControlError::SingularStiffness {
                            mtu: self.layout.mtu_names[k].clone(),
                            value,
                        }
                    }
                    other => other,
                })?;
        }
        // u_ref^coc = ζ^u (33) is constant: set in `new`.
        transformational::jacobians(
            &self.pattern,
            &self.ratio,
            inp.moment_arms,
            &sig.u_ref_coc,
            inp.l_ce_theta,
            &mut sig.j_lambda_theta,
            &mut sig.j_u_lambda,
            &mut sig.j_u_theta,
        );
        Ok(())
    }

    /// Conceptional layer, the concepts (37): `(t, θ_τ, θ̇, x_COM, x_ankle) => τ^des on the
    /// torque concepts' DoFs, θ^des on the angle concepts'` (the τ- and θ-signals cleared).
    fn concepts_to_set_points(&mut self, inp: &ControlInputs<'_>) {
        let sig = &mut self.sig;
        let cin = ConceptInputs {
            t: inp.t,
            theta: inp.theta_tau,
            theta_dot: inp.theta_dot,
            x_com: inp.x_com,
            x_ankle_l: inp.x_ankle_l,
            x_ankle_r: inp.x_ankle_r,
        };
        for (c, out) in self.concepts.iter().zip(self.concept_out.iter_mut()) {
            c.evaluate(&cin, out);
        }
        sig.tau_des.fill(0.0);
        sig.tau_err.fill(0.0);
        sig.tau_pid.fill(0.0);
        sig.theta_des.fill(0.0);
        for d in 0..self.layout.n_dof() {
            match self.owner[d] {
                Owner::None => {}
                Owner::Torque { concept, slot } => sig.tau_des[d] = self.concept_out[concept][slot],
                Owner::Angle { concept, slot } => {
                    sig.theta_des[d] = self.concept_out[concept][slot]
                }
            }
        }
    }

    /// Conceptional layer, the τ-controller: `(τ_MTU, τ^des, filter and integral states) =>
    /// τ^err, τ^PID (38, 39), K_θ and J^θτ = K_θ⁻¹ (41), θ^des_τ (42)` and the states' rates.
    fn torque_controller(
        &mut self,
        inp: &ControlInputs<'_>,
        state_dot: &mut [f64],
    ) -> Result<(), ControlError> {
        let cfg = &self.cfg;
        let sig = &mut self.sig;
        let c = self.torque_dofs.len();
        let st = &self.states;
        let tf = cfg.tau_derivative_time_constant;
        for (i, &d) in self.torque_dofs.iter().enumerate() {
            let e = inp.tau_mtu[d] - sig.tau_des[d];
            sig.tau_err[d] = e;
            let e_dot = if self.filter_of[i] == NOT_IN_BLOCK {
                0.0
            } else {
                let x = inp.states[self.filter_of[i]];
                let r = (e - x) / tf;
                state_dot[self.filter_of[i]] = r;
                r
            };
            let z = inp.states[st.tau.start + i];
            let g = &cfg.tau;
            sig.tau_pid[d] = pid::output(g.p[d], g.d[d], g.integral_limit[d], e, e_dot, z);
            state_dot[st.tau.start + i] = pid::integral_rate(g.i[d], g.integral_limit[d], e, z);
        }
        let dr = match cfg.joint_stiffness {
            JointStiffness::ConstantMomentArms => None,
            JointStiffness::Full => Some(
                inp.moment_arm_derivatives
                    .ok_or(ControlError::MissingMomentArmDerivatives)?,
            ),
        };
        conceptional::joint_stiffness(
            &self.stiffness_terms,
            c,
            inp.moment_arms,
            inp.df_mtu_dl_ce,
            &sig.j_lambda_theta,
            inp.f_mtu,
            dr,
            &mut sig.k_theta,
        );
        if self.k_diagonal {
            conceptional::invert_diagonal(c, &sig.k_theta, &mut sig.j_theta_tau, cfg.rank_tolerance)
        } else {
            self.k_inverse
                .invert(&sig.k_theta, &mut sig.j_theta_tau, cfg.rank_tolerance)
        }
        .map_err(|(col, _)| ControlError::SingularJointStiffness {
            dof: self.layout.dof_names[self.torque_dofs[col]].clone(),
        })?;
        let sign = match cfg.torque_to_angle {
            TorqueToAngle::Servo => 1.0,
            TorqueToAngle::Literal => -1.0,
        };
        for (i, &d) in self.torque_dofs.iter().enumerate() {
            let mut s = 0.0;
            for (j, &dj) in self.torque_dofs.iter().enumerate() {
                s += sig.j_theta_tau[i * c + j] * sig.tau_pid[dj];
            }
            sig.theta_des[d] = inp.theta_tau[d] + sign * s;
        }
        Ok(())
    }

    /// The θλ- and θ-controllers: `(θ, θ^des, θ̇, their states) => θ^err, the PID outputs
    /// (15, 16, 24)` and the states' rates.
    fn angle_controllers(&mut self, inp: &ControlInputs<'_>, state_dot: &mut [f64]) {
        let n = self.layout.n_dof();
        let cfg = &self.cfg;
        let sig = &mut self.sig;
        let st = &self.states;
        for ((e, &th), &th_des) in sig.theta_err[..n]
            .iter_mut()
            .zip(&inp.theta[..n])
            .zip(&sig.theta_des[..n])
        {
            *e = th - th_des;
        }
        let (tl, th) = (
            st.theta_lambda.start..st.theta_lambda.start + n,
            st.theta.start..st.theta.start + n,
        );
        pid::outputs(
            &cfg.theta_lambda,
            &sig.theta_err,
            inp.theta_dot,
            &inp.states[tl.clone()],
            &mut sig.theta_pid_theta_lambda[..n],
            &mut state_dot[tl],
        );
        pid::outputs(
            &cfg.theta,
            &sig.theta_err,
            inp.theta_dot,
            &inp.states[th.clone()],
            &mut sig.theta_pid_theta[..n],
            &mut state_dot[th],
        );
    }

    /// To the structural layer: `(the PID outputs, J^λθ, J^uθ, l_CE, l̇_CE) => λ^θ (21), u^θ
    /// (30), u^θλ (23), u_θ^coc (36)`.
    fn structural_signals(&mut self, inp: &ControlInputs<'_>) -> Result<(), ControlError> {
        let cfg = &self.cfg;
        let sig = &mut self.sig;
        transformational::lambda_theta_and_u_theta(
            &self.pattern,
            inp.l_ce_theta,
            &sig.j_lambda_theta,
            &sig.j_u_theta,
            &sig.theta_pid_theta_lambda,
            &sig.theta_pid_theta,
            &mut sig.lambda_theta,
            &mut sig.u_theta,
        );
        structural::lambda_control(
            &cfg.p_lambda,
            &cfg.d_lambda,
            inp.l_ce,
            inp.l_ce_dot,
            &sig.lambda_theta,
            &mut sig.u_theta_lambda,
        );
        sig.u_theta_coc.fill(0.0);
        self.cocon.add_contribution(
            &sig.j_u_theta,
            &cfg.zeta_theta,
            &self.layout.dof_names,
            &mut sig.u_theta_coc,
        )
    }

    /// The stimulation (14): `u^θλ + u^θ + u_ref^coc + u_θ^coc => u`, clipped to [0, 1].
    fn stimulation(
        &mut self,
        inp: &ControlInputs<'_>,
        u_out: &mut [f64],
    ) -> Result<(), ControlError> {
        let sig = &mut self.sig;
        let m = u_out.len();
        let (u_tl, u_t) = (&sig.u_theta_lambda[..m], &sig.u_theta[..m]);
        let (u_ref, u_coc) = (&sig.u_ref_coc[..m], &sig.u_theta_coc[..m]);
        let (u_unclipped, u_sig) = (&mut sig.u_unclipped[..m], &mut sig.u[..m]);
        for k in 0..m {
            let s = u_tl[k] + u_t[k] + u_ref[k] + u_coc[k];
            if !s.is_finite() {
                return Err(ControlError::NonFinite {
                    mtu: self.layout.mtu_names[k].clone(),
                    t: inp.t,
                });
            }
            u_unclipped[k] = s;
            let uc = s.clamp(0.0, 1.0);
            u_sig[k] = uc;
            u_out[k] = uc;
        }
        Ok(())
    }

    /// The COM set-point offset x_COM,0 \[m\] at time t of the first concept that has one
    /// ([`MovementConcept::x_com_offset`]).
    #[must_use]
    pub fn x_com_offset(&self, t: f64) -> Option<f64> {
        self.concepts.iter().find_map(|c| c.x_com_offset(t))
    }

    /// J^λθ of the last evaluation as a dense n_MTU × n_θ matrix. Allocates.
    #[must_use]
    pub fn j_lambda_theta_dense(&self) -> nalgebra::DMatrix<f64> {
        self.pattern.to_dense(&self.sig.j_lambda_theta)
    }

    /// J^uθ of the last evaluation as a dense n_MTU × n_θ matrix. Allocates.
    #[must_use]
    pub fn j_u_theta_dense(&self) -> nalgebra::DMatrix<f64> {
        self.pattern.to_dense(&self.sig.j_u_theta)
    }
}
