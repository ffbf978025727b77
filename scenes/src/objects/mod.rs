//! The objects of the oil-change task and the clutter around them, each a procedural watertight mesh in
//! its own frame (metres; origin at the bottom centre resting on z = 0 unless the module says otherwise)
//! with its named frames.

pub mod bottle;
pub mod cap;
pub mod clutter;
pub mod engine;
pub mod funnel;
mod kind;
pub mod table;

pub use cap::{t_engine_cap_seated, CAP_GRIP_RADIUS_M, CAP_PLUG_RADIUS_M};
pub use clutter::{random_clutter, random_clutter_color};
pub use engine::{t_engine_port, EngineModel, PORT_DEPTH_M, PORT_RADIUS_M};
pub use funnel::{t_funnel_tip, FUNNEL_TIP_OUTER_RADIUS_M};
pub use kind::{ObjectKind, PhysicalProperties};
pub use table::TABLE_HEIGHT_M;
