//! What an episode flies: the simulated drone in this process, or a vehicle
//! over MAVLink watched by the simulator ([`crate::vehicle_link::MavlinkDrone`]).

use doorstep_core::{Pose, Sensors, Vec3, Vehicle};
use doorstep_sim::flight::{Collision, GroundTruthFrames, SimDrone, TrajectorySample};
use doorstep_sim::render::Renderer;
use std::sync::Arc;

/// What the episode loop flies: the simulated drone in this process, or a
/// vehicle over MAVLink watched by the simulator ([`crate::vehicle_link::MavlinkDrone`]). Both
/// give the autonomy the same sensors, and the scoring the same record.
pub trait FlownDrone: Sensors + Vehicle {
    /// Episode time (s).
    fn time_s(&self) -> f64;
    /// Advances one control step; an error ends the episode (a lost link).
    fn advance(&mut self) -> Result<(), String>;
    /// The true pose (scoring, pictures and the oracle method only).
    fn true_pose(&self) -> Pose;
    /// The first collision, if any.
    fn collision(&self) -> Option<Collision>;
    /// Where and when the package was released.
    fn release(&self) -> Option<(f64, Vec3)>;
    /// Smallest clearance on the way (m).
    fn min_clearance_m(&self) -> f32;
    /// True distance flown (m).
    fn path_length_m(&self) -> f32;
    /// The true and estimated trajectory.
    fn trajectory(&self) -> &[TrajectorySample];
    /// Ground truth of recent captures, for oracles.
    fn ground_truth(&self) -> GroundTruthFrames;
    /// Changes the world under the drone.
    fn set_renderer(&mut self, renderer: Arc<Renderer>) -> Result<(), String>;
}

impl FlownDrone for SimDrone {
    fn time_s(&self) -> f64 {
        SimDrone::time_s(self)
    }
    fn advance(&mut self) -> Result<(), String> {
        self.step();
        Ok(())
    }
    fn true_pose(&self) -> Pose {
        SimDrone::true_pose(self)
    }
    fn collision(&self) -> Option<Collision> {
        SimDrone::collision(self)
    }
    fn release(&self) -> Option<(f64, Vec3)> {
        SimDrone::release(self)
    }
    fn min_clearance_m(&self) -> f32 {
        SimDrone::min_clearance_m(self)
    }
    fn path_length_m(&self) -> f32 {
        SimDrone::path_length_m(self)
    }
    fn trajectory(&self) -> &[TrajectorySample] {
        SimDrone::trajectory(self)
    }
    fn ground_truth(&self) -> GroundTruthFrames {
        SimDrone::ground_truth(self)
    }
    fn set_renderer(&mut self, renderer: Arc<Renderer>) -> Result<(), String> {
        SimDrone::set_renderer(self, renderer);
        Ok(())
    }
}
