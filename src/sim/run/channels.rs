//! The channels a run can record: what each is called, its unit and where its value comes
//! from, and one output sample's reading of them.

use super::super::system::{ClosedLoop, MtuValues};
use super::probe::Probe;
use crate::control::{SIGNALS, SignalDomain};
use crate::plant::JointKind;
use crate::plant::contact::ContactPhase;
use crate::plant::skeleton::Data;
use crate::sim::SimLayout;

/// Where a channel's value comes from.
#[derive(Debug, Clone, Copy)]
pub(super) enum Source {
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

/// One recordable channel: its name, its unit and where its value comes from.
pub(super) type Channel = (String, &'static str, Source);

/// Every channel the loop can record: (name, unit, source). The states' channels are named
/// as the layout names them.
pub(super) fn catalog(sys: &ClosedLoop) -> Vec<(String, &'static str, Source)> {
    let mut out = Vec::new();
    let l = sys.layout();
    let names = l.names();
    joint_channels(sys, l, &names, &mut out);
    let mtus: Vec<String> = sys
        .plant
        .muscles
        .mtus
        .iter()
        .map(|m| m.name.clone())
        .collect();
    let dofs = sys.controller.layout().dof_names.clone();
    mtu_channels(&mtus, l, &names, &mut out);
    torque_channels(sys, &dofs, &mut out);
    signal_channels(&dofs, &mtus, &mut out);
    body_channels(l, &names, &mut out);
    contact_channels(sys, &mut out);
    out.push(("power.actuation".into(), "W", Source::PowerActuation));
    out.push(("power.passive".into(), "W", Source::PowerPassive));
    out.push(("power.contact".into(), "W", Source::PowerContact));
    out.push(("energy.kinetic".into(), "J", Source::EnergyKinetic));
    out.push(("energy.potential".into(), "J", Source::EnergyPotential));
    out
}

/// The state `i`'s channel: its layout name, `unit`, and the state itself.
fn state_channel(names: &[String], i: usize, unit: &'static str) -> Channel {
    (names[i].clone(), unit, Source::State(i))
}

/// The joints' positions `q.*` and rates `qd.*`.
fn joint_channels(sys: &ClosedLoop, l: &SimLayout, names: &[String], out: &mut Vec<Channel>) {
    let joints = sys.plant.skeleton.joints();
    for (i, j) in l.q.clone().zip(joints) {
        out.push(state_channel(names, i, unit_of_dof(j.kind, 0)));
    }
    for (i, j) in l.qd.clone().zip(joints) {
        out.push(state_channel(names, i, unit_of_dof(j.kind, 1)));
    }
}

/// The MTUs' states (`l_ce.*`, `gamma.*`) and values (`f_mtu.*`, `u.*`, …).
fn mtu_channels(mtus: &[String], l: &SimLayout, names: &[String], out: &mut Vec<Channel>) {
    for i in l.l_ce.clone() {
        out.push(state_channel(names, i, "m"));
    }
    for i in l.gamma.clone() {
        out.push(state_channel(names, i, "-"));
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
}

/// The controlled DoFs' muscle torques, their isometric reach and K_θ's diagonal.
fn torque_channels(sys: &ClosedLoop, dofs: &[String], out: &mut Vec<Channel>) {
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
}

/// The controller's signals ([`SIGNALS`]), per DoF or per MTU, but `u` (an MTU channel).
fn signal_channels(dofs: &[String], mtus: &[String], out: &mut Vec<Channel>) {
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
}

/// The controller's states `ctrl.*`, the COM and its set-point, the pelvis and the hips.
fn body_channels(l: &SimLayout, names: &[String], out: &mut Vec<Channel>) {
    for i in l.ctrl.clone() {
        out.push(state_channel(names, i, "-"));
    }
    out.push(("com.x".into(), "m", Source::Com(0)));
    out.push(("com.y".into(), "m", Source::Com(1)));
    out.push(("com.z".into(), "m", Source::Com(2)));
    out.push(("x_com_des".into(), "m", Source::XComDes));
    out.push(("com_err".into(), "m", Source::ComErr));
    out.push(("pelvis.x".into(), "m", Source::PelvisX));
    out.push(("pelvis.z".into(), "m", Source::PelvisZ));
    out.push(("hip.x".into(), "m", Source::HipX));
}

/// The contacts' normal forces and slides, then their phases and force components.
fn contact_channels(sys: &ClosedLoop, out: &mut Vec<Channel>) {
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
}

/// The names of every channel a run of `sys` can record, in recording order.
#[must_use]
pub fn channel_names(sys: &ClosedLoop) -> Vec<String> {
    catalog(sys).into_iter().map(|(n, _, _)| n).collect()
}

/// One output sample's view of what `sys` last evaluated, at time `t` and state `y`: what every
/// channel reads is looked up once per sample, not once per channel.
pub(super) struct Sample<'a> {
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
    pub(super) fn new(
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
    pub(super) fn value(&self, s: Source) -> f64 {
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
