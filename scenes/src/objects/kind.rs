//! Object kinds: what a scene file's `kind = "..."` names, with each kind's mesh, class, physical defaults
//! and colour.

use super::{bottle, cap, clutter, engine, funnel, table};
use crate::{ObjectClass, TriMesh};
use serde::{Deserialize, Serialize};

/// Every object the scenes know, with its shape parameters (metres). Serialised with an internal `kind`
/// tag in snake_case, e.g. `{"kind": "box", "size": [0.1, 0.1, 0.05]}` or `{"kind": "engine"}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObjectKind {
    /// The motorcycle engine block with the oil fill port ([`engine`]).
    Engine,
    /// The oil-filler cap ([`cap`]).
    Cap,
    /// The funnel ([`funnel`]).
    Funnel,
    /// The 1-litre oil bottle ([`bottle`]).
    OilBottle,
    /// The work table ([`table`]).
    Table,
    /// A box of edge lengths `size` (x, y, z), metres.
    Box {
        /// Edge lengths (x, y, z), metres.
        size: [f64; 3],
    },
    /// An upright cylinder, metres.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Height, metres.
        height: f64,
    },
    /// A flat wrench of overall `length`, metres.
    Wrench {
        /// Overall length, metres.
        length: f64,
    },
    /// A screwdriver of overall `length`, metres.
    Screwdriver {
        /// Overall length, metres.
        length: f64,
    },
    /// A hammer of overall `length`, metres.
    Hammer {
        /// Overall length, metres.
        length: f64,
    },
    /// A crumpled rag about `size` metres across; `seed` shapes its lumps.
    Rag {
        /// Approximate size across, metres.
        size: f64,
        /// Shape seed.
        seed: u64,
    },
}

/// Physical properties for simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicalProperties {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Coulomb friction coefficient (dimensionless).
    pub friction: f64,
    /// Coefficient of restitution, 0..1.
    pub restitution: f64,
}

impl ObjectKind {
    /// Every kind name accepted in scene files.
    pub const NAMES: [&'static str; 11] = [
        "engine",
        "cap",
        "funnel",
        "oil_bottle",
        "table",
        "box",
        "cylinder",
        "wrench",
        "screwdriver",
        "hammer",
        "rag",
    ];

    /// The scene-file name of this kind (snake_case).
    pub fn name(&self) -> &'static str {
        match self {
            ObjectKind::Engine => "engine",
            ObjectKind::Cap => "cap",
            ObjectKind::Funnel => "funnel",
            ObjectKind::OilBottle => "oil_bottle",
            ObjectKind::Table => "table",
            ObjectKind::Box { .. } => "box",
            ObjectKind::Cylinder { .. } => "cylinder",
            ObjectKind::Wrench { .. } => "wrench",
            ObjectKind::Screwdriver { .. } => "screwdriver",
            ObjectKind::Hammer { .. } => "hammer",
            ObjectKind::Rag { .. } => "rag",
        }
    }

    /// The kind named `name` with default parameters (box 0.1 m cube, cylinder r 0.03 m h 0.1 m, wrench and
    /// screwdriver 0.2 m, hammer 0.3 m, rag 0.12 m seed 0); `None` for an unknown name.
    pub fn with_defaults(name: &str) -> Option<ObjectKind> {
        Some(match name {
            "engine" => ObjectKind::Engine,
            "cap" => ObjectKind::Cap,
            "funnel" => ObjectKind::Funnel,
            "oil_bottle" => ObjectKind::OilBottle,
            "table" => ObjectKind::Table,
            "box" => ObjectKind::Box { size: [0.1, 0.1, 0.1] },
            "cylinder" => ObjectKind::Cylinder { radius: 0.03, height: 0.1 },
            "wrench" => ObjectKind::Wrench { length: 0.2 },
            "screwdriver" => ObjectKind::Screwdriver { length: 0.2 },
            "hammer" => ObjectKind::Hammer { length: 0.3 },
            "rag" => ObjectKind::Rag { size: 0.12, seed: 0 },
            _ => return None,
        })
    }

    /// The mesh in the object's own frame (see each object module for its frame), metres, watertight.
    pub fn mesh(&self) -> TriMesh {
        match *self {
            ObjectKind::Engine => engine::engine_mesh(),
            ObjectKind::Cap => cap::cap_mesh(),
            ObjectKind::Funnel => funnel::funnel_mesh(),
            ObjectKind::OilBottle => bottle::bottle_mesh(),
            ObjectKind::Table => table::table_mesh(),
            ObjectKind::Box { size } => clutter::box_mesh(size),
            ObjectKind::Cylinder { radius, height } => clutter::cylinder_mesh(radius, height),
            ObjectKind::Wrench { length } => clutter::wrench_mesh(length),
            ObjectKind::Screwdriver { length } => clutter::screwdriver_mesh(length),
            ObjectKind::Hammer { length } => clutter::hammer_mesh(length),
            ObjectKind::Rag { size, seed } => clutter::rag_mesh(size, seed),
        }
    }

    /// Pieces for physics in the object frame: closed meshes whose convex hulls together approximate the
    /// solid. The engine keeps its fill port open, the cap is plug + grip, the funnel a stack of frusta;
    /// assembled objects give one piece per shell; the rest is one piece (the mesh itself).
    pub fn collision_parts(&self) -> Vec<TriMesh> {
        match self {
            ObjectKind::Engine => engine::engine_collision_parts(),
            ObjectKind::Cap => cap::cap_collision_parts(),
            ObjectKind::Funnel => funnel::funnel_collision_parts(),
            ObjectKind::Table | ObjectKind::Hammer { .. } => {
                let mesh = self.mesh();
                mesh.shells().iter().map(|s| mesh.submesh(s)).collect()
            }
            _ => vec![self.mesh()],
        }
    }

    /// The semantic class: the four task objects have their own; the table and clutter are background.
    pub fn class(&self) -> ObjectClass {
        match self {
            ObjectKind::Engine => ObjectClass::Engine,
            ObjectKind::Cap => ObjectClass::Cap,
            ObjectKind::Funnel => ObjectClass::Funnel,
            ObjectKind::OilBottle => ObjectClass::OilBottle,
            _ => ObjectClass::Background,
        }
    }

    /// Default mass, friction and restitution. Task objects have measured-looking fixed masses (the engine
    /// as a 25 kg mock-up block, the full 1 L bottle 0.95 kg); clutter masses follow from mesh volume and a
    /// material density (cardboard-and-contents boxes 250 kg/m³, cans 600, steel wrench 7850, screwdriver
    /// 1500 on average, hammer about 0.6 kg, rag 0.05 kg).
    pub fn default_physics(&self) -> PhysicalProperties {
        let p = |mass_kg: f64, friction: f64, restitution: f64| PhysicalProperties {
            mass_kg,
            friction,
            restitution,
        };
        let by_density = |density: f64| (self.mesh().signed_volume() * density).max(0.01);
        match self {
            ObjectKind::Engine => p(25.0, 0.6, 0.05),
            ObjectKind::Cap => p(0.03, 0.8, 0.1),
            ObjectKind::Funnel => p(0.10, 0.5, 0.2),
            ObjectKind::OilBottle => p(0.95, 0.5, 0.1),
            ObjectKind::Table => p(25.0, 0.5, 0.05),
            ObjectKind::Box { .. } => p(by_density(250.0), 0.6, 0.1),
            ObjectKind::Cylinder { .. } => p(by_density(600.0), 0.5, 0.15),
            ObjectKind::Wrench { .. } => p(by_density(7850.0), 0.4, 0.2),
            ObjectKind::Screwdriver { .. } => p(by_density(1500.0), 0.5, 0.2),
            ObjectKind::Hammer { .. } => p(0.6, 0.5, 0.15),
            ObjectKind::Rag { .. } => p(0.05, 0.9, 0.0),
        }
    }

    /// Default albedo, linear RGB in 0..1.
    pub fn default_color(&self) -> [f32; 3] {
        match self {
            ObjectKind::Engine => [0.42, 0.43, 0.45], // cast aluminium
            ObjectKind::Cap => [0.08, 0.08, 0.09],    // black plastic
            ObjectKind::Funnel => [0.92, 0.72, 0.12], // yellow plastic
            ObjectKind::OilBottle => [0.10, 0.45, 0.20],
            ObjectKind::Table => [0.55, 0.40, 0.26],      // wood
            ObjectKind::Box { .. } => [0.62, 0.48, 0.32], // cardboard
            ObjectKind::Cylinder { .. } => [0.70, 0.15, 0.12],
            ObjectKind::Wrench { .. } => [0.70, 0.71, 0.73],
            ObjectKind::Screwdriver { .. } => [0.80, 0.20, 0.15],
            ObjectKind::Hammer { .. } => [0.35, 0.30, 0.28],
            ObjectKind::Rag { .. } => [0.30, 0.35, 0.60],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_has_a_watertight_positive_volume_mesh() {
        for name in ObjectKind::NAMES {
            let kind = ObjectKind::with_defaults(name).unwrap();
            assert_eq!(kind.name(), name);
            let mesh = kind.mesh();
            assert!(mesh.is_watertight(), "{name}");
            assert!(mesh.signed_volume() > 0.0, "{name}");
            for part in kind.collision_parts() {
                assert!(part.is_watertight() && part.signed_volume() > 0.0, "{name}");
            }
            let p = kind.default_physics();
            assert!(p.mass_kg > 0.0 && p.friction > 0.0 && (0.0..=1.0).contains(&p.restitution), "{name}");
        }
        assert!(ObjectKind::with_defaults("sofa").is_none());
    }

    #[test]
    fn classes_and_serde_names() {
        assert_eq!(ObjectKind::Cap.class(), ObjectClass::Cap);
        assert_eq!(ObjectKind::OilBottle.class(), ObjectClass::OilBottle);
        assert_eq!(ObjectKind::Table.class(), ObjectClass::Background);
        let json = serde_json::to_string(&ObjectKind::Box { size: [0.1, 0.2, 0.3] }).unwrap();
        assert_eq!(json, r#"{"kind":"box","size":[0.1,0.2,0.3]}"#);
        assert_eq!(serde_json::to_string(&ObjectKind::OilBottle).unwrap(), r#"{"kind":"oil_bottle"}"#);
    }
}
