//! PX4's dialect of the common messages: its flight modes in HEARTBEAT's
//! `custom_mode`, and doorstep's [`Command`]s as offboard setpoints.
//!
//! PX4 packs its mode into the 32-bit `custom_mode` as
//! `main_mode << 16 | sub_mode << 24` (PX4's `px4_custom_mode.h`), and sets
//! it with MAV_CMD_DO_SET_MODE: param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
//! param2 = main mode, param3 = sub mode.
//!
//! Setpoints are SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED with one
//! of two type masks: position + yaw ([`TYPE_MASK_POSITION_YAW`], PX4's
//! "position setpoint") or velocity + yaw rate ([`TYPE_MASK_VELOCITY_YAW_RATE`]).
//! [`Command::Hover`] is a zero velocity and zero yaw rate, which is what
//! hover means to the vehicle: stop, and keep the heading.

use crate::frames::{enu_to_ned, ned_to_enu, yaw_enu_to_ned, yaw_ned_to_enu};
use crate::frames::{yaw_rate_enu_to_ned, yaw_rate_ned_to_enu};
use doorstep_core::{Command, Vec3};
use mavlink::dialects::common::{
    MavFrame, PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};

/// PX4 main mode: position control (the pilot's "hold with sticks").
pub const MAIN_MODE_POSCTL: u8 = 3;
/// PX4 main mode: auto (takeoff, hold, land, ... as sub modes).
pub const MAIN_MODE_AUTO: u8 = 4;
/// PX4 main mode: offboard (setpoints from a companion computer).
pub const MAIN_MODE_OFFBOARD: u8 = 6;
/// PX4 auto sub mode: takeoff.
pub const AUTO_SUB_TAKEOFF: u8 = 2;
/// PX4 auto sub mode: loiter, shown as "Hold".
pub const AUTO_SUB_LOITER: u8 = 3;
/// PX4 auto sub mode: land.
pub const AUTO_SUB_LAND: u8 = 6;

/// The flight modes the bridge knows of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightMode {
    /// AUTO.LOITER: hold position.
    Hold,
    /// OFFBOARD: follow the companion's setpoints.
    Offboard,
    /// AUTO.TAKEOFF: climb to the takeoff altitude, then hold.
    Takeoff,
    /// AUTO.LAND: descend and touch down.
    Land,
    /// Any other PX4 mode, by its `custom_mode`.
    Other(u32),
}

impl FlightMode {
    /// PX4's (main mode, sub mode).
    pub fn px4_modes(self) -> (u8, u8) {
        match self {
            FlightMode::Hold => (MAIN_MODE_AUTO, AUTO_SUB_LOITER),
            FlightMode::Offboard => (MAIN_MODE_OFFBOARD, 0),
            FlightMode::Takeoff => (MAIN_MODE_AUTO, AUTO_SUB_TAKEOFF),
            FlightMode::Land => (MAIN_MODE_AUTO, AUTO_SUB_LAND),
            FlightMode::Other(c) => (((c >> 16) & 0xff) as u8, ((c >> 24) & 0xff) as u8),
        }
    }

    /// HEARTBEAT's `custom_mode` for this mode.
    pub fn custom_mode(self) -> u32 {
        match self {
            FlightMode::Other(c) => c,
            m => {
                let (main, sub) = m.px4_modes();
                (u32::from(main) << 16) | (u32::from(sub) << 24)
            }
        }
    }

    /// The mode a PX4 (main, sub) pair names.
    pub fn from_px4_modes(main: u8, sub: u8) -> Self {
        match (main, sub) {
            (MAIN_MODE_OFFBOARD, _) => FlightMode::Offboard,
            (MAIN_MODE_AUTO, AUTO_SUB_LOITER) => FlightMode::Hold,
            (MAIN_MODE_AUTO, AUTO_SUB_TAKEOFF) => FlightMode::Takeoff,
            (MAIN_MODE_AUTO, AUTO_SUB_LAND) => FlightMode::Land,
            _ => FlightMode::Other((u32::from(main) << 16) | (u32::from(sub) << 24)),
        }
    }

    /// The mode HEARTBEAT's `custom_mode` names.
    pub fn from_custom_mode(custom_mode: u32) -> Self {
        Self::from_px4_modes(
            ((custom_mode >> 16) & 0xff) as u8,
            ((custom_mode >> 24) & 0xff) as u8,
        )
    }
}

/// Ignore velocity, acceleration and yaw rate: position + yaw (0b1001_1111_1000).
pub const TYPE_MASK_POSITION_YAW: u16 = 0x09F8;
/// Ignore position, acceleration and yaw: velocity + yaw rate (0b0101_1100_0111).
pub const TYPE_MASK_VELOCITY_YAW_RATE: u16 = 0x05C7;

/// A setpoint the autopilot-side cannot fly.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetpointError {
    /// The frame is not MAV_FRAME_LOCAL_NED.
    #[error("setpoint in frame {0:?}: only MAV_FRAME_LOCAL_NED is supported")]
    Frame(MavFrame),
    /// The type mask selects something other than position+yaw or velocity+yaw rate.
    #[error(
        "setpoint type mask {0:#06x}: only position+yaw ({TYPE_MASK_POSITION_YAW:#06x}) and \
         velocity+yaw rate ({TYPE_MASK_VELOCITY_YAW_RATE:#06x}) are supported"
    )]
    TypeMask(u16),
    /// A selected field is not a finite number.
    #[error("setpoint field {0} is not a finite number")]
    NotFinite(&'static str),
}

/// The offboard setpoint for a movement command; `None` for the commands
/// that are not setpoints (land, release).
pub fn setpoint_for(
    cmd: &Command,
    time_boot_ms: u32,
    target_system: u8,
    target_component: u8,
) -> Option<SET_POSITION_TARGET_LOCAL_NED_DATA> {
    let base = SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        target_system,
        target_component,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..SET_POSITION_TARGET_LOCAL_NED_DATA::default()
    };
    match *cmd {
        Command::Position { p_world, yaw } => {
            let p = enu_to_ned(p_world);
            Some(SET_POSITION_TARGET_LOCAL_NED_DATA {
                type_mask: PositionTargetTypemask::from_bits_truncate(TYPE_MASK_POSITION_YAW),
                x: p.x,
                y: p.y,
                z: p.z,
                yaw: yaw_enu_to_ned(yaw),
                ..base
            })
        }
        Command::Velocity { v_world, yaw_rate } => Some(velocity_setpoint(base, v_world, yaw_rate)),
        Command::Hover => Some(velocity_setpoint(base, Vec3::ZERO, 0.0)),
        Command::Land | Command::Release => None,
    }
}

fn velocity_setpoint(
    base: SET_POSITION_TARGET_LOCAL_NED_DATA,
    v_world: Vec3,
    yaw_rate: f32,
) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
    let v = enu_to_ned(v_world);
    SET_POSITION_TARGET_LOCAL_NED_DATA {
        type_mask: PositionTargetTypemask::from_bits_truncate(TYPE_MASK_VELOCITY_YAW_RATE),
        vx: v.x,
        vy: v.y,
        vz: v.z,
        yaw_rate: yaw_rate_enu_to_ned(yaw_rate),
        ..base
    }
}

/// The command an offboard setpoint asks for, in doorstep's ENU world.
pub fn command_from_setpoint(
    sp: &SET_POSITION_TARGET_LOCAL_NED_DATA,
) -> Result<Command, SetpointError> {
    if sp.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED {
        return Err(SetpointError::Frame(sp.coordinate_frame));
    }
    let finite = |name: &'static str, v: f32| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(SetpointError::NotFinite(name))
        }
    };
    match sp.type_mask.bits() {
        TYPE_MASK_POSITION_YAW => {
            let p = Vec3::new(finite("x", sp.x)?, finite("y", sp.y)?, finite("z", sp.z)?);
            Ok(Command::Position {
                p_world: ned_to_enu(p),
                yaw: yaw_ned_to_enu(finite("yaw", sp.yaw)?),
            })
        }
        TYPE_MASK_VELOCITY_YAW_RATE => {
            let v = Vec3::new(
                finite("vx", sp.vx)?,
                finite("vy", sp.vy)?,
                finite("vz", sp.vz)?,
            );
            Ok(Command::Velocity {
                v_world: ned_to_enu(v),
                yaw_rate: yaw_rate_ned_to_enu(finite("yaw_rate", sp.yaw_rate)?),
            })
        }
        other => Err(SetpointError::TypeMask(other)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_mode_encoding_matches_px4() {
        // PX4 OFFBOARD: main mode 6 in bits 16..24.
        assert_eq!(FlightMode::Offboard.custom_mode(), 6 << 16);
        assert_eq!(FlightMode::Hold.custom_mode(), (4 << 16) | (3 << 24));
        assert_eq!(FlightMode::Land.custom_mode(), (4 << 16) | (6 << 24));
        for m in [
            FlightMode::Hold,
            FlightMode::Offboard,
            FlightMode::Takeoff,
            FlightMode::Land,
        ] {
            assert_eq!(FlightMode::from_custom_mode(m.custom_mode()), m);
        }
        assert_eq!(
            FlightMode::from_custom_mode(3 << 16),
            FlightMode::Other(3 << 16),
            "POSCTL is not one of ours"
        );
    }

    #[test]
    fn type_masks_are_px4s() {
        use PositionTargetTypemask as M;
        let pos = M::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
        assert_eq!(pos.bits(), TYPE_MASK_POSITION_YAW);
        let vel = M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Z_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M::POSITION_TARGET_TYPEMASK_YAW_IGNORE;
        assert_eq!(vel.bits(), TYPE_MASK_VELOCITY_YAW_RATE);
    }

    #[test]
    fn position_setpoint_fields() {
        let cmd = Command::Position {
            p_world: Vec3::new(1.0, 2.0, 30.0),
            yaw: 0.0,
        };
        let sp = setpoint_for(&cmd, 1234, 1, 1).expect("a position is a setpoint");
        assert_eq!((sp.x, sp.y, sp.z), (2.0, 1.0, -30.0));
        assert!((sp.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(sp.type_mask.bits(), TYPE_MASK_POSITION_YAW);
        assert_eq!(sp.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!(sp.time_boot_ms, 1234);
        let back = command_from_setpoint(&sp).expect("decodes");
        let Command::Position { p_world, yaw } = back else {
            panic!("decoded {back:?}");
        };
        assert_eq!(p_world, Vec3::new(1.0, 2.0, 30.0));
        assert!(yaw.abs() < 1e-6);
    }

    #[test]
    fn velocity_and_hover_setpoints() {
        let cmd = Command::Velocity {
            v_world: Vec3::new(0.5, -0.25, -0.1),
            yaw_rate: 0.2,
        };
        let sp = setpoint_for(&cmd, 0, 1, 1).expect("a velocity is a setpoint");
        assert_eq!((sp.vx, sp.vy, sp.vz), (-0.25, 0.5, 0.1));
        assert_eq!(sp.yaw_rate, -0.2);
        assert_eq!(command_from_setpoint(&sp), Ok(cmd));
        let hover = setpoint_for(&Command::Hover, 0, 1, 1).expect("hover is a setpoint");
        assert_eq!(hover.type_mask.bits(), TYPE_MASK_VELOCITY_YAW_RATE);
        assert_eq!(
            (hover.vx, hover.vy, hover.vz, hover.yaw_rate),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert!(setpoint_for(&Command::Land, 0, 1, 1).is_none());
        assert!(setpoint_for(&Command::Release, 0, 1, 1).is_none());
    }

    #[test]
    fn unsupported_setpoints_are_named() {
        let mut sp = setpoint_for(&Command::Hover, 0, 1, 1).expect("hover is a setpoint");
        sp.type_mask = PositionTargetTypemask::from_bits_truncate(0);
        assert_eq!(command_from_setpoint(&sp), Err(SetpointError::TypeMask(0)));
        sp.type_mask = PositionTargetTypemask::from_bits_truncate(TYPE_MASK_VELOCITY_YAW_RATE);
        sp.vx = f32::NAN;
        assert_eq!(
            command_from_setpoint(&sp),
            Err(SetpointError::NotFinite("vx"))
        );
        sp.vx = 0.0;
        sp.coordinate_frame = MavFrame::MAV_FRAME_BODY_FRD;
        assert!(matches!(
            command_from_setpoint(&sp),
            Err(SetpointError::Frame(_))
        ));
    }
}
