//! Random scene layouts: a scene file drawn per sample, so placement, clutter and validation are the scene
//! loader's own (collision-free rejection sampling on the table).

use rand::Rng;
use scenes::{Scene, SceneError};
use std::f64::consts::PI;
use std::fmt::Write;

/// Which family of layouts a sample is drawn from. The two share nothing but the task objects: held-out
/// scenes use clutter kinds that training never shows and a different arrangement rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneFamily {
    /// Engine near the table centre at any yaw, funnel and bottle anywhere on the table, 2-8 clutter items
    /// drawn from boxes, cylinders, wrenches and rags.
    Train,
    /// Funnel and bottle within 0.35 m of the engine, 5-10 clutter items that are screwdrivers and hammers
    /// only (kinds absent from training).
    HeldOut,
}

impl SceneFamily {
    /// Clutter kinds (scene-file names) this family draws from.
    pub fn clutter_kinds(self) -> &'static [&'static str] {
        match self {
            SceneFamily::Train => &["box", "cylinder", "wrench", "rag"],
            SceneFamily::HeldOut => &["screwdriver", "hammer"],
        }
    }

    /// Inclusive range of the number of clutter items.
    pub fn clutter_count(self) -> (usize, usize) {
        match self {
            SceneFamily::Train => (2, 8),
            SceneFamily::HeldOut => (5, 10),
        }
    }
}

/// Table top extent usable for placement (world x, y; metres), inside the table's 0.35..1.15 x -0.6..0.6.
const TABLE_MIN: [f64; 2] = [0.38, -0.57];
const TABLE_MAX: [f64; 2] = [1.12, 0.57];

fn region(centre: [f64; 2], half: f64) -> ([f64; 2], [f64; 2]) {
    let lo = [(centre[0] - half).max(TABLE_MIN[0]), (centre[1] - half).max(TABLE_MIN[1])];
    let hi = [(centre[0] + half).min(TABLE_MAX[0]), (centre[1] + half).min(TABLE_MAX[1])];
    (lo, hi)
}

/// Draws one scene of `family`: the table, the engine with its cap (seated with probability 0.85, else lying
/// on the table), the funnel, the oil bottle and a clutter batch. Lights, the head and the arm are decided
/// later per sample, so the file keeps the loader's defaults for them.
///
/// # Errors
/// [`SceneError`] from the loader (it should not happen: the generated file is valid by construction, and a
/// placement that finds no free spot is reported as an error for the caller to redraw).
pub fn random_scene(family: SceneFamily, rng: &mut impl Rng) -> Result<Scene, SceneError> {
    let mut s = String::new();
    let engine_xy = [rng.random_range(0.58..0.84), rng.random_range(-0.22..0.22)];
    let engine_yaw = rng.random_range(-PI..PI);
    // `write!` into a String cannot fail.
    let _ = writeln!(s, "name = \"dataset_{family:?}\"\n");
    let _ =
        writeln!(s, "[[objects]]\nname = \"table\"\nkind = \"table\"\npose = {{ xyz = [0.75, 0.0, 0.0] }}\n");
    let _ = writeln!(
        s,
        "[[objects]]\nname = \"engine\"\nkind = \"engine\"\non = \"table\"\nat = {{ xy = [{:.4}, {:.4}], yaw = {:.4} }}\n",
        engine_xy[0], engine_xy[1], engine_yaw
    );
    let (lo_all, hi_all) = (TABLE_MIN, TABLE_MAX);
    let (lo_near, hi_near) = region(engine_xy, 0.35);
    let (lo, hi) = match family {
        SceneFamily::Train => (lo_all, hi_all),
        SceneFamily::HeldOut => (lo_near, hi_near),
    };
    if rng.random_bool(0.85) {
        let _ = writeln!(s, "[[objects]]\nname = \"cap\"\nkind = \"cap\"\nseated_in = \"engine\"\n");
    } else {
        random_object(&mut s, "cap", "cap", lo_all, hi_all);
    }
    random_object(&mut s, "funnel", "funnel", lo, hi);
    random_object(&mut s, "oil_bottle", "oil_bottle", lo, hi);
    let (cmin, cmax) = family.clutter_count();
    let kinds: Vec<String> = family.clutter_kinds().iter().map(|k| format!("\"{k}\"")).collect();
    let _ = writeln!(
        s,
        "[[clutter]]\non = \"table\"\ncount = [{cmin}, {cmax}]\nregion_min = [{:.3}, {:.3}]\nregion_max = [{:.3}, {:.3}]\nkinds = [{}]\n",
        TABLE_MIN[0],
        TABLE_MIN[1],
        TABLE_MAX[0],
        TABLE_MAX[1],
        kinds.join(", ")
    );
    Scene::from_toml_str(&s, "<dataset scene>")
}

fn random_object(s: &mut String, name: &str, kind: &str, lo: [f64; 2], hi: [f64; 2]) {
    let _ = writeln!(
        s,
        "[[objects]]\nname = \"{name}\"\nkind = \"{kind}\"\non = \"table\"\nrandom = {{ region_min = [{:.4}, {:.4}], region_max = [{:.4}, {:.4}], yaw = true, tries = 300 }}\n",
        lo[0], lo[1], hi[0], hi[1]
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn both_families_load_and_use_their_own_clutter() {
        for family in [SceneFamily::Train, SceneFamily::HeldOut] {
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let scene = random_scene(family, &mut rng).expect("generated scene is valid");
            let inst = scene.instantiate(5).expect("places");
            assert!(inst.object("engine").is_some() && inst.object("funnel").is_some());
            let clutter: Vec<_> = inst.objects.iter().filter(|o| o.name.starts_with("clutter")).collect();
            let (lo, hi) = family.clutter_count();
            assert!(clutter.len() >= lo && clutter.len() <= hi);
            for o in clutter {
                assert!(family.clutter_kinds().contains(&o.kind.name()), "{} in {family:?}", o.kind.name());
            }
        }
    }
}
