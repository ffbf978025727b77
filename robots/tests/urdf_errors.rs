//! Malformed URDF is rejected with errors that name the source and the offending element.

use robots::{KinematicTree, RobotError};

fn err(xml: &str) -> String {
    let e = KinematicTree::from_urdf_str(xml, "bad.urdf").expect_err("should be rejected");
    let msg = e.to_string();
    assert!(msg.contains("bad.urdf"), "error does not name the source: {msg}");
    msg
}

const LINKS: &str = r#"<link name="a"/><link name="b"/><link name="c"/>"#;

fn robot(body: &str) -> String {
    format!(r#"<robot name="r">{body}</robot>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
    )
}

const LIM: &str = r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/>"#;

#[test]
fn a_valid_chain_loads() {
    let xml = robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "prismatic", "b", "c", LIM)
    ));
    let t = KinematicTree::from_urdf_str(&xml, "ok.urdf").unwrap();
    assert_eq!(t.joint_names(), vec!["j1", "j2"]);
    assert_eq!(t.link(t.root_link()).name, "a");
}

#[test]
fn xml_syntax_errors_name_the_source() {
    err("<robot name=\"r\"><link name=\"a\"></robot>");
}

#[test]
fn missing_parent_link_is_named() {
    let msg = err(&robot(&format!("{LINKS}{}", joint("j1", "revolute", "ghost", "b", LIM))));
    assert!(msg.contains("j1") && msg.contains("ghost") && msg.contains("parent"), "{msg}");
}

#[test]
fn missing_child_link_is_named() {
    let msg = err(&robot(&format!("{LINKS}{}", joint("j1", "fixed", "a", "ghost", ""))));
    assert!(msg.contains("ghost") && msg.contains("child"), "{msg}");
}

#[test]
fn cycles_are_detected() {
    let xml = robot(&format!(
        "{LINKS}{}{}{}",
        joint("j1", "fixed", "a", "b", ""),
        joint("j2", "fixed", "b", "c", ""),
        joint("j3", "fixed", "c", "a", "")
    ));
    let msg = err(&xml);
    assert!(msg.contains("cycle"), "{msg}");
    // A cycle beside a proper root: b -> c -> b, a alone is the root but cannot reach them.
    let xml = robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "fixed", "b", "c", ""),
        joint("j2", "fixed", "c", "b", "")
    ));
    assert!(err(&xml).contains("cycle"));
}

#[test]
fn several_roots_are_rejected() {
    let msg = err(&robot(&format!("{LINKS}{}", joint("j1", "fixed", "a", "b", ""))));
    assert!(msg.contains("root") && msg.contains("\"c\""), "{msg}");
}

#[test]
fn bad_limits_are_named() {
    let lim = r#"<axis xyz="0 0 1"/><limit lower="1" upper="-1" velocity="1" effort="1"/>"#;
    let msg = err(&robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "a", "b", lim),
        joint("j2", "fixed", "b", "c", "")
    )));
    assert!(msg.contains("j1") && msg.contains("lower 1 > upper -1"), "{msg}");
    let lim = r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="-2" effort="1"/>"#;
    let msg = err(&robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "a", "b", lim),
        joint("j2", "fixed", "b", "c", "")
    )));
    assert!(msg.contains("j1") && msg.contains("velocity"), "{msg}");
}

#[test]
fn unsupported_joint_types_are_named() {
    let msg = err(&robot(&format!(
        "{LINKS}{}{}",
        joint("jf", "floating", "a", "b", ""),
        joint("j2", "fixed", "b", "c", "")
    )));
    assert!(msg.contains("jf") && msg.contains("floating"), "{msg}");
}

#[test]
fn unknown_mimic_joint_is_named() {
    let mimic = format!(r#"{LIM}<mimic joint="nobody" multiplier="1"/>"#);
    let msg = err(&robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "revolute", "b", "c", &mimic)
    )));
    assert!(msg.contains("j2") && msg.contains("nobody"), "{msg}");
}

#[test]
fn mimic_chains_compose_and_loops_fail() {
    let m = |leader: &str, mult: f64, off: f64| {
        format!(r#"{LIM}<mimic joint="{leader}" multiplier="{mult}" offset="{off}"/>"#)
    };
    let xml = robot(&format!(
        r#"{LINKS}<link name="d"/>{}{}{}"#,
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "revolute", "b", "c", &m("j1", 2.0, 0.1)),
        joint("j3", "revolute", "c", "d", &m("j2", 3.0, 0.2))
    ));
    let t = KinematicTree::from_urdf_str(&xml, "chain.urdf").unwrap();
    assert_eq!(t.num_positions(), 1);
    let j3 = &t.joints()[t.joint_index("j3").unwrap()];
    assert!((j3.position(&[0.5]) - (3.0 * (2.0 * 0.5 + 0.1) + 0.2)).abs() < 1e-12);
    let xml = robot(&format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "a", "b", &m("j2", 1.0, 0.0)),
        joint("j2", "revolute", "b", "c", &m("j1", 1.0, 0.0))
    ));
    assert!(err(&xml).contains("loop"));
}

#[test]
fn duplicates_and_empty_robots_fail() {
    let msg = err(&robot(r#"<link name="a"/><link name="a"/>"#));
    assert!(msg.contains("duplicate link") && msg.contains("'a'"), "{msg}");
    let msg = err(&robot(&format!(
        "{LINKS}{}{}",
        joint("j", "fixed", "a", "b", ""),
        joint("j", "fixed", "b", "c", "")
    )));
    assert!(msg.contains("duplicate joint"), "{msg}");
    err(&robot(""));
}

#[test]
fn zero_axis_and_bad_geometry_fail() {
    let lim = r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" velocity="1" effort="1"/>"#;
    let msg = err(&robot(&format!(
        r#"<link name="a"/><link name="b"/>{}"#,
        joint("j1", "revolute", "a", "b", lim)
    )));
    assert!(msg.contains("j1") && msg.contains("axis"), "{msg}");
    let msg = err(&robot(
        r#"<link name="a"><collision><geometry><sphere radius="-1"/></geometry></collision></link>"#,
    ));
    assert!(msg.contains("'a'") && msg.contains("collision") && msg.contains("radius"), "{msg}");
    let msg = err(&robot(
        r#"<link name="a"><inertial><mass value="-3"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#,
    ));
    assert!(msg.contains("'a'") && msg.contains("mass"), "{msg}");
}

#[test]
fn missing_files_name_the_path() {
    let e = KinematicTree::from_urdf_file(std::path::Path::new("/nonexistent/robot.urdf")).unwrap_err();
    assert!(matches!(e, RobotError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/robot.urdf"));
}

#[test]
fn the_shipped_files_load_from_disk() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf");
    for f in ["iiwa14.urdf", "robotiq_2f85.urdf", "torso_head.urdf"] {
        KinematicTree::from_urdf_file(&dir.join(f)).unwrap();
    }
}
