//! The simulator's model of the robot's base: how its velocities follow its commands.

use rpl_core::kinematics::{self, Acceleration};

/// The robot's base in the simulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
pub enum BaseModel {
    /// Velocities change at once (the paper's kinematics, Eqs. 1-4).
    #[default]
    Ideal,
    /// Within the Kobuki's acceleration limits (`rpl_core::kinematics::KOBUKI_ACCELERATION`), as the emulated
    /// and the real base (a research option).
    Kobuki,
}

impl BaseModel {
    /// The limits the robot's velocities follow its commands within; None: they change at once.
    pub fn acceleration(self) -> Option<Acceleration> {
        match self {
            BaseModel::Ideal => None,
            BaseModel::Kobuki => Some(kinematics::KOBUKI_ACCELERATION),
        }
    }
}
