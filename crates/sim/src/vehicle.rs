//! A multirotor model: what the drone *does* when it is told something.
//!
//! The model is a point mass with a velocity controller, the way a PX4-class
//! autopilot behaves from the outside:
//! * velocity setpoints are clamped to the speed limit (0.5 m/s by default, as in
//!   the paper's experiments) and tracked with a bounded acceleration;
//! * position setpoints are turned into velocity setpoints by a proportional
//!   law that also respects the stopping distance `v^2 / 2a`, so the drone
//!   arrives without overshoot;
//! * yaw follows its setpoint at a bounded rate.
//!
//! Setpoints are in the vehicle's *estimated* frame: the controller closes its
//! loop on the odometry estimate, so when the estimate drifts the true vehicle
//! drifts with it. That is how GPS and wind errors reach the ground in reality,
//! and why the paper keeps 2.5 m of clearance.

use doorstep_core::{Command, Pose, Vec3};
use serde::{Deserialize, Serialize};

/// Limits and gains of the simulated multirotor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct VehicleConfig {
    /// Maximum speed (3D norm), m/s. Paper: 0.5 m/s.
    pub max_speed_mps: f32,
    /// Maximum acceleration, m/s^2.
    pub max_accel_mps2: f32,
    /// Maximum yaw rate, rad/s.
    pub max_yaw_rate_rps: f32,
    /// Position controller gain (1/s).
    pub position_gain: f32,
    /// Descent speed while landing, m/s (the last metres are flown slowly).
    pub land_speed_mps: f32,
    /// Radius of the sphere that must not touch anything, m.
    pub radius_m: f32,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: 0.5,
            max_accel_mps2: 1.0,
            max_yaw_rate_rps: 45f32.to_radians(),
            position_gain: 1.2,
            land_speed_mps: 0.3,
            radius_m: 0.4,
        }
    }
}

impl VehicleConfig {
    /// Checks the limits are usable.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("max_speed_mps", self.max_speed_mps),
            ("max_accel_mps2", self.max_accel_mps2),
            ("max_yaw_rate_rps", self.max_yaw_rate_rps),
            ("position_gain", self.position_gain),
            ("land_speed_mps", self.land_speed_mps),
            ("radius_m", self.radius_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("vehicle.{name} = {v}: must be a positive number"));
            }
        }
        Ok(())
    }
}

/// The true kinematic state of the simulated vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleState {
    /// True pose.
    pub pose: Pose,
    /// True velocity, world frame.
    pub velocity: Vec3,
    /// The vehicle has touched down under a `Land` command.
    pub landed: bool,
}

/// The vehicle's flight controller and dynamics.
#[derive(Debug, Clone)]
pub struct Multirotor {
    config: VehicleConfig,
    state: VehicleState,
    command: Command,
    /// Horizontal position (estimated frame) held while landing.
    land_hold_xy: Option<(f32, f32)>,
}

impl Multirotor {
    /// A hovering vehicle at `pose`.
    pub fn new(config: VehicleConfig, pose: Pose) -> Self {
        Self {
            config,
            state: VehicleState {
                pose,
                velocity: Vec3::ZERO,
                landed: false,
            },
            command: Command::Hover,
            land_hold_xy: None,
        }
    }

    /// The limits in force.
    pub fn config(&self) -> &VehicleConfig {
        &self.config
    }

    /// The true state.
    pub fn state(&self) -> &VehicleState {
        &self.state
    }

    /// The command in force.
    pub fn command(&self) -> &Command {
        &self.command
    }

    /// Replaces the command in force.
    pub fn set_command(&mut self, cmd: Command) {
        if !matches!(cmd, Command::Land) {
            self.land_hold_xy = None;
        }
        self.command = cmd;
    }

    /// Advances the dynamics by `dt` seconds.
    ///
    /// * `estimate_error` is `p_est - p_true`: the controller sees the world
    ///   shifted by it.
    /// * `height_agl_m` is the true height of the vehicle's underside above the
    ///   surface below (for touchdown).
    /// * `disturbance_mps` is an external velocity (wind gust) the controller
    ///   does not know about; it moves the vehicle directly.
    pub fn step(
        &mut self,
        dt: f32,
        estimate_error: Vec3,
        height_agl_m: f32,
        disturbance_mps: Vec3,
    ) {
        if self.state.landed || dt.is_nan() || dt <= 0.0 {
            self.state.velocity = Vec3::ZERO;
            return;
        }
        let cfg = self.config;
        let p_est = self.state.pose.position + estimate_error;
        let (v_des, yaw_des) = match self.command {
            Command::Hover => (self.stop_velocity(), None),
            Command::Velocity { v_world, yaw_rate } => {
                let yaw = self.state.pose.yaw
                    + yaw_rate.clamp(-cfg.max_yaw_rate_rps, cfg.max_yaw_rate_rps) * dt;
                (clamp_norm(v_world, cfg.max_speed_mps), Some(yaw))
            }
            Command::Position { p_world, yaw } => {
                (self.position_velocity(p_world - p_est), Some(yaw))
            }
            Command::Land => {
                let (hx, hy) = *self.land_hold_xy.get_or_insert((p_est.x, p_est.y));
                let mut v = self.position_velocity(Vec3::new(hx - p_est.x, hy - p_est.y, 0.0));
                v.z = -cfg.land_speed_mps;
                (clamp_norm(v, cfg.max_speed_mps), None)
            }
            // Releasing does not move the vehicle: hold.
            Command::Release => (self.stop_velocity(), None),
        };

        // Bounded acceleration toward the desired velocity.
        let dv = clamp_norm(v_des - self.state.velocity, cfg.max_accel_mps2 * dt);
        self.state.velocity += dv;
        self.state.pose.position += (self.state.velocity + disturbance_mps) * dt;

        if let Some(target) = yaw_des {
            let err = wrap_angle(target - self.state.pose.yaw);
            let max_step = cfg.max_yaw_rate_rps * dt;
            self.state.pose.yaw = wrap_angle(self.state.pose.yaw + err.clamp(-max_step, max_step));
        }

        if matches!(self.command, Command::Land)
            && height_agl_m - self.state.velocity.z.abs() * dt <= 0.0
        {
            self.state.landed = true;
            self.state.velocity = Vec3::ZERO;
        }
    }

    /// Velocity that brakes to a stop.
    fn stop_velocity(&self) -> Vec3 {
        Vec3::ZERO
    }

    /// Proportional position control with a stopping-distance limit.
    fn position_velocity(&self, error: Vec3) -> Vec3 {
        let cfg = self.config;
        let d = error.length();
        if d < 1e-6 {
            return Vec3::ZERO;
        }
        // Never faster than we can stop within the remaining distance.
        let v_stop = (2.0 * cfg.max_accel_mps2 * d).sqrt();
        let speed = (cfg.position_gain * d).min(v_stop).min(cfg.max_speed_mps);
        error / d * speed
    }
}

/// Scales `v` down to at most `max` length.
pub fn clamp_norm(v: Vec3, max: f32) -> Vec3 {
    let n = v.length();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut x = a % two_pi;
    if x <= -std::f32::consts::PI {
        x += two_pi;
    } else if x > std::f32::consts::PI {
        x -= two_pi;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.05;

    fn fly(m: &mut Multirotor, seconds: f32) {
        let n = (seconds / DT).round() as usize;
        for _ in 0..n {
            let h = m.state().pose.position.z;
            m.step(DT, Vec3::ZERO, h, Vec3::ZERO);
        }
    }

    #[test]
    fn speed_never_exceeds_the_limit() {
        let mut m = Multirotor::new(
            VehicleConfig::default(),
            Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0),
        );
        m.set_command(Command::Velocity {
            v_world: Vec3::new(10.0, 10.0, -3.0),
            yaw_rate: 0.0,
        });
        for _ in 0..200 {
            m.step(DT, Vec3::ZERO, 20.0, Vec3::ZERO);
            assert!(m.state().velocity.length() <= 0.5 + 1e-5);
        }
    }

    #[test]
    fn position_setpoint_is_reached_without_overshoot() {
        let mut m = Multirotor::new(
            VehicleConfig::default(),
            Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0),
        );
        m.set_command(Command::Position {
            p_world: Vec3::new(5.0, 0.0, 20.0),
            yaw: 1.0,
        });
        let mut max_x = 0.0f32;
        for _ in 0..(30.0 / DT) as usize {
            m.step(DT, Vec3::ZERO, 20.0, Vec3::ZERO);
            max_x = max_x.max(m.state().pose.position.x);
        }
        assert!(
            (m.state().pose.position.x - 5.0).abs() < 0.02,
            "{:?}",
            m.state()
        );
        assert!(max_x < 5.05, "overshoot to {max_x}");
        assert!((m.state().pose.yaw - 1.0).abs() < 1e-3);
        // 5 m at 0.5 m/s takes at least 10 s: the clock must reflect the limit.
        let mut m2 = Multirotor::new(
            VehicleConfig::default(),
            Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0),
        );
        m2.set_command(Command::Position {
            p_world: Vec3::new(5.0, 0.0, 20.0),
            yaw: 0.0,
        });
        fly(&mut m2, 9.5);
        assert!(m2.state().pose.position.x < 4.9);
    }

    #[test]
    fn controller_tracks_the_estimate_not_the_truth() {
        // Estimate is 1 m east of the truth: holding x_est = 0 puts the truth at -1.
        let mut m = Multirotor::new(
            VehicleConfig::default(),
            Pose::new(Vec3::new(0.0, 0.0, 10.0), 0.0),
        );
        m.set_command(Command::Position {
            p_world: Vec3::new(0.0, 0.0, 10.0),
            yaw: 0.0,
        });
        for _ in 0..(20.0 / DT) as usize {
            m.step(DT, Vec3::new(1.0, 0.0, 0.0), 10.0, Vec3::ZERO);
        }
        assert!((m.state().pose.position.x + 1.0).abs() < 0.02);
    }

    #[test]
    fn landing_touches_down_and_stays() {
        let mut m = Multirotor::new(
            VehicleConfig::default(),
            Pose::new(Vec3::new(3.0, 4.0, 2.0), 0.0),
        );
        m.set_command(Command::Land);
        fly(&mut m, 15.0);
        assert!(m.state().landed);
        let p = m.state().pose.position;
        assert!(
            (p.x - 3.0).abs() < 1e-3 && (p.y - 4.0).abs() < 1e-3 && p.z.abs() < 0.05,
            "{p}"
        );
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        for k in -20..20 {
            let a = wrap_angle(k as f32 * 0.9);
            assert!(a > -std::f32::consts::PI - 1e-6 && a <= std::f32::consts::PI + 1e-6);
        }
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
    }

    #[test]
    fn bad_configs_are_named() {
        let cfg = VehicleConfig {
            max_speed_mps: -1.0,
            ..Default::default()
        };
        assert!(cfg.validate().unwrap_err().contains("max_speed_mps"));
    }
}
