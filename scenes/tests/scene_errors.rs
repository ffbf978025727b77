//! Bad scene files fail with the file, the line and the field named.

use scenes::{Scene, SceneError};

const FILE: &str = "bad_scene.toml";

/// A valid scene; each test replaces one line.
const BASE: &str = r#"name = "t"
seed = 3
ambient = 0.3

[robot]
head = { pan = 0.0, tilt = -0.6 }
arm_q = [0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0]

[[lights]]
direction = [0.0, 0.0, -1.0]
intensity = 0.7

[[objects]]
name = "table"
kind = "table"
pose = { xyz = [0.75, 0.0, 0.0] }

[[objects]]
name = "engine"
kind = "engine"
on = "table"
at = { xy = [0.7, 0.0] }

[[objects]]
name = "cap"
kind = "cap"
seated_in = "engine"

[[objects]]
name = "box"
kind = "box"
params = { size = [0.1, 0.1, 0.1] }
on = "table"
random = { region_min = [0.4, -0.5], region_max = [1.1, 0.5] }
mass = 0.5

[camera_trajectory]
kind = "head_sweep"
pan = [-0.3, 0.3]
tilt = [-0.7, -0.5]
frames = 10
"#;

/// BASE with 1-based line `line` replaced by `text` (which may hold several lines).
fn with_line(line: usize, text: &str) -> String {
    BASE.lines().enumerate().map(|(i, l)| if i + 1 == line { text } else { l }).collect::<Vec<_>>().join("\n")
}

fn line_of(needle: &str) -> usize {
    BASE.lines().position(|l| l.starts_with(needle)).map(|i| i + 1).unwrap_or_else(|| panic!("{needle}"))
}

/// Parses (and instantiates) `text`, expecting an error that names the file, `line` and `field`.
fn expect_error(text: &str, line: usize, field: &str) -> SceneError {
    let err = match Scene::from_toml_str(text, FILE) {
        Err(e) => e,
        Ok(scene) => scene.instantiate(1).expect_err("scene was accepted"),
    };
    let msg = err.to_string();
    if std::env::var_os("SHOW_SCENE_ERRORS").is_some() {
        eprintln!("{msg}");
    }
    assert!(msg.contains(FILE), "no file in `{msg}`");
    assert!(msg.contains(&format!(":{line}:")), "no line {line} in `{msg}`");
    assert!(msg.contains(field), "no field `{field}` in `{msg}`");
    err
}

#[test]
fn the_base_scene_is_valid() {
    let scene = Scene::from_toml_str(BASE, FILE).unwrap();
    let inst = scene.instantiate(1).unwrap();
    assert_eq!(inst.objects.len(), 4);
    assert_eq!(inst.object("box").unwrap().mass_kg, 0.5);
}

#[test]
fn unknown_kind() {
    let l = line_of("kind = \"engine\"");
    let e = expect_error(&with_line(l, "kind = \"sofa\""), l, "objects[1].kind");
    assert!(matches!(e, SceneError::UnknownKind { .. }));
    assert!(e.to_string().contains("oil_bottle"), "lists the known kinds");
    let l = line_of("kind = \"head_sweep\"");
    expect_error(&with_line(l, "kind = \"orbit\""), l, "camera_trajectory.kind");
}

#[test]
fn missing_fields() {
    // The object's `kind` line removed: toml reports the table, which starts at its `[[objects]]` header.
    let l = line_of("kind = \"engine\"");
    let text = with_line(l, "");
    let header =
        BASE.lines().take(l).collect::<Vec<_>>().iter().rposition(|x| x.starts_with("[[objects]]")).unwrap()
            + 1;
    let e = Scene::from_toml_str(&text, FILE).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SceneError::Syntax { .. }));
    assert!(msg.contains(FILE) && msg.contains("`kind`"), "{msg}");
    let line = match e {
        SceneError::Syntax { line, .. } => line,
        _ => unreachable!(),
    };
    assert!(line >= header && line <= l, "line {line} not within the object ({header}..{l})");
    // Light without intensity.
    let l = line_of("intensity = 0.7");
    let e = Scene::from_toml_str(&with_line(l, ""), FILE).unwrap_err().to_string();
    assert!(e.contains("intensity") && e.contains(FILE), "{e}");
    // An object without any placement.
    let l = line_of("seated_in");
    expect_error(&with_line(l, ""), l - 2, "objects[2].pose");
    // A head sweep without frames.
    let l = line_of("frames = 10");
    expect_error(&with_line(l, ""), line_of("[camera_trajectory]"), "camera_trajectory.frames");
}

#[test]
fn unknown_fields_and_wrong_types() {
    let l = line_of("mass = 0.5");
    let e = expect_error(&with_line(l, "weight = 0.5"), l, "weight");
    assert!(matches!(e, SceneError::Syntax { .. }));
    let e = expect_error(&with_line(l, "mass = \"heavy\""), l, "mass");
    assert!(matches!(e, SceneError::Syntax { .. }));
    let l = line_of("params");
    expect_error(&with_line(l, "params = { radius = 0.1 }"), l, "objects[3].params.radius");
    expect_error(&with_line(l, "params = { size = [0.1, 0.1] }"), l, "objects[3].params.size");
    let l = line_of("[robot]");
    expect_error(&with_line(l, "[robot]\ntorso = 1"), l + 1, "torso");
}

#[test]
fn out_of_range_values() {
    let cases = [
        ("mass = 0.5", "mass = -2.0", "objects[3].mass"),
        ("mass = 0.5", "friction = -0.1", "objects[3].friction"),
        ("mass = 0.5", "restitution = 1.5", "objects[3].restitution"),
        ("mass = 0.5", "color = [0.5, 1.2, 0.0]", "objects[3].color"),
        ("params", "params = { size = [0.1, -0.1, 0.1] }", "objects[3].params.size"),
        ("ambient", "ambient = 2.0", "ambient"),
        ("intensity", "intensity = -1.0", "lights[0].intensity"),
        ("head", "head = { pan = 0.0, tilt = -1.2 }", "robot.head.tilt"),
        ("head", "head = { pan = 3.5, tilt = -0.6 }", "robot.head.pan"),
        ("arm_q", "arm_q = [0.0, 2.5, 0.0, -1.0, 0.0, 1.0, 0.0]", "robot.arm_q[1]"),
        ("seed", "seed = -4", "seed"),
        ("frames", "frames = 0", "camera_trajectory.frames"),
        ("tilt = [", "tilt = [-0.7, 0.9]", "camera_trajectory.tilt[1]"),
    ];
    for (find, replace, field) in cases {
        let l = line_of(find);
        let e = expect_error(&with_line(l, replace), l, field);
        assert!(matches!(e, SceneError::OutOfRange { .. }), "{replace}: {e}");
    }
    let l = line_of("arm_q");
    expect_error(&with_line(l, "arm_q = [0.0, 0.0]"), l, "robot.arm_q");
}

#[test]
fn unknown_targets() {
    let l = line_of("seated_in");
    let e = expect_error(&with_line(l, "seated_in = \"motor\""), l, "objects[2].seated_in");
    assert!(matches!(e, SceneError::BadTarget { .. }));
    assert!(e.to_string().contains("motor"));
    // Seating in something that is not an engine.
    expect_error(&with_line(l, "seated_in = \"table\""), l, "objects[2].seated_in");
    let l = line_of("on = \"table\"");
    let e = expect_error(&with_line(l, "on = \"bench\""), l, "objects[1].on");
    assert!(matches!(e, SceneError::BadTarget { .. }));
    // Duplicate names.
    let l = line_of("name = \"cap\"");
    expect_error(&with_line(l, "name = \"engine\""), l, "objects[2].name");
}

#[test]
fn impossible_random_placement() {
    let l = line_of("random");
    // A region on the table far smaller than the box can fit in without overhanging... and crowded: a
    // 0.9 m box cannot lie on a 0.8 m deep table.
    let text = with_line(line_of("params"), "params = { size = [0.9, 0.9, 0.1] }");
    let e = expect_error(&text, l, "objects[3].random");
    assert!(
        matches!(e, SceneError::Placement { tries, .. } if tries == scenes::scene::DEFAULT_PLACEMENT_TRIES)
    );
    // A region entirely under the engine.
    let text = with_line(l, "random = { region_min = [0.69, -0.01], region_max = [0.71, 0.01], tries = 50 }");
    let e = expect_error(&text, l, "objects[3].random");
    assert!(e.to_string().contains("50 tries"), "{e}");
    // Inverted region.
    let text = with_line(l, "random = { region_min = [0.9, 0.0], region_max = [0.5, 0.1] }");
    expect_error(&text, l, "objects[3].random.region_max");
}

#[test]
fn clutter_batches_are_validated() {
    let extra = "\n[[clutter]]\non = \"table\"\ncount = 3\nregion_min = [0.4, -0.5]\nregion_max = [1.1, 0.5]\nkinds = [\"box\", \"piano\"]\n";
    let text = format!("{BASE}{extra}");
    let line = text.lines().position(|l| l.starts_with("kinds")).unwrap() + 1;
    expect_error(&text, line, "clutter[0].kinds");
    let text = format!("{BASE}{}", extra.replace("count = 3", "count = [5, 2]").replace(", \"piano\"", ""));
    let line = text.lines().position(|l| l.starts_with("count")).unwrap() + 1;
    expect_error(&text, line, "clutter[0].count");
    let ok = format!("{BASE}{}", extra.replace(", \"piano\"", ""));
    let inst = Scene::from_toml_str(&ok, FILE).unwrap().instantiate(9).unwrap();
    assert_eq!(inst.objects.len(), 7);
    assert!(inst.objects.iter().skip(4).all(|o| o.kind.name() == "box"));
}

#[test]
fn syntax_errors_and_io_errors_name_the_file() {
    let e = expect_error(&with_line(3, "ambient = = 0.3"), 3, "ambient");
    assert!(matches!(e, SceneError::Syntax { .. }));
    let e = Scene::load(std::path::Path::new("/no/such/dir/scene.toml")).unwrap_err();
    assert!(e.to_string().contains("/no/such/dir/scene.toml"));
}

#[test]
fn mutated_scene_files_never_panic() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let lines: Vec<&str> = BASE.lines().collect();
    let replacements =
        ["-1", "1e300", "nan", "inf", "0", "\"x\"", "[]", "[1, 2]", "{}", "true", "-0.0", "99999999999"];
    let mut errors = 0;
    for _ in 0..400 {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        for _ in 0..rng.random_range(1..4) {
            let i = rng.random_range(0..l.len());
            match rng.random_range(0..5) {
                0 => {
                    l.remove(i);
                }
                1 => {
                    let dup = l[i].clone();
                    l.insert(i, dup);
                }
                2 => {
                    // Replace the first number on the line.
                    let s = l[i].clone();
                    if let Some(start) = s.find(|c: char| c.is_ascii_digit()) {
                        let end = s[start..]
                            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
                            .map_or(s.len(), |e| start + e);
                        let r = replacements[rng.random_range(0..replacements.len())];
                        l[i] = format!("{}{}{}", &s[..start], r, &s[end..]);
                    }
                }
                3 => {
                    let cut = rng.random_range(0..=l[i].len());
                    if l[i].is_char_boundary(cut) {
                        l[i].truncate(cut);
                    }
                }
                _ => {
                    let j = rng.random_range(0..l.len());
                    l.swap(i, j);
                }
            }
        }
        let text = l.join("\n");
        match Scene::from_toml_str(&text, FILE).and_then(|s| s.instantiate(3)) {
            Ok(_) => {}
            Err(e) => {
                errors += 1;
                let msg = e.to_string();
                assert!(msg.contains(FILE), "{msg}");
            }
        }
    }
    assert!(errors > 100, "mutations should mostly break the file ({errors} errors)");
}
