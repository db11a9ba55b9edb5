//! The chains of a generated body as laid out: their segments and joints, the mono- and
//! bi-articular MTUs over them and the contact points under the legs.

use super::ChainBodyParams;
use crate::model::contact::ContactSection;
use crate::model::muscles::MtuSpec;
use crate::model::paths::PathPointSpec;
use crate::model::skeleton::{BodySection, DofSection};
use crate::plant::skeleton::JointKind;

/// One chain as laid out: its name, the body it hangs from, its first joint centre, its
/// direction (unit z, ±1), segment length and mass.
pub(super) struct Chain {
    name: String,
    parent: String,
    start: [f64; 3],
    dir: f64,
    seg_len: f64,
    seg_mass: f64,
    is_leg: bool,
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn scaled(v: [f64; 3], s: f64) -> [f64; 3] {
    [v[0] * s, v[1] * s, v[2] * s]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The chains of `p`: the legs, the trunk (if any) and the arms, in that order, the arms
/// hanging from the trunk's last segment or from the pelvis (`pelvis_top`: the top of the
/// pelvis).
pub(super) fn lay_out(p: &ChainBodyParams, pelvis_top: [f64; 3]) -> Vec<Chain> {
    let n = p.segments;
    let z_hip = p.leg_length;
    let mut chains = Vec::new();
    let side = [("l", 1.0), ("r", -1.0)];
    for pair in 0..p.leg_pairs {
        for (s, sign) in side {
            chains.push(Chain {
                name: format!("leg{}_{s}", pair + 1),
                parent: "pelvis".into(),
                start: [
                    -(pair as f64) * p.pair_spacing,
                    sign * p.hip_half_width,
                    z_hip,
                ],
                dir: -1.0,
                seg_len: p.leg_length / n as f64,
                seg_mass: p.leg_mass / n as f64,
                is_leg: true,
            });
        }
    }
    let (arm_root, shoulder_z) = if p.trunk {
        chains.push(Chain {
            name: "trunk".into(),
            parent: "pelvis".into(),
            start: pelvis_top,
            dir: 1.0,
            seg_len: p.trunk_length / n as f64,
            seg_mass: p.trunk_mass / n as f64,
            is_leg: false,
        });
        (format!("trunk_{n}"), pelvis_top[2] + p.trunk_length)
    } else {
        ("pelvis".to_string(), pelvis_top[2])
    };
    for pair in 0..p.arm_pairs {
        for (s, sign) in side {
            chains.push(Chain {
                name: format!("arm{}_{s}", pair + 1),
                parent: arm_root.clone(),
                start: [
                    -(pair as f64) * p.pair_spacing,
                    sign * p.shoulder_half_width,
                    shoulder_z,
                ],
                dir: -1.0,
                seg_len: p.arm_length / n as f64,
                seg_mass: p.arm_mass / n as f64,
                is_leg: false,
            });
        }
    }
    chains
}

/// A revolute, actuated DoF about `axis` with limits ±`limit`.
fn revolute_dof(name: String, axis: [f64; 3], limit: f64) -> DofSection {
    DofSection {
        name,
        kind: JointKind::Revolute,
        axis,
        actuated: Some(true),
        limit_lower: Some(-limit),
        limit_upper: Some(limit),
    }
}

/// What the chains add to a body: the segments, the contact points, the MTUs and the names of
/// the actuated DoFs, in order.
#[derive(Default)]
pub(super) struct Parts {
    /// The segments.
    pub(super) bodies: Vec<BodySection>,
    /// The contact points.
    pub(super) contacts: Vec<ContactSection>,
    /// The MTUs.
    pub(super) mtus: Vec<MtuSpec>,
    /// The actuated DoFs.
    pub(super) dof_names: Vec<String>,
}

/// One chain's segment geometry: its direction `u` (and `up`, towards its root), the segment
/// length `l`, the attachment distance `a` and the via point distance `d` from a joint.
struct Segments<'c> {
    ch: &'c Chain,
    u: [f64; 3],
    up: [f64; 3],
    l: f64,
    a: f64,
    d: f64,
}

impl Segments<'_> {
    /// The centre of joint `k` (1-based).
    fn joint(&self, k: usize) -> [f64; 3] {
        add(self.ch.start, scaled(self.u, (k - 1) as f64 * self.l))
    }

    /// The body of segment `k` (1-based; 0 is the chain's parent).
    fn body(&self, k: usize) -> String {
        if k == 0 {
            self.ch.parent.clone()
        } else {
            format!("{}_{k}", self.ch.name)
        }
    }
}

/// Adds chain `ch` to `out`: per segment its body, its joint's DoFs, the mono-articular pair
/// per DoF and the bi-articular pair over the joint and the one before; under a leg's last
/// segment four contact points.
pub(super) fn add_chain(ch: &Chain, p: &ChainBodyParams, out: &mut Parts) {
    let n = p.segments;
    let u = [0.0, 0.0, ch.dir];
    let up = scaled(u, -1.0);
    let l = ch.seg_len;
    let a = p.attachment_fraction * l;
    let d = p.via_offset.min(0.5 * a);
    let g = Segments { ch, u, up, l, a, d };
    let (ixx, izz) = (
        ch.seg_mass * (l * l / 12.0 + p.segment_radius.powi(2) / 4.0),
        ch.seg_mass * p.segment_radius.powi(2) / 2.0,
    );
    for k in 1..=n {
        let j = g.joint(k);
        let mut dofs = Vec::new();
        if p.two_dof_joints {
            dofs.push(revolute_dof(
                format!("{}_{k}_AA", ch.name),
                [1.0, 0.0, 0.0],
                p.aa_limit_deg,
            ));
        }
        dofs.push(revolute_dof(
            format!("{}_{k}_FE", ch.name),
            [0.0, 1.0, 0.0],
            p.fe_limit_deg,
        ));
        out.bodies.push(BodySection {
            name: g.body(k),
            parent: g.body(k - 1),
            joint_centre: j,
            origin: None,
            mass: ch.seg_mass,
            com: add(j, scaled(u, 0.5 * l)),
            inertia: [ixx, ixx, izz],
            inertia_products: None,
            dof: dofs.clone(),
        });
        mono_articular(&g, k, j, &dofs, p, &mut out.mtus);
        out.dof_names.extend(dofs.into_iter().map(|d| d.name));
        // Bi-articular pair over joints k − 1 and k.
        if p.bi_articular && k >= 2 {
            bi_articular(&g, k, j, p, &mut out.mtus);
        }
    }
    if ch.is_leg {
        // Four points around the sole, in the last segment's frame (origin at its joint).
        for (i, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
            .into_iter()
            .enumerate()
        {
            out.contacts.push(ContactSection {
                name: format!("{}_sole_{}", ch.name, i + 1),
                body: g.body(n),
                point: [sx * p.foot_half_length, sy * p.foot_half_width, -l],
            });
        }
    }
}

/// The mono-articular pairs over joint `k` (centre `j`) of `g`'s chain, one per DoF of
/// `dofs`: FE on ±x, AA on ±y.
fn mono_articular(
    g: &Segments<'_>,
    k: usize,
    j: [f64; 3],
    dofs: &[DofSection],
    p: &ChainBodyParams,
    mtus: &mut Vec<MtuSpec>,
) {
    let (u, up, a, d) = (g.u, g.up, g.a, g.d);
    let r = p.moment_arm;
    for ds in dofs {
        let (axis_n, names) = if ds.axis[0] == 1.0 {
            ([0.0, 1.0, 0.0], ["left", "right"])
        } else {
            ([1.0, 0.0, 0.0], ["front", "back"])
        };
        for (suffix, sgn) in names.into_iter().zip([1.0, -1.0]) {
            let off = scaled(axis_n, sgn * r);
            let pt = |b: String, x: [f64; 3]| PathPointSpec {
                body: b,
                at: add(x, off),
                ellipse: None,
            };
            let path = vec![
                pt(g.body(k - 1), add(j, scaled(up, a))),
                pt(g.body(k - 1), add(j, scaled(up, d))),
                pt(g.body(k), add(j, scaled(u, d))),
                pt(g.body(k), add(j, scaled(u, a))),
            ];
            mtus.push(mtu(format!("{}_{suffix}", ds.name), path, p));
        }
    }
}

/// The bi-articular pair of `g`'s chain over joints k − 1 and k (centre `j`).
fn bi_articular(
    g: &Segments<'_>,
    k: usize,
    j: [f64; 3],
    p: &ChainBodyParams,
    mtus: &mut Vec<MtuSpec>,
) {
    let (u, up, a, d) = (g.u, g.up, g.a, g.d);
    let rb = p.bi_articular_moment_arm;
    let ja = g.joint(k - 1);
    for (suffix, sgn) in [("front", 1.0), ("back", -1.0)] {
        let off = [sgn * rb, 0.0, 0.0];
        let pt = |b: String, x: [f64; 3]| PathPointSpec {
            body: b,
            at: add(x, off),
            ellipse: None,
        };
        let path = vec![
            pt(g.body(k - 2), add(ja, scaled(up, a))),
            pt(g.body(k - 2), add(ja, scaled(up, d))),
            pt(g.body(k - 1), add(ja, scaled(u, d))),
            pt(g.body(k - 1), add(j, scaled(up, d))),
            pt(g.body(k), add(j, scaled(u, d))),
            pt(g.body(k), add(j, scaled(u, a))),
        ];
        mtus.push(mtu(
            format!("{}_{}_{k}_{suffix}", g.ch.name, k - 1),
            path,
            p,
        ));
    }
}

/// An MTU over `path` with l_CEopt from its neutral length and a provisional tendon slack
/// length (replaced by the fitted one).
fn mtu(name: String, path: Vec<PathPointSpec>, p: &ChainBodyParams) -> MtuSpec {
    let len: f64 = path.windows(2).map(|w| dist(w[0].at, w[1].at)).sum();
    let l_ce_opt = p.ce_fraction * len;
    MtuSpec {
        name,
        f_max: p.f_max,
        l_ce_opt,
        l_see0: len - l_ce_opt,
        path,
        fit_l_ce_rel: None,
        l_pee0: None,
        f_pee: None,
        nu_pee: None,
        identified: None,
    }
}
