//! The integration loop: the integrator advances the [`ClosedLoop`] from output time to output
//! time (dense output, [`OutputMode::Interpolate`]); at each output the right-hand side is
//! evaluated once more to read every signal, the selected channels are recorded, the fall
//! detector is checked, and progress is reported.
//!
//! The fall detector ends a run when the pelvis is more than `pelvis_drop` (0.25 m) below its
//! start, or when a body that carries no contact point (anything but a foot) touches the ground:
//! its lowest point — the lowest of its joint centre, its COM and its child joints' centres — at
//! or below z = 0. It is checked at every output sample, so the reported time is at most one
//! sample period after the event.
//!
//! A stop asked for by SIGINT or SIGTERM ([`super::interrupt`]) ends the run at the next
//! output sample, after recording it: the result holds the trace so far and
//! [`SimError::Interrupted`] with that sample's time.

use std::time::Instant;

use super::SimError;
use super::interrupt;
use super::system::{ClosedLoop, EventCounts, MtuValues, PhaseTimes};
use super::trace::{Column, Trace, glob};
use crate::control::SIGNALS;
use crate::control::SignalDomain;
use crate::ode::{Adams, DormandPrince, Integrator, OdeError, OdeOptions, OutputMode, Stats};
use crate::plant::JointKind;
use crate::plant::contact::ContactPhase;
use crate::plant::skeleton::Data;

/// Which integrator runs the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Shampine–Gordon variable-order Adams (the paper's `de`).
    #[default]
    Adams,
    /// Dormand–Prince 5(4).
    DormandPrince,
}

impl Method {
    /// Its name in scenario files and reports (`adams`, `dormand-prince`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Adams => "adams",
            Self::DormandPrince => "dormand-prince",
        }
    }
}

/// How a run is carried out.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Output (recording) rate \[Hz\].
    pub rate_hz: f64,
    /// Channel patterns to record ([`glob`]); see [`channel_names`] for what exists.
    pub record: Vec<String>,
    /// Times \[s\] at which J^λθ is kept ([`Snapshot`]); must be output times.
    pub snapshots: Vec<f64>,
    /// The integrator.
    pub method: Method,
    /// Its options (default: the paper's, rtol = atol = 1e-6, h_max = 1 ms).
    pub ode: OdeOptions,
    /// The fall detector's pelvis drop \[m\].
    pub pelvis_drop: f64,
    /// The largest trace kept in memory \[MiB\]: a run whose samples (duration × rate + 1
    /// rows of time and the recorded channels, 8 bytes each) would exceed it is refused before
    /// it starts, instead of running out of memory part-way.
    pub max_trace_mib: f64,
    /// Measure where the wall time goes ([`RunResult::phases`]); off in every run but
    /// `synmove bench --phases`.
    pub time_phases: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            duration: 30.0,
            rate_hz: 100.0,
            record: vec!["*".into()],
            snapshots: Vec::new(),
            method: Method::Adams,
            ode: OdeOptions {
                // 20 000 steps per output interval (10 ms at 100 Hz) is a mean step of 0.5 µs:
                // far below anything standing needs; a run that gets there has failed.
                max_steps: 20_000,
                ..OdeOptions::paper()
            },
            pelvis_drop: 0.25,
            max_trace_mib: 2048.0,
            time_phases: false,
        }
    }
}

/// The integrator options of a run: the requested ones, with the history long enough for the
/// controller's sensor delays.
pub(crate) fn ode_options(opts: &RunOptions, sys: &ClosedLoop) -> OdeOptions {
    let mut ode = opts.ode.clone();
    ode.history_steps = ode.history_steps.max(sys.history_steps_needed(ode.h_max));
    ode
}

/// A fall: when it was detected and what fell.
#[derive(Debug, Clone, PartialEq)]
pub struct Fall {
    /// The output time at which it was detected \[s\].
    pub t: f64,
    /// What fell, e.g. `pelvis 0.26 m below its start`.
    pub what: String,
}

/// J^λθ at one time: rows MTUs, columns controlled DoFs.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The time \[s\].
    pub t: f64,
    /// J^λθ (n_MTU × n_θ) \[m/rad\].
    pub j_lambda_theta: nalgebra::DMatrix<f64>,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The recorded channels.
    pub trace: Trace,
    /// The J^λθ snapshots taken.
    pub snapshots: Vec<Snapshot>,
    /// The fall, if the body fell.
    pub fall: Option<Fall>,
    /// The error that ended the run early, if any.
    pub error: Option<SimError>,
    /// The time reached \[s\].
    pub t_end: f64,
    /// The integrator's counters.
    pub stats: Stats,
    /// Wall-clock time \[s\].
    pub wall_s: f64,
    /// The events the closed loop handled, by kind (contact, joint limit, noise, transitions).
    pub events: EventCounts,
    /// Where the wall time went, when [`RunOptions::time_phases`] asked for it.
    pub phases: Option<PhaseTimes>,
}

impl RunResult {
    /// Real-time factor: simulated seconds per wall-clock second.
    #[must_use]
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.t_end / self.wall_s
        } else {
            f64::INFINITY
        }
    }

    /// Whether the run reached its end without a fall or an error.
    #[must_use]
    pub fn completed(&self) -> bool {
        self.fall.is_none() && self.error.is_none()
    }

    /// The run's ending as an error (fall or failure), for callers that treat both alike.
    #[must_use]
    pub fn ending_error(&self) -> Option<SimError> {
        if let Some(e) = &self.error {
            return Some(e.clone());
        }
        self.fall.as_ref().map(|f| SimError::Fell {
            t: f.t,
            what: f.what.clone(),
        })
    }
}

/// Where a channel's value comes from.
#[derive(Debug, Clone, Copy)]
enum Source {
    State(usize),
    LceDot(usize),
    Fmtu(usize),
    Activity(usize),
    U(usize),
    Unoise(usize),
    DfDlce(usize),
    Ksee(usize),
    TauMtu(usize),
    KthetaDiag(usize),
    /// The least τ_MTU within the muscles' isometric reach on controlled DoF j.
    ReachMin(usize),
    /// The greatest τ_MTU within the muscles' isometric reach on controlled DoF j.
    ReachMax(usize),
    /// A controller signal: its position in [`SIGNALS`] and the element.
    Signal(usize, usize),
    Com(usize),
    XComDes,
    ComErr,
    PelvisX,
    PelvisZ,
    HipX,
    ContactNormal(usize),
    ContactSlide(usize),
    /// A contact's phase: 0 free, 1 stick, 2 slip.
    ContactPhase(usize),
    /// A component (x, y, z) of the ground's force on the body at a contact.
    ContactForce(usize, usize),
    PowerActuation,
    PowerPassive,
    PowerContact,
    EnergyKinetic,
    EnergyPotential,
}

fn unit_of_dof(kind: JointKind, rate: u8) -> &'static str {
    match (kind, rate) {
        (JointKind::Revolute, 0) => "rad",
        (JointKind::Revolute, _) => "rad/s",
        (JointKind::Prismatic, 0) => "m",
        (JointKind::Prismatic, _) => "m/s",
    }
}

/// Every channel the loop can record: (name, unit, source).
fn catalog(sys: &ClosedLoop) -> Vec<(String, &'static str, Source)> {
    let mut out = Vec::new();
    let skel = &sys.plant.skeleton;
    let l = sys.layout();
    let x_com0 = sys.x_com0();
    let _ = x_com0;
    for (i, j) in skel.joints().iter().enumerate() {
        out.push((
            format!("q.{}", j.name),
            unit_of_dof(j.kind, 0),
            Source::State(l.q.start + i),
        ));
    }
    for (i, j) in skel.joints().iter().enumerate() {
        out.push((
            format!("qd.{}", j.name),
            unit_of_dof(j.kind, 1),
            Source::State(l.qd.start + i),
        ));
    }
    let mtus: Vec<String> = sys
        .plant
        .muscles
        .mtus
        .iter()
        .map(|m| m.name.clone())
        .collect();
    let dofs = sys.controller.layout().dof_names.clone();
    for (k, m) in mtus.iter().enumerate() {
        out.push((format!("l_ce.{m}"), "m", Source::State(l.l_ce.start + k)));
    }
    for (k, m) in mtus.iter().enumerate() {
        out.push((format!("gamma.{m}"), "-", Source::State(l.gamma.start + k)));
    }
    for (k, m) in mtus.iter().enumerate() {
        out.push((format!("l_ce_dot.{m}"), "m/s", Source::LceDot(k)));
        out.push((format!("f_mtu.{m}"), "N", Source::Fmtu(k)));
        out.push((format!("a.{m}"), "-", Source::Activity(k)));
        out.push((format!("u.{m}"), "-", Source::U(k)));
        out.push((format!("u_noise.{m}"), "-", Source::Unoise(k)));
        out.push((format!("df_dl_ce.{m}"), "N/m", Source::DfDlce(k)));
        out.push((format!("k_see.{m}"), "N/m", Source::Ksee(k)));
    }
    for (j, d) in dofs.iter().enumerate() {
        out.push((format!("tau_mtu.{d}"), "N m", Source::TauMtu(j)));
    }
    for (j, d) in dofs.iter().enumerate() {
        out.push((format!("tau_reach_min.{d}"), "N m", Source::ReachMin(j)));
        out.push((format!("tau_reach_max.{d}"), "N m", Source::ReachMax(j)));
    }
    for (i, &j) in sys.controller.torque_dofs().iter().enumerate() {
        out.push((
            format!("k_theta.{}", dofs[j]),
            "N m/rad",
            Source::KthetaDiag(i),
        ));
    }
    for (slot, (name, domain)) in SIGNALS.iter().enumerate() {
        if *name == "u" {
            continue;
        }
        match domain {
            SignalDomain::Dof => {
                let unit = if name.starts_with("tau") {
                    "N m"
                } else {
                    "rad"
                };
                for (j, d) in dofs.iter().enumerate() {
                    out.push((format!("{name}.{d}"), unit, Source::Signal(slot, j)));
                }
            }
            SignalDomain::Mtu => {
                let unit = if *name == "lambda_theta" { "m" } else { "-" };
                for (k, m) in mtus.iter().enumerate() {
                    out.push((format!("{name}.{m}"), unit, Source::Signal(slot, k)));
                }
            }
        }
    }
    for (i, name) in sys.controller.state_layout().names().iter().enumerate() {
        out.push((format!("ctrl.{name}"), "-", Source::State(l.ctrl.start + i)));
    }
    out.push(("com.x".into(), "m", Source::Com(0)));
    out.push(("com.y".into(), "m", Source::Com(1)));
    out.push(("com.z".into(), "m", Source::Com(2)));
    out.push(("x_com_des".into(), "m", Source::XComDes));
    out.push(("com_err".into(), "m", Source::ComErr));
    out.push(("pelvis.x".into(), "m", Source::PelvisX));
    out.push(("pelvis.z".into(), "m", Source::PelvisZ));
    out.push(("hip.x".into(), "m", Source::HipX));
    for (c, p) in sys.plant.contacts.iter().enumerate() {
        out.push((
            format!("contact.{}.normal", p.name),
            "N",
            Source::ContactNormal(c),
        ));
        out.push((
            format!("contact.{}.slide", p.name),
            "m",
            Source::ContactSlide(c),
        ));
    }
    for (c, p) in sys.plant.contacts.iter().enumerate() {
        out.push((
            format!("contact.{}.state", p.name),
            "0=free 1=stick 2=slip",
            Source::ContactPhase(c),
        ));
        for (a, axis) in ["fx", "fy", "fz"].iter().enumerate() {
            out.push((
                format!("contact.{}.{axis}", p.name),
                "N",
                Source::ContactForce(c, a),
            ));
        }
    }
    out.push(("power.actuation".into(), "W", Source::PowerActuation));
    out.push(("power.passive".into(), "W", Source::PowerPassive));
    out.push(("power.contact".into(), "W", Source::PowerContact));
    out.push(("energy.kinetic".into(), "J", Source::EnergyKinetic));
    out.push(("energy.potential".into(), "J", Source::EnergyPotential));
    out
}

/// The names of every channel a run of `sys` can record, in recording order.
#[must_use]
pub fn channel_names(sys: &ClosedLoop) -> Vec<String> {
    catalog(sys).into_iter().map(|(n, _, _)| n).collect()
}

/// Fixed geometry the recorder and the fall detector need.
struct Probe {
    pelvis_joint: usize,
    hip_joints: Vec<usize>,
    contact_start: Vec<nalgebra::Vector2<f64>>,
    /// Per non-foot body: the joints whose centres bound it (own and children's), and its
    /// joint (for the COM).
    bodies: Vec<(String, usize, Vec<usize>)>,
    z0_pelvis: f64,
}

impl Probe {
    fn new(sys: &ClosedLoop) -> Self {
        let skel = &sys.plant.skeleton;
        let data = &sys.plant_data().skel;
        let base = skel.free_base();
        let pelvis_joint = base.map_or(0, |b| b.dofs[5]);
        let hip_joints = ["Hp_FE_l", "Hp_FE_r"]
            .iter()
            .filter_map(|n| skel.dof_index(n))
            .collect();
        let contact_start = (0..sys.plant.contacts.len())
            .map(|c| sys.plant.contact_kinematics(sys.plant_data(), c).p.xy())
            .collect();
        let feet: Vec<usize> = sys.plant.contacts.iter().map(|c| c.body).collect();
        let bodies = skel
            .bodies()
            .iter()
            .enumerate()
            .filter(|(b, _)| !feet.contains(b))
            .map(|(_, body)| {
                let mut joints = vec![body.joint];
                joints.extend_from_slice(skel.children(body.joint));
                (body.name.clone(), body.joint, joints)
            })
            .collect();
        Self {
            pelvis_joint,
            hip_joints,
            contact_start,
            bodies,
            z0_pelvis: data.o_m_i[pelvis_joint].pos.z,
        }
    }

    /// The integrator's error `e`, with where the body was at the last step it accepted:
    /// the pelvis's drop and the COM's antero-posterior error, and the contact transitions
    /// since the last output sample (`since`: its time and the count then) — a run that stalls
    /// on a cascade of contact events says so (the run has ended, so the buffer allocated here
    /// costs nothing that matters).
    fn at_failure<I: Integrator>(
        &self,
        sys: &mut ClosedLoop,
        integ: &I,
        e: OdeError,
        since: (f64, u64),
    ) -> SimError {
        let mut y = vec![0.0; integ.dim()];
        let Ok(t) = integ.last_accepted(&mut y) else {
            return SimError::Ode(e);
        };
        if sys.observe(t, &y, integ.history()).is_err() {
            return SimError::Ode(e);
        }
        let z = sys.plant_data().skel.o_m_i[self.pelvis_joint].pos.z;
        let com_err = Sample::new(sys, self, t, &y, &[]).value(Source::ComErr);
        let mut state = format!(
            "the pelvis was {:.3} m below its start and the COM {:+.3} m ahead of its set-point",
            self.z0_pelvis - z,
            com_err
        );
        let (t_out, before) = since;
        let all = sys.contact_transitions();
        if all > before {
            state.push_str(&format!(
                "; {} contact transitions since the output at t = {t_out} s ({all} in all)",
                all - before
            ));
        }
        SimError::OdeDuringRun { t, error: e, state }
    }

    fn fall(&self, sys: &ClosedLoop, drop: f64) -> Option<String> {
        let data = &sys.plant_data().skel;
        let z = data.o_m_i[self.pelvis_joint].pos.z;
        if z < self.z0_pelvis - drop {
            return Some(format!(
                "pelvis {:.3} m below its start (limit {drop} m)",
                self.z0_pelvis - z
            ));
        }
        for (name, joint, joints) in &self.bodies {
            let com_z = data.o_inertia[*joint].com.z;
            let low = joints
                .iter()
                .map(|&j| data.o_m_i[j].pos.z)
                .fold(com_z, f64::min);
            if low <= 0.0 {
                return Some(format!(
                    "{name} touches the ground (lowest point z = {low:.3} m)"
                ));
            }
        }
        None
    }
}

/// One output sample's view of what `sys` last evaluated, at time `t` and state `y`: what every
/// channel reads is looked up once per sample, not once per channel.
struct Sample<'a> {
    sys: &'a ClosedLoop,
    probe: &'a Probe,
    y: &'a [f64],
    reach: &'a [(f64, f64)],
    mv: MtuValues<'a>,
    data: &'a Data,
    com: [f64; 3],
    x_com_des: f64,
}

impl<'a> Sample<'a> {
    /// `reach`: the torque reach at `y` ([`ClosedLoop::torque_reach`]) when a reach channel is
    /// recorded, else empty.
    fn new(
        sys: &'a ClosedLoop,
        probe: &'a Probe,
        t: f64,
        y: &'a [f64],
        reach: &'a [(f64, f64)],
    ) -> Self {
        let (com, ankles) = sys.com();
        Sample {
            sys,
            probe,
            y,
            reach,
            mv: sys.mtu_values(),
            data: &sys.plant_data().skel,
            com,
            x_com_des: 0.5 * (ankles[0] + ankles[1]) + sys.x_com_offset(t),
        }
    }

    /// Channel `s`.
    fn value(&self, s: Source) -> f64 {
        let (sys, probe, data, mv) = (self.sys, self.probe, self.data, &self.mv);
        match s {
            Source::State(i) => self.y[i],
            Source::LceDot(k) => mv.l_ce_dot[k],
            Source::Fmtu(k) => mv.f_mtu[k],
            Source::Activity(k) => mv.activity[k],
            Source::U(k) => mv.u[k],
            Source::Unoise(k) => mv.u_noise[k],
            Source::DfDlce(k) => mv.df_mtu_dl_ce[k],
            Source::Ksee(k) => mv.df_see_dl_see[k],
            Source::TauMtu(j) => sys.tau_mtu()[j],
            Source::KthetaDiag(i) => {
                let c = sys.controller.torque_dofs().len();
                sys.controller.signals().k_theta[i * c + i]
            }
            Source::ReachMin(j) => self.reach.get(j).map_or(f64::NAN, |r| r.0),
            Source::ReachMax(j) => self.reach.get(j).map_or(f64::NAN, |r| r.1),
            Source::Signal(slot, i) => sys
                .controller
                .signals()
                .get_at(slot)
                .map_or(f64::NAN, |v| v[i]),
            Source::Com(a) => self.com[a],
            Source::XComDes => self.x_com_des,
            Source::ComErr => self.com[0] - self.x_com_des,
            Source::PelvisX => data.o_m_i[probe.pelvis_joint].pos.x,
            Source::PelvisZ => data.o_m_i[probe.pelvis_joint].pos.z,
            Source::HipX => {
                let n = probe.hip_joints.len().max(1) as f64;
                probe
                    .hip_joints
                    .iter()
                    .map(|&j| data.o_m_i[j].pos.x)
                    .sum::<f64>()
                    / n
            }
            Source::ContactNormal(c) => sys.contact_outputs()[c].normal,
            Source::ContactSlide(c) => {
                let p = sys.plant.contact_kinematics(sys.plant_data(), c).p.xy();
                (p - probe.contact_start[c]).norm()
            }
            Source::ContactPhase(c) => match sys.contacts()[c].phase {
                ContactPhase::Free => 0.0,
                ContactPhase::Stick => 1.0,
                ContactPhase::Slip => 2.0,
            },
            Source::ContactForce(c, a) => sys.contact_outputs()[c].force[a],
            Source::PowerActuation => sys.element_powers(self.y).actuation,
            Source::PowerPassive => sys.element_powers(self.y).passive,
            Source::PowerContact => sys.element_powers(self.y).contact,
            Source::EnergyKinetic => sys.mechanical_energy().0,
            Source::EnergyPotential => sys.mechanical_energy().1,
        }
    }
}

/// Runs the closed loop from `x0` for `opts.duration`, calling `progress(t)` at every output.
///
/// Never panics on a failing simulation: a fall or an integration error ends the run early and
/// is reported in the [`RunResult`] with the trace recorded so far.
///
/// # Errors
/// Only for invalid options (a record pattern that matches nothing, a bad rate).
pub fn run(
    sys: &mut ClosedLoop,
    x0: &[f64],
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunResult, SimError> {
    match opts.method {
        Method::Adams => {
            let mut integ = Adams::new(sys.layout().len(), ode_options(opts, sys))?;
            run_with(&mut integ, sys, x0, opts, progress)
        }
        Method::DormandPrince => {
            let mut integ = DormandPrince::new(sys.layout().len(), ode_options(opts, sys))?;
            run_with(&mut integ, sys, x0, opts, progress)
        }
    }
}

fn run_with<I: Integrator>(
    integ: &mut I,
    sys: &mut ClosedLoop,
    x0: &[f64],
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunResult, SimError> {
    if !(opts.rate_hz > 0.0 && opts.rate_hz.is_finite()) {
        return Err(SimError::Scenario(format!(
            "output rate must be finite and > 0 (got {})",
            opts.rate_hz
        )));
    }
    if !(opts.duration >= 0.0 && opts.duration.is_finite()) {
        return Err(SimError::Scenario(format!(
            "duration must be finite and ≥ 0 (got {})",
            opts.duration
        )));
    }
    let cat = catalog(sys);
    for p in &opts.record {
        if !cat.iter().any(|(n, _, _)| glob(p, n)) {
            return Err(SimError::Scenario(format!(
                "record pattern `{p}` matches no channel (e.g. `q.Hp_FE_l`, `f_mtu.*`, `com_err`)"
            )));
        }
    }
    let chosen: Vec<&(String, &'static str, Source)> = cat
        .iter()
        .filter(|(n, _, _)| opts.record.iter().any(|p| glob(p, n)))
        .collect();
    let rows = (opts.duration * opts.rate_hz).round() + 1.0;
    let mib = rows * (chosen.len() + 1) as f64 * 8.0 / (1024.0 * 1024.0);
    if mib.is_nan() || mib > opts.max_trace_mib {
        return Err(SimError::Scenario(format!(
            "the trace would take {mib:.0} MiB ({rows:.0} samples at {} Hz × {} channels), more \
             than the limit of {} MiB: lower the output rate, record fewer channels \
             ([output] record) or raise [output] max_trace_mib",
            opts.rate_hz,
            chosen.len() + 1,
            opts.max_trace_mib
        )));
    }
    let mut trace = Trace::new(
        chosen
            .iter()
            .map(|(n, u, _)| Column {
                name: n.clone(),
                unit: (*u).to_string(),
            })
            .collect(),
    );
    // The size check above bounds this reservation by `max_trace_mib`, which a scenario may
    // raise beyond the machine's memory: then the run is refused, not the process aborted.
    trace.try_reserve(rows as usize).map_err(|e| {
        SimError::Scenario(format!(
            "the trace of {rows:.0} samples × {} channels ({mib:.0} MiB) cannot be allocated: \
             {e}; lower the duration, the output rate or [output] max_trace_mib",
            chosen.len() + 1
        ))
    })?;
    sys.time_phases(opts.time_phases);
    let start = Instant::now();
    let mut y = x0.to_vec();
    let mut row = vec![0.0; chosen.len()];
    let mut snapshots = Vec::new();
    let result = |trace: Trace,
                  snapshots: Vec<Snapshot>,
                  fall: Option<Fall>,
                  error: Option<SimError>,
                  t_end: f64,
                  integ: &I,
                  sys: &ClosedLoop| RunResult {
        trace,
        snapshots,
        fall,
        error,
        t_end,
        stats: integ.stats().clone(),
        wall_s: start.elapsed().as_secs_f64(),
        events: sys.event_counts(),
        phases: sys.phase_times(),
    };

    if let Err(e) = integ.init(sys, 0.0, &y) {
        let err = sys.take_fault().unwrap_or(SimError::Ode(e));
        return Ok(result(trace, snapshots, None, Some(err), 0.0, integ, sys));
    }
    if let Err(e) = sys.observe(0.0, &y, integ.history()) {
        return Ok(result(trace, snapshots, None, Some(e), 0.0, integ, sys));
    }
    let probe = Probe::new(sys);
    // The torque reach, once per sample, when a channel of it is recorded.
    let mut reach = if chosen
        .iter()
        .any(|(_, _, s)| matches!(s, Source::ReachMin(_) | Source::ReachMax(_)))
    {
        vec![(f64::NAN, f64::NAN); sys.actuated().len()]
    } else {
        Vec::new()
    };
    let mut sample = |t: f64, y: &[f64], sys: &ClosedLoop, trace: &mut Trace| {
        if !reach.is_empty() && sys.torque_reach(y, &mut reach).is_err() {
            reach.fill((f64::NAN, f64::NAN));
        }
        let at = Sample::new(sys, &probe, t, y, &reach);
        for (o, (_, _, s)) in row.iter_mut().zip(&chosen) {
            *o = at.value(*s);
        }
        trace.push(t, &row);
    };
    let take_snapshot = |t: f64, sys: &ClosedLoop, snaps: &mut Vec<Snapshot>| {
        if opts.snapshots.iter().any(|&s| (s - t).abs() < 1e-9) {
            snaps.push(Snapshot {
                t,
                j_lambda_theta: sys.controller.j_lambda_theta_dense(),
            });
        }
    };
    sample(0.0, &y, sys, &mut trace);
    take_snapshot(0.0, sys, &mut snapshots);
    progress(0.0);
    if let Some(signal) = interrupt::pending() {
        let stop = SimError::Interrupted { t: 0.0, signal };
        return Ok(result(trace, snapshots, None, Some(stop), 0.0, integ, sys));
    }

    let n_out = (opts.duration * opts.rate_hz).round() as u64;
    let mut t_end = 0.0;
    let mut transitions_then = sys.contact_transitions();
    for i in 1..=n_out {
        let tout = i as f64 / opts.rate_hz;
        if let Err(e) = integ.advance(sys, tout, OutputMode::Interpolate, &mut y) {
            let err = match sys.take_fault() {
                Some(f) => f,
                None => probe.at_failure(sys, integ, e, (t_end, transitions_then)),
            };
            return Ok(result(trace, snapshots, None, Some(err), t_end, integ, sys));
        }
        let recording = Instant::now();
        if let Err(e) = sys.observe(tout, &y, integ.history()) {
            return Ok(result(trace, snapshots, None, Some(e), t_end, integ, sys));
        }
        t_end = tout;
        transitions_then = sys.contact_transitions();
        sample(tout, &y, sys, &mut trace);
        sys.add_recorder_time(recording.elapsed().as_secs_f64());
        take_snapshot(tout, sys, &mut snapshots);
        progress(tout);
        if let Some(what) = probe.fall(sys, opts.pelvis_drop) {
            let fall = Fall { t: tout, what };
            return Ok(result(
                trace,
                snapshots,
                Some(fall),
                None,
                t_end,
                integ,
                sys,
            ));
        }
        if let Some(signal) = interrupt::pending() {
            let stop = SimError::Interrupted { t: tout, signal };
            return Ok(result(
                trace,
                snapshots,
                None,
                Some(stop),
                t_end,
                integ,
                sys,
            ));
        }
    }
    Ok(result(trace, snapshots, None, None, t_end, integ, sys))
}
