//! The model file: the default DHM against docs/model.md §1, and one test per rejection class,
//! each asserting that the message names the file, the line and the field.

mod common;

use synmove::model::file::{DEFAULT_DHM, ModelFile};
use synmove::model::{ModelError, ModelSource};
use synmove::plant::kinematics::{
    center_of_mass, critical_stiffness, forward_kinematics, point_position_at,
};
use synmove::plant::{Data, DofRole};

#[test]
fn dhm_matches_model_md() {
    let file = ModelFile::default_dhm().expect("embedded model loads");
    let skel = file.skeleton().expect("builds");
    assert_eq!(skel.bodies().len(), 15);
    assert_eq!(skel.nv(), 26);
    assert_eq!(skel.base_dofs().len(), 6);
    assert_eq!(skel.actuated_dofs().len(), 18);
    let passive: Vec<&str> = skel
        .passive_dofs()
        .iter()
        .map(|&i| skel.joint(i).name.as_str())
        .collect();
    assert_eq!(passive, ["Wr_FE_l", "Wr_FE_r"]);
    assert!(skel.free_base().is_some());
    assert!(
        (skel.total_mass() - 86.0).abs() < 0.01,
        "{}",
        skel.total_mass()
    );
    for name in [
        "Lu_AA", "Lu_FE", "Ce_AA", "Ce_FE", "Sh_AA_l", "Sh_FE_l", "Eb_FE_l", "Hp_AA_l", "Hp_FE_l",
        "Kn_FE_l", "An_FE_l", "Sh_AA_r", "Sh_FE_r", "Eb_FE_r", "Hp_AA_r", "Hp_FE_r", "Kn_FE_r",
        "An_FE_r",
    ] {
        let i = skel.dof(name).expect("named DoF");
        assert_eq!(skel.joint(i).role, DofRole::Actuated, "{name}");
    }
    for name in [
        "pelvis",
        "torso",
        "head",
        "upper_arm_l",
        "forearm_l",
        "hand_l",
        "thigh_l",
        "shank_l",
        "foot_l",
        "upper_arm_r",
        "forearm_r",
        "hand_r",
        "thigh_r",
        "shank_r",
        "foot_r",
    ] {
        assert!(skel.body_index(name).is_some(), "{name}");
    }
    // Limits are degrees in the file and radians inside.
    let kn = skel.joint(skel.dof("Kn_FE_l").expect("knee"));
    assert!((kn.limits[0] - (-2f64).to_radians()).abs() < 1e-15);
    assert!((kn.limits[1] - 130f64.to_radians()).abs() < 1e-15);
    // Eight contact points, all on the ground at neutral.
    let contacts = file.contacts(&skel);
    assert_eq!(contacts.len(), 8);
    let mut data = Data::new(&skel);
    let q = vec![0.0; skel.nv()];
    forward_kinematics(&skel, &mut data, &q).expect("dims");
    for c in &contacts {
        assert!(
            point_position_at(&skel, &data, c.body, &c.point).z.abs() < 1e-12,
            "{}",
            c.name
        );
    }
    let com = center_of_mass(&skel, &mut data, &q).expect("dims");
    assert!((com.z - 1.0084).abs() < 1e-3, "COM height {}", com.z);
}

/// Table 1's critical stiffnesses 172 / 467 / 784 N m/rad (hip, knee, ankle), computed as
/// k = m g h at the neutral posture with both legs together, within 10 %.
#[test]
fn critical_stiffnesses_match_table_1() {
    let skel = common::dhm();
    let mut data = Data::new(&skel);
    let q = vec![0.0; skel.nv()];
    for (joints, paper) in [
        (["Hp_AA_l", "Hp_AA_r"], 172.0),
        (["Kn_FE_l", "Kn_FE_r"], 467.0),
        (["An_FE_l", "An_FE_r"], 784.0),
    ] {
        let dofs: Vec<usize> = joints.iter().map(|n| skel.dof(n).expect("DoF")).collect();
        let k = critical_stiffness(&skel, &mut data, &q, &dofs).expect("dims");
        eprintln!(
            "{joints:?}: m = {:.3} kg, h = {:.4} m, k = {:.1} N m/rad (paper {paper})",
            k.mass, k.height, k.stiffness
        );
        assert!(
            (k.stiffness / paper - 1.0).abs() < 0.10,
            "{joints:?}: {} vs {paper}",
            k.stiffness
        );
    }
}

#[test]
fn dumped_default_round_trips() {
    let file = ModelFile::default_dhm().expect("loads");
    let text = toml::to_string(&file).expect("serialises");
    let again = ModelFile::load(&ModelSource::new("again.toml", text)).expect("reloads");
    assert_eq!(file, again);
}

/// The default file with the first `old` after `anchor` replaced by `new`.
fn edit(anchor: &str, old: &str, new: &str) -> String {
    let start = DEFAULT_DHM
        .find(anchor)
        .expect("anchor in the default model");
    let at = start + DEFAULT_DHM[start..].find(old).expect("text after anchor");
    format!(
        "{}{}{}",
        &DEFAULT_DHM[..at],
        new,
        &DEFAULT_DHM[at + old.len()..]
    )
}

/// The 1-based line of the first occurrence of `marker` after `anchor` in `text`.
fn line_of(text: &str, anchor: &str, marker: &str) -> usize {
    let start = text.find(anchor).expect("anchor");
    let at = start + text[start..].find(marker).expect("marker");
    text[..at].matches('\n').count() + 1
}

fn load_err(text: &str) -> ModelError {
    ModelFile::load(&ModelSource::new("bad.toml", text)).expect_err("must be rejected")
}

/// Asserts that the error names `bad.toml`, the line, and (when given) the field.
fn assert_names(err: &ModelError, line: usize, field: Option<&str>, words: &str) {
    let msg = err.to_string();
    assert!(
        msg.contains(&format!("bad.toml:{line}:")),
        "line {line} not in: {msg}"
    );
    if let Some(f) = field {
        assert!(
            msg.contains(&format!("field `{f}`")),
            "field `{f}` not in: {msg}"
        );
    }
    assert!(msg.contains(words), "`{words}` not in: {msg}");
}

#[test]
fn malformed_toml_is_rejected_with_its_line() {
    let text = edit("name = \"torso\"", "mass = 27.769", "mass = = 27.769");
    let err = load_err(&text);
    assert_names(&err, line_of(&text, "name = \"torso\"", "mass ="), None, "");
}

#[test]
fn unknown_key_is_rejected_naming_it() {
    let text = edit(
        "name = \"torso\"",
        "mass = 27.769",
        "mass = 27.769\nmasss = 1.0",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "masss"),
        Some("body[1].masss"),
        "masss",
    );
}

#[test]
fn missing_field_is_rejected_naming_it() {
    let text = edit("name = \"torso\"", "mass = 27.769\n", "");
    let err = load_err(&text);
    let msg = err.to_string();
    assert!(msg.contains("missing field `mass`"), "{msg}");
    assert!(
        msg.contains("body[1]") && msg.contains("bad.toml:"),
        "{msg}"
    );
}

#[test]
fn wrong_type_is_rejected_naming_the_field() {
    let text = edit("name = \"torso\"", "mass = 27.769", "mass = \"heavy\"");
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "mass ="),
        Some("body[1].mass"),
        "",
    );
}

#[test]
fn unknown_dof_type_is_rejected_naming_the_field() {
    let text = edit(
        "name = \"Lu_AA\"",
        "type = \"revolute\"",
        "type = \"spherical\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"Lu_AA\"", "type ="),
        Some("body[1].dof[0].type"),
        "spherical",
    );
}

#[test]
fn non_positive_mass_is_rejected() {
    for bad in ["0.0", "-3.0"] {
        let text = edit(
            "name = \"torso\"",
            "mass = 27.769",
            &format!("mass = {bad}"),
        );
        let err = load_err(&text);
        assert_names(
            &err,
            line_of(&text, "name = \"torso\"", "mass ="),
            Some("body[1].mass"),
            "> 0",
        );
    }
}

#[test]
fn inertia_not_positive_definite_is_rejected() {
    let text = edit(
        "name = \"torso\"",
        "inertia = [0.6891, 0.5085, 0.3199]",
        "inertia = [0.6891, -0.5085, 0.3199]",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "inertia ="),
        Some("body[1].inertia"),
        "positive definite",
    );
    // Products of inertia count: this tensor has a negative eigenvalue.
    let text = edit(
        "name = \"torso\"",
        "inertia = [0.6891, 0.5085, 0.3199]",
        "inertia = [0.6891, 0.5085, 0.3199]\ninertia_products = [0.7, 0.0, 0.0]",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "inertia ="),
        Some("body[1].inertia"),
        "positive definite",
    );
}

#[test]
fn inertia_violating_the_triangle_inequality_is_rejected() {
    let text = edit(
        "name = \"torso\"",
        "inertia = [0.6891, 0.5085, 0.3199]",
        "inertia = [0.9, 0.3, 0.3]",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "inertia ="),
        Some("body[1].inertia"),
        "triangle",
    );
}

#[test]
fn zero_axis_is_rejected() {
    let text = edit(
        "name = \"Lu_FE\"",
        "axis = [0.0, 1.0, 0.0]",
        "axis = [0.0, 0.0, 0.0]",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"Lu_FE\"", "axis ="),
        Some("body[1].dof[1].axis"),
        "non-zero",
    );
}

#[test]
fn unknown_parent_is_rejected() {
    let text = edit(
        "name = \"head\"",
        "parent = \"torso\"",
        "parent = \"torsoo\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"head\"", "parent ="),
        Some("body[2].parent"),
        "unknown parent `torsoo`",
    );
}

#[test]
fn cyclic_parents_are_rejected() {
    // torso → head → torso, cut off from the pelvis.
    let text = edit(
        "name = \"torso\"",
        "parent = \"pelvis\"",
        "parent = \"head\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"torso\"", "parent ="),
        Some("body[1].parent"),
        "cyclic parents: torso → head → torso",
    );
}

#[test]
fn duplicate_names_are_rejected() {
    let text = edit("name = \"head\"", "name = \"head\"", "name = \"torso\"");
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "# Head with neck", "name = \"torso\""),
        Some("body[2].name"),
        "duplicate body name `torso`",
    );
    let text = edit("name = \"Ce_FE\"", "name = \"Ce_FE\"", "name = \"Lu_FE\"");
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"Ce_AA\"", "name = \"Lu_FE\""),
        Some("body[2].dof[1].name"),
        "duplicate DoF name `Lu_FE`",
    );
    let text = edit(
        "name = \"toe_med_r\"",
        "name = \"toe_med_r\"",
        "name = \"toe_lat_r\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(
            &text,
            "name = \"heel_med_r\"",
            "name = \"toe_lat_r\"\nbody = \"foot_r\"\npoint = [0.0678, 0.0391",
        ),
        Some("contact[7].name"),
        "duplicate contact name",
    );
}

#[test]
fn root_rules_are_enforced() {
    // A second root.
    let text = edit(
        "name = \"head\"",
        "parent = \"torso\"",
        "parent = \"world\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"head\"", "parent ="),
        Some("body[2].parent"),
        "second root",
    );
    // Base DoFs carry no flag; joint DoFs must.
    let text = edit(
        "name = \"base_x\"",
        "axis = [1.0, 0.0, 0.0]",
        "axis = [1.0, 0.0, 0.0]\nactuated = true",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"base_x\"", "actuated"),
        Some("body[0].dof[0].actuated"),
        "floating base",
    );
    let text = edit("name = \"Kn_FE_l\"", "actuated = true\n", "");
    let err = load_err(&text);
    assert!(
        err.to_string()
            .contains("field `body[10].dof[0].actuated`: missing field"),
        "{err}"
    );
}

#[test]
fn inverted_or_half_given_limits_are_rejected() {
    let text = edit(
        "name = \"Kn_FE_l\"",
        "limit_upper = 130.0",
        "limit_upper = -20.0",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"Kn_FE_l\"", "limit_upper"),
        Some("body[10].dof[0].limit_upper"),
        "greater than",
    );
    let text = edit("name = \"Kn_FE_l\"", "limit_lower = -2.0\n", "");
    let err = load_err(&text);
    assert!(
        err.to_string()
            .contains("field `body[10].dof[0].limit_lower`"),
        "{err}"
    );
}

#[test]
fn contact_on_unknown_body_is_rejected() {
    let text = edit(
        "name = \"heel_lat_l\"",
        "body = \"foot_l\"",
        "body = \"foot_x\"",
    );
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "name = \"heel_lat_l\"", "body ="),
        Some("contact[0].body"),
        "unknown body `foot_x`",
    );
}

#[test]
fn negative_gravity_is_rejected() {
    let text = DEFAULT_DHM.replace("gravity = 9.81", "gravity = -9.81");
    let err = load_err(&text);
    assert_names(
        &err,
        line_of(&text, "[world]", "gravity"),
        Some("world.gravity"),
        ">= 0",
    );
}

#[test]
fn all_problems_are_reported_at_once() {
    let text = edit("name = \"torso\"", "mass = 27.769", "mass = -1.0");
    let text = text.replacen("parent = \"torso\"", "parent = \"nobody\"", 1);
    let err = load_err(&text);
    assert_eq!(err.problems.len(), 2, "{err}");
}

#[test]
fn unreadable_file_names_the_path() {
    let err =
        ModelFile::from_path(std::path::Path::new("/nonexistent/model.toml")).expect_err("missing");
    assert!(
        err.to_string()
            .starts_with("/nonexistent/model.toml: cannot read"),
        "{err}"
    );
}
