//! `doorstep sim-vehicle`: the simulator's drone behind a PX4-like MAVLink
//! endpoint, for `deliver --vehicle mavlink:...` or any ground station.

use super::world::{PacingArg, WorldArgs};
use anyhow::{Context, Result};
use clap::Args;
use doorstep::episode::episode_drone;
use doorstep::vehicle_link::SimPlant;
use doorstep_mavlink::{FailsafeAction, ServerConfig, SimVehicleServer};
use std::time::Duration;

/// Arguments of `doorstep sim-vehicle`.
#[derive(Args, Debug)]
pub struct SimVehicleArgs {
    /// Where to listen: `udp:HOST:PORT` (PX4 SITL's offboard port is 14540).
    #[arg(long, default_value = "udp:127.0.0.1:14540")]
    pub listen: String,
    /// The scene, the start and the flight's errors: give the same flags to
    /// `deliver --vehicle mavlink:...`.
    #[command(flatten)]
    pub world: WorldArgs,
    /// `lockstep` (one step per setpoint received; reproducible) or
    /// `real-time`; the same as `deliver --pacing`.
    #[arg(long, value_enum, default_value_t = PacingArg::Lockstep)]
    pub pacing: PacingArg,
    /// COM_OF_LOSS_T: seconds without setpoints before offboard is lost.
    #[arg(long, default_value_t = 1.0)]
    pub offboard_loss_s: f32,
    /// COM_OBL_RC_ACT: what the vehicle does when offboard is lost.
    #[arg(long, value_enum, default_value_t = FailsafeArg::Hold)]
    pub failsafe: FailsafeArg,
    /// Exit after this many seconds without a setpoint once a companion has
    /// flown (0: serve until killed).
    #[arg(long, default_value_t = 0.0)]
    pub idle_exit_s: f64,
}

/// `--failsafe`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FailsafeArg {
    /// Hold position (COM_OBL_RC_ACT = 5).
    Hold,
    /// Land (COM_OBL_RC_ACT = 4).
    Land,
}

/// Runs `doorstep sim-vehicle`.
pub fn run(args: &SimVehicleArgs) -> Result<()> {
    if !(args.offboard_loss_s.is_finite() && args.offboard_loss_s > 0.0) {
        anyhow::bail!(
            "--offboard-loss-s {}: must be a positive number of seconds (PX4's default is 1)",
            args.offboard_loss_s
        );
    }
    let world = args.world.load()?;
    let drone = episode_drone(
        &world.scene,
        &world.flight,
        world.seed,
        world.start_offset_m,
        world.start_height_m,
        world.start_yaw_rad,
    )?;
    let config = ServerConfig {
        pacing: args.pacing.into(),
        offboard_loss_s: args.offboard_loss_s,
        failsafe: match args.failsafe {
            FailsafeArg::Hold => FailsafeAction::Hold,
            FailsafeArg::Land => FailsafeAction::Land,
        },
        ..ServerConfig::default()
    };
    let mut server = SimVehicleServer::bind(&args.listen, SimPlant(drone), config)
        .with_context(|| format!("--listen {}", args.listen))?;
    eprintln!(
        "sim-vehicle: {} seed {} on {} ({:?}); waiting for a companion",
        world.label,
        world.seed,
        server.local_addr(),
        args.pacing
    );
    let mut printed = 0;
    loop {
        server.poll(Duration::from_millis(50))?;
        for line in server.log().iter().skip(printed) {
            eprintln!("sim-vehicle: {line}");
        }
        printed = server.log().len();
        let flown = server.plant().0.time_s() > 0.0;
        let idle = server
            .setpoint_age()
            .is_some_and(|age| age.as_secs_f64() > args.idle_exit_s);
        if args.idle_exit_s > 0.0 && flown && idle {
            break;
        }
    }
    let drone = &server.plant().0;
    let p = drone.true_pose().position;
    eprintln!(
        "sim-vehicle: done at t = {:.2} s, true position ({:.2}, {:.2}, {:.2}), {}",
        drone.time_s(),
        p.x,
        p.y,
        p.z,
        match drone.release() {
            Some((t, q)) => format!(
                "package released at t = {t:.2} s onto ({:.2}, {:.2})",
                q.x, q.y
            ),
            None => "package held".into(),
        }
    );
    Ok(())
}
