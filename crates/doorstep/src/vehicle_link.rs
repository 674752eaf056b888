//! The simulator on both ends of a MAVLink link.
//!
//! * [`SimPlant`]: the simulated drone behind `doorstep-mavlink`'s
//!   autopilot-side endpoint (`doorstep sim-vehicle`).
//! * [`MavlinkDrone`]: what `deliver --vehicle mavlink:...` flies: a
//!   [`MavlinkVehicle`] for commands, odometry and range, and a [`Witness`] of
//!   the same scene that renders the cameras at the true pose the endpoint
//!   reports on its simulation-only SIM_STATE, and scores the run. The
//!   mission sees the cameras and the telemetry, never SIM_STATE.

use crate::episode::FlownDrone;
use anyhow::{Context, Result, bail};
use doorstep_core::{
    CameraFrame, Command, Odometry, Pose, RangeReading, SensorError, Sensors, StereoFrame, Vec3,
    Vehicle, VehicleError,
};
use doorstep_mavlink::common::MavLandedState;
use doorstep_mavlink::{CompanionConfig, MavlinkVehicle, Pacing, Plant, TrueState};
use doorstep_sim::flight::{
    Collision, FlightConfig, GroundTruthFrames, RANGE_MAX_M, SimDrone, TrajectorySample,
};
use doorstep_sim::render::Renderer;
use doorstep_sim::witness::{TruthSample, Witness};
use std::sync::Arc;

/// Which vehicle `deliver` flies.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum VehicleChoice {
    /// The simulator in this process (the default; bit-for-bit reproducible).
    #[default]
    Sim,
    /// An autopilot over MAVLink at this address (`udp:HOST:PORT`).
    Mavlink {
        /// The autopilot's address.
        address: String,
        /// Lockstep or real time (must match the other end).
        pacing: Pacing,
    },
}

impl VehicleChoice {
    /// Reads `sim` or `mavlink:udp:HOST:PORT`.
    pub fn parse(text: &str, pacing: Pacing) -> Result<Self, String> {
        let t = text.trim();
        if t == "sim" {
            return Ok(VehicleChoice::Sim);
        }
        match t.strip_prefix("mavlink:") {
            Some(address) if !address.is_empty() => {
                doorstep_mavlink::link::parse_udp_address(address).map_err(|e| e.to_string())?;
                Ok(VehicleChoice::Mavlink {
                    address: address.to_string(),
                    pacing,
                })
            }
            _ => Err(format!(
                "unknown vehicle `{t}`: use `sim` or `mavlink:udp:HOST:PORT` (e.g. mavlink:udp:127.0.0.1:14540)"
            )),
        }
    }
}

/// The simulated drone as the endpoint's [`Plant`].
pub struct SimPlant(pub SimDrone);

impl Plant for SimPlant {
    fn dt_s(&self) -> f32 {
        self.0.config().dt_s
    }

    fn step(&mut self) {
        self.0.step();
    }

    fn command(&mut self, cmd: &Command) -> Result<(), VehicleError> {
        self.0.send(cmd)
    }

    fn odometry(&self) -> Odometry {
        Sensors::odometry(&self.0)
    }

    fn range_m(&mut self) -> Option<f32> {
        self.0.range_down().ok().map(|r| r.distance_m)
    }

    fn range_max_m(&self) -> f32 {
        RANGE_MAX_M
    }

    fn true_state(&self) -> TrueState {
        TrueState {
            pose: self.0.true_pose(),
            velocity: self.0.true_velocity(),
        }
    }

    fn landed(&self) -> bool {
        self.0.landed()
    }
}

/// A vehicle over MAVLink with the simulator's cameras and score.
pub struct MavlinkDrone {
    vehicle: MavlinkVehicle,
    witness: Witness,
    truth: TrueState,
}

impl MavlinkDrone {
    /// Connects to the endpoint at `address`, takes control (setpoint
    /// stream, offboard, arm), and watches the drone in `renderer`'s world.
    pub fn connect(
        address: &str,
        pacing: Pacing,
        renderer: Arc<Renderer>,
        flight: FlightConfig,
    ) -> Result<Self> {
        let config = CompanionConfig {
            pacing,
            dt_s: flight.dt_s,
            ..CompanionConfig::default()
        };
        let mut vehicle = MavlinkVehicle::connect(address, config)
            .with_context(|| format!("connecting to the vehicle at {address}"))?;
        vehicle
            .take_control()
            .context("taking control of the vehicle (offboard, arm)")?;
        let Some(truth) = vehicle.simulation_truth() else {
            bail!(
                "the vehicle at {address} sends no SIM_STATE: the cameras render in this process \
                 at the simulator's true pose, so `deliver --vehicle mavlink:...` flies \
                 `doorstep sim-vehicle` only (camera streams from a real vehicle are not supported yet)"
            );
        };
        let mut drone = Self {
            vehicle,
            witness: Witness::new(renderer, flight),
            truth,
        };
        drone.observe();
        Ok(drone)
    }

    fn observe(&mut self) {
        let landed_state = self.vehicle.landed_state();
        let sample = TruthSample {
            time_s: self.vehicle.time_s(),
            pose: self.truth.pose,
            p_est: self.vehicle.odometry().pose.position,
            landing: matches!(
                landed_state,
                Some(MavLandedState::MAV_LANDED_STATE_LANDING)
                    | Some(MavLandedState::MAV_LANDED_STATE_ON_GROUND)
            ),
            landed: landed_state == Some(MavLandedState::MAV_LANDED_STATE_ON_GROUND),
        };
        self.witness.observe(&sample);
    }

    fn camera_check(&self, sensor: &'static str) -> Result<(), SensorError> {
        match self.vehicle.lost() {
            Some(why) => Err(SensorError::Failed {
                sensor,
                reason: format!("MAVLink link lost: {why}"),
            }),
            None => Ok(()),
        }
    }
}

impl Sensors for MavlinkDrone {
    fn odometry(&self) -> Odometry {
        self.vehicle.odometry()
    }

    fn capture_down(&mut self) -> Result<CameraFrame, SensorError> {
        self.camera_check("down camera")?;
        let est = self.vehicle.odometry();
        Ok(self
            .witness
            .capture_down(self.vehicle.time_s(), self.truth.pose, est.pose))
    }

    fn range_down(&mut self) -> Result<RangeReading, SensorError> {
        self.vehicle.range_down()
    }

    fn capture_front_stereo(&mut self) -> Result<StereoFrame, SensorError> {
        self.camera_check("front stereo camera")?;
        let est = self.vehicle.odometry();
        self.witness
            .capture_front_stereo(self.vehicle.time_s(), self.truth.pose, est.pose)
    }
}

impl Vehicle for MavlinkDrone {
    fn send(&mut self, cmd: &Command) -> Result<(), VehicleError> {
        if self.witness.collision().is_some() {
            return Err(VehicleError::Rejected("the vehicle has crashed".into()));
        }
        self.vehicle.send(cmd)?;
        if let Command::Release = cmd {
            // The autopilot opened the gripper: the package falls from where
            // the drone really is.
            self.witness
                .release(self.vehicle.time_s(), self.truth.pose)?;
        }
        Ok(())
    }
}

impl FlownDrone for MavlinkDrone {
    fn time_s(&self) -> f64 {
        self.vehicle.time_s()
    }

    fn advance(&mut self) -> Result<(), String> {
        self.vehicle.step().map_err(|e| e.to_string())?;
        if let Some(t) = self.vehicle.simulation_truth() {
            self.truth = t;
        }
        self.observe();
        Ok(())
    }

    fn true_pose(&self) -> Pose {
        self.truth.pose
    }

    fn collision(&self) -> Option<Collision> {
        self.witness.collision()
    }

    fn release(&self) -> Option<(f64, Vec3)> {
        self.witness.release_point()
    }

    fn min_clearance_m(&self) -> f32 {
        self.witness.min_clearance_m()
    }

    fn path_length_m(&self) -> f32 {
        self.witness.path_length_m()
    }

    fn trajectory(&self) -> &[TrajectorySample] {
        self.witness.trajectory()
    }

    fn ground_truth(&self) -> GroundTruthFrames {
        self.witness.ground_truth()
    }

    fn set_renderer(&mut self, _renderer: Arc<Renderer>) -> Result<(), String> {
        Err(
            "an obstacle put down after the photo needs the simulator in this process: \
             fly it with --vehicle sim"
                .into(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_choices() {
        assert_eq!(
            VehicleChoice::parse("sim", Pacing::Lockstep),
            Ok(VehicleChoice::Sim)
        );
        assert_eq!(
            VehicleChoice::parse("mavlink:udp:127.0.0.1:14540", Pacing::RealTime),
            Ok(VehicleChoice::Mavlink {
                address: "udp:127.0.0.1:14540".into(),
                pacing: Pacing::RealTime
            })
        );
        let e = VehicleChoice::parse("px4", Pacing::Lockstep).unwrap_err();
        assert!(e.contains("mavlink:udp:HOST:PORT"), "{e}");
        assert!(VehicleChoice::parse("mavlink:", Pacing::Lockstep).is_err());
        assert!(VehicleChoice::parse("mavlink:udp:nohost", Pacing::Lockstep).is_err());
    }
}
