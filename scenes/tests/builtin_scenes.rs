//! Every builtin scene loads and instantiates; objects do not overlap; the cap sits in the engine's port.

use nalgebra::Point3;
use scenes::objects::cap::CAP_PLUG_LENGTH_M;
use scenes::objects::engine::{t_engine_port, PORT_RADIUS_M};
use scenes::scene::{Footprint, Placement, Spot};
use scenes::{builtin, builtin_names, ObjectClass, ObjectKind, Scene, SceneInstance};

fn instances() -> Vec<(Scene, SceneInstance)> {
    builtin_names()
        .iter()
        .map(|name| {
            let scene = builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            let inst = scene.instantiate(scene.seed).unwrap_or_else(|e| panic!("{name}: {e}"));
            (scene, inst)
        })
        .collect()
}

#[test]
fn builtins_load_and_have_the_task_objects() {
    assert!(builtin_names().contains(&"oil_change"));
    assert!(builtin_names().len() >= 4);
    for (scene, inst) in instances() {
        for class in [ObjectClass::Engine, ObjectClass::Cap, ObjectClass::Funnel, ObjectClass::OilBottle] {
            assert!(inst.first_of_class(class).is_some(), "{}: no {class:?}", scene.name);
        }
        let ids: Vec<u16> = inst.objects.iter().map(|o| o.instance_id).collect();
        assert_eq!(ids, (1..=inst.objects.len() as u16).collect::<Vec<_>>());
        for o in &inst.objects {
            assert_eq!(inst.by_instance_id(o.instance_id).unwrap().name, o.name);
            assert!(o.mass_kg > 0.0);
        }
        assert!(!inst.camera_trajectory.head_poses().is_empty());
        let clutter = inst
            .objects
            .iter()
            .filter(|o| o.class == ObjectClass::Background && o.kind != ObjectKind::Table)
            .count();
        if scene.name.starts_with("cluttered") {
            assert!((6..=12).contains(&clutter), "{}: {clutter} clutter items", scene.name);
        } else {
            assert!((2..=3).contains(&clutter), "{}: {clutter} clutter items", scene.name);
        }
    }
}

#[test]
fn objects_on_the_table_rest_on_it_inside_its_top_and_do_not_overlap() {
    for (scene, inst) in instances() {
        let table = inst.object("table").unwrap();
        let top = Footprint::of_world_aabb(&table.mesh, &table.t_world_object);
        assert!((top.z.1 - 0.72).abs() < 1e-9);
        let on_table: Vec<_> = scene
            .objects
            .iter()
            .filter(|o| matches!(&o.placement, Placement::On { support, .. } if support == "table"))
            .map(|o| o.name.clone())
            .chain(
                inst.objects
                    .iter()
                    .filter(|o| o.name.starts_with("clutter") || o.name.starts_with("tool"))
                    .map(|o| o.name.clone()),
            )
            .collect();
        assert!(on_table.len() >= 5, "{}", scene.name);
        // Exact check on the posed meshes: world x-y hulls approximated by tight oriented footprints.
        let fps: Vec<(String, Footprint)> = on_table
            .iter()
            .map(|n| {
                let o = inst.object(n).unwrap();
                let yaw = o.t_world_object.rotation.euler_angles().2;
                (n.clone(), Footprint::of_yawed(&o.mesh, &o.t_world_object, yaw))
            })
            .collect();
        for (i, (a, fa)) in fps.iter().enumerate() {
            let o = inst.object(a).unwrap();
            let lowest =
                o.mesh.vertices.iter().map(|p| (o.t_world_object * p).z).fold(f64::INFINITY, f64::min);
            assert!((lowest - 0.72).abs() < 1e-9, "{}: {a} rests at {lowest}", scene.name);
            for c in fa.corners() {
                assert!(
                    (0.35..=1.15).contains(&c.x) && (-0.6..=0.6).contains(&c.y),
                    "{}: {a} overhangs",
                    scene.name
                );
            }
            for (b, fb) in &fps[i + 1..] {
                assert!(!fa.collides(fb, 0.0), "{}: {a} overlaps {b}", scene.name);
            }
        }
        // Random placements keep the margin too.
        for o in &scene.objects {
            if let Placement::On { spot: Spot::Random(_), .. } = &o.placement {
                let fo = fps.iter().find(|f| f.0 == o.name).unwrap().1;
                for (b, fb) in &fps {
                    if *b != o.name {
                        assert!(
                            !fo.collides(fb, scenes::scene::PLACEMENT_MARGIN_M * 0.99),
                            "{}: {} near {b}",
                            scene.name,
                            o.name
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn the_cap_sits_in_the_engine_port() {
    for (scene, inst) in instances() {
        let engine = inst.first_of_class(ObjectClass::Engine).unwrap();
        let cap = inst.first_of_class(ObjectClass::Cap).unwrap();
        let t_world_port = engine.t_world_object * t_engine_port();
        let t_port_cap = t_world_port.inverse() * cap.t_world_object;
        assert!(t_port_cap.translation.vector.norm() < 1e-12, "{}", scene.name);
        assert!(t_port_cap.rotation.angle() < 1e-12);
        // Every cap vertex below the rim is inside the bore and above its bottom; the port faces up.
        for p in &cap.mesh.vertices {
            let q = t_port_cap * p;
            if q.z < 0.0 {
                assert!((q.x * q.x + q.y * q.y).sqrt() < PORT_RADIUS_M && q.z >= -CAP_PLUG_LENGTH_M - 1e-12);
            }
        }
        let up = t_world_port.rotation * nalgebra::Vector3::z();
        assert!(up.z > 0.999, "{}: port not facing up", scene.name);
        let rim = t_world_port * Point3::origin();
        assert!(rim.z > 0.72, "{}", scene.name);
    }
}

#[test]
fn the_default_scene_follows_the_layout() {
    let scene = builtin("oil_change").unwrap();
    let inst = scene.instantiate(scene.seed).unwrap();
    let engine = inst.object("engine").unwrap();
    let p = engine.t_world_object.translation.vector;
    assert!((p.x - 0.70).abs() < 1e-12 && p.y.abs() < 1e-12 && (p.z - 0.72).abs() < 1e-12);
    assert!(inst.object("table").unwrap().is_static);
    assert!(!engine.is_static);
    assert_eq!(inst.robot.head_tilt, -0.6);
    assert_eq!(inst.camera_trajectory.head_poses().len(), 30);
}

#[test]
fn same_seed_same_instance_and_other_seeds_differ() {
    let scene = builtin("cluttered_2").unwrap();
    let poses = |seed| {
        let inst = scene.instantiate(seed).unwrap();
        inst.objects
            .iter()
            .map(|o| (o.name.clone(), o.kind.clone(), o.t_world_object, o.color))
            .collect::<Vec<_>>()
    };
    assert_eq!(poses(5), poses(5));
    assert_ne!(poses(5), poses(6));
}

#[test]
fn resolve_takes_builtin_names_and_paths() {
    assert_eq!(Scene::resolve("cluttered_3").unwrap().name, "cluttered_3");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/cluttered_1.toml");
    assert_eq!(Scene::resolve(path).unwrap().name, "cluttered_1");
    let err = Scene::resolve("no_such_scene").unwrap_err().to_string();
    assert!(err.contains("no_such_scene") && err.contains("oil_change"), "{err}");
    let err = Scene::resolve("/nonexistent/x.toml").unwrap_err().to_string();
    assert!(err.contains("/nonexistent/x.toml"), "{err}");
}
