//! The viewer's static drawing: the points it draws (joint centres, centres of mass, segment
//! ends, contacts, path points), how each is found at a frame, and what connects them.

use nalgebra::Vector3;
use serde_json::json;

use crate::plant::Skeleton;
use crate::plant::assembly::Plant;
use crate::plant::kinematics::{body_pose_at, point_position_at};

/// How one drawn point is found at a frame.
#[derive(Debug, Clone, Copy)]
pub(super) enum Recipe {
    /// The origin of joint frame `j` (a joint centre).
    JointCentre(usize),
    /// Body `b`'s centre of mass.
    BodyCom(usize),
    /// Where body `b`'s segment leaves its parent `p`: the parent's long axis (its joint centre
    /// → its COM) at the height of `b`'s joint (as `synmove draw`).
    Attach { b: usize, p: usize },
    /// The tip of a hand: from its joint through its COM and as far again.
    Tip(usize),
    /// Contact point `c`.
    Contact(usize),
    /// The whole-body centre of mass.
    WholeCom,
    /// Point `k` of the routing's flat list of path points in the world.
    Path(usize),
}

/// The static drawing: which points exist and what connects them.
pub(super) struct Layout {
    pub(super) recipes: Vec<Recipe>,
    pub(super) bodies: Vec<serde_json::Value>,
    pub(super) contacts: Vec<serde_json::Value>,
    pub(super) muscles: Vec<serde_json::Value>,
    pub(super) whole_com: usize,
    pub(super) pelvis: usize,
}

fn side(name: &str) -> &'static str {
    if name.ends_with("_l") {
        "l"
    } else if name.ends_with("_r") {
        "r"
    } else {
        "c"
    }
}

fn parent_body(skel: &Skeleton, b: usize) -> Option<usize> {
    skel.support(skel.body(b).joint)
        .iter()
        .rev()
        .skip(1)
        .find_map(|&j| skel.joint(j).body)
}

impl Layout {
    pub(super) fn new(plant: &Plant) -> Self {
        let skel = &plant.skeleton;
        let mut recipes = Vec::new();
        let mut add = |r: Recipe| {
            recipes.push(r);
            recipes.len() - 1
        };
        let nb = skel.bodies().len();
        let centre: Vec<usize> = (0..nb)
            .map(|b| add(Recipe::JointCentre(skel.body(b).joint)))
            .collect();
        let com: Vec<usize> = (0..nb).map(|b| add(Recipe::BodyCom(b))).collect();
        let mut bodies = Vec::with_capacity(nb);
        for b in 0..nb {
            let body = skel.body(b);
            let mut lines = Vec::new();
            let parent = parent_body(skel, b);
            if let Some(p) = parent {
                let from = add(Recipe::Attach { b, p });
                let own_side = side(&body.name);
                let parent_side = side(&skel.body(p).name);
                lines.push(json!({"a": from, "b": centre[b], "side": own_side, "w": 4}));
                lines.push(json!({"a": centre[p], "b": from, "side": parent_side, "w": 4}));
            }
            let has_child = skel
                .bodies()
                .iter()
                .any(|o| o.joint != body.joint && skel.support(o.joint).contains(&body.joint));
            let own: Vec<usize> = (0..plant.contacts.len())
                .filter(|&c| plant.contacts[c].body == b)
                .collect();
            let mut outline = Vec::new();
            let mut head = false;
            if !own.is_empty() {
                outline = own.iter().map(|&c| add(Recipe::Contact(c))).collect();
                outline.push(centre[b]);
            } else if !has_child {
                if body.name.starts_with("head") {
                    head = true;
                    lines.push(
                        json!({"a": centre[b], "b": com[b], "side": side(&body.name), "w": 3}),
                    );
                } else {
                    let tip = add(Recipe::Tip(b));
                    lines.push(json!({"a": centre[b], "b": tip, "side": side(&body.name), "w": 3}));
                }
            }
            bodies.push(json!({
                "name": body.name,
                "side": side(&body.name),
                "centre": centre[b],
                "com": com[b],
                "joint": parent.is_some(),
                "lines": lines,
                "outline": outline,
                "head": head,
            }));
        }
        let contacts = plant
            .contacts
            .iter()
            .enumerate()
            .map(|(c, p)| {
                json!({
                    "name": p.name,
                    "side": side(&skel.body(p.body).name),
                    "point": add(Recipe::Contact(c)),
                })
            })
            .collect();
        let whole_com = add(Recipe::WholeCom);
        let muscles = (0..plant.routing.n_mtu())
            .map(|m| {
                let pts: Vec<usize> = plant
                    .routing
                    .point_range(m)
                    .map(|k| add(Recipe::Path(k)))
                    .collect();
                json!({ "name": plant.muscles.mtus[m].name, "points": pts })
            })
            .collect();
        let root = (0..nb)
            .find(|&b| parent_body(skel, b).is_none())
            .unwrap_or(0);
        Self {
            recipes,
            bodies,
            contacts,
            muscles,
            whole_com,
            pelvis: centre[root],
        }
    }

    /// The world position of every point, in recipe order, from the kinematics and path points
    /// last placed in `pd`.
    pub(super) fn place(
        &self,
        plant: &Plant,
        pd: &crate::plant::assembly::PlantData,
    ) -> Vec<Vector3<f64>> {
        let skel = &plant.skeleton;
        let data = &pd.skel;
        let com_of = |b: usize| {
            let body = skel.body(b);
            body_pose_at(skel, data, b).act_point(&body.inertia.com)
        };
        self.recipes
            .iter()
            .map(|r| match *r {
                Recipe::JointCentre(j) => data.o_m_i[j].pos,
                Recipe::BodyCom(b) => com_of(b),
                Recipe::Attach { b, p } => {
                    let centre = data.o_m_i[skel.body(b).joint].pos;
                    let pc = data.o_m_i[skel.body(p).joint].pos;
                    let dir = com_of(p) - pc;
                    if dir.norm() < 1e-6 {
                        pc
                    } else {
                        let d = dir.normalize();
                        pc + d * (centre - pc).dot(&d)
                    }
                }
                Recipe::Tip(b) => {
                    let centre = data.o_m_i[skel.body(b).joint].pos;
                    centre + (com_of(b) - centre) * 2.0
                }
                Recipe::Contact(c) => {
                    let p = &plant.contacts[c];
                    point_position_at(skel, data, p.body, &p.point)
                }
                Recipe::WholeCom => {
                    let m: f64 = data.o_inertia.iter().map(|i| i.mass).sum();
                    if m > 0.0 {
                        data.o_inertia
                            .iter()
                            .map(|i| i.com * i.mass)
                            .sum::<Vector3<f64>>()
                            / m
                    } else {
                        Vector3::zeros()
                    }
                }
                Recipe::Path(k) => pd.routing.points_world[k],
            })
            .collect()
    }
}
