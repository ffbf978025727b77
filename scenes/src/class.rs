//! Semantic classes: the label ids written into label images and carried by fused surfels.

use serde::{Deserialize, Serialize};

/// The semantic class of an object. The numeric value is the label id in label images (`label.png`).
/// Clutter, the table and the room are `Background`: the segmenter must not confuse them with the task objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum ObjectClass {
    /// Table, clutter, floor: anything that is not a task object or the robot.
    Background = 0,
    /// The motorcycle engine block.
    Engine = 1,
    /// The funnel.
    Funnel = 2,
    /// The oil bottle.
    OilBottle = 3,
    /// The oil-filler cap.
    Cap = 4,
    /// The robot's own links (arm, gripper, torso).
    Robot = 5,
}

impl ObjectClass {
    /// Every class, in label-id order.
    pub const ALL: [ObjectClass; 6] = [
        ObjectClass::Background,
        ObjectClass::Engine,
        ObjectClass::Funnel,
        ObjectClass::OilBottle,
        ObjectClass::Cap,
        ObjectClass::Robot,
    ];

    /// The label id.
    pub fn id(self) -> u8 {
        self as u8
    }

    /// The class for a label id, `None` when the id is unknown.
    pub fn from_id(id: u8) -> Option<ObjectClass> {
        Self::ALL.get(id as usize).copied()
    }

    /// Lower-case name, as used in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            ObjectClass::Background => "background",
            ObjectClass::Engine => "engine",
            ObjectClass::Funnel => "funnel",
            ObjectClass::OilBottle => "oil_bottle",
            ObjectClass::Cap => "cap",
            ObjectClass::Robot => "robot",
        }
    }
}
