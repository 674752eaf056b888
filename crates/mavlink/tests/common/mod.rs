//! A point-mass plant and a server thread for the link tests.

#![allow(dead_code, missing_docs, clippy::unwrap_used, clippy::expect_used)]

use doorstep_core::{Command, Odometry, Pose, Vec3, VehicleError};
use doorstep_mavlink::{Plant, ServerConfig, SimVehicleServer, TrueState};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// A drone that flies at most 1 m/s toward its setpoint, whose estimate is
/// off by a fixed 0.5 m east (so estimate and truth can be told apart).
pub struct PointMass {
    pub time_s: f64,
    pub p: Vec3,
    pub v: Vec3,
    pub yaw: f32,
    pub cmd: Command,
    pub landed: bool,
    pub released: bool,
    pub commands: Vec<Command>,
}

pub const ESTIMATE_OFFSET: Vec3 = Vec3::new(0.5, 0.0, 0.0);
pub const DT_S: f32 = 0.05;

impl PointMass {
    pub fn at(p: Vec3) -> Self {
        Self {
            time_s: 0.0,
            p,
            v: Vec3::ZERO,
            yaw: 0.0,
            cmd: Command::Hover,
            landed: false,
            released: false,
            commands: Vec::new(),
        }
    }
}

impl Plant for PointMass {
    fn dt_s(&self) -> f32 {
        DT_S
    }

    fn step(&mut self) {
        self.time_s += f64::from(DT_S);
        if self.landed {
            return;
        }
        self.v = match self.cmd {
            Command::Position { p_world, yaw } => {
                self.yaw = yaw;
                ((p_world - ESTIMATE_OFFSET) - self.p).clamp_length_max(1.0)
            }
            Command::Velocity { v_world, yaw_rate } => {
                self.yaw += yaw_rate * DT_S;
                v_world
            }
            Command::Hover | Command::Release => Vec3::ZERO,
            Command::Land => Vec3::new(0.0, 0.0, -1.0),
        };
        self.p += self.v * DT_S;
        if self.p.z <= 0.0 {
            self.p.z = 0.0;
            self.landed = true;
        }
    }

    fn command(&mut self, cmd: &Command) -> Result<(), VehicleError> {
        if let Command::Release = cmd {
            if self.released {
                return Err(VehicleError::Rejected("already released".into()));
            }
            self.released = true;
        }
        self.commands.push(*cmd);
        self.cmd = *cmd;
        Ok(())
    }

    fn odometry(&self) -> Odometry {
        Odometry {
            stamp_s: self.time_s,
            pose: Pose::new(self.p + ESTIMATE_OFFSET, self.yaw),
            velocity: self.v,
        }
    }

    fn range_m(&mut self) -> Option<f32> {
        (self.p.z < 100.0).then_some(self.p.z)
    }

    fn range_max_m(&self) -> f32 {
        100.0
    }

    fn true_state(&self) -> TrueState {
        TrueState {
            pose: Pose::new(self.p, self.yaw),
            velocity: self.v,
        }
    }

    fn landed(&self) -> bool {
        self.landed
    }
}

/// A server on an ephemeral port, served on its own thread until stopped.
pub struct ServerThread {
    pub address: String,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<SimVehicleServer<PointMass>>>,
}

impl ServerThread {
    pub fn start(plant: PointMass, config: ServerConfig) -> Self {
        let mut server = SimVehicleServer::bind("udp:127.0.0.1:0", plant, config)
            .expect("binds an ephemeral port");
        let address = format!("udp:{}", server.local_addr());
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handle = std::thread::spawn(move || {
            server.run(&flag).expect("the server runs");
            server
        });
        Self {
            address,
            stop,
            handle: Some(handle),
        }
    }

    /// Stops the server (its socket closes: the link is cut) and gives it back.
    pub fn stop(mut self) -> SimVehicleServer<PointMass> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .take()
            .expect("started")
            .join()
            .expect("the server thread does not panic")
    }
}

impl Drop for ServerThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
