//! Release: the package is let go where the drone stands, and the front
//! camera takes the delivery photo a courier would (the parcel in front of
//! the door, or on the lawn), kept in the trace for the recipient.

use super::context::MissionContext;
use super::{PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::Command;

/// The Release phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Release;

impl PhaseBehaviour for Release {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        // A photo that fails (a camera fault) costs the recipient a picture,
        // not the delivery: the package is released all the same.
        if let Ok(frame) = tick.sensors.capture_front_stereo() {
            ctx.trace.delivery_photo = Some((tick.now, frame.left));
        }
        Step::then(Command::Release, Transition::Released)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::{FakeSensors, context};
    use doorstep_core::DeliveryTarget;

    #[test]
    fn it_releases_once_and_keeps_the_delivery_photo() {
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut s = FakeSensors::at_height(0.1);
        s.front_camera = true;
        assert_eq!(
            Release.on_active(&mut ctx, &mut s.tick(3.0)),
            Step::then(Command::Release, Transition::Released)
        );
        let (time_s, photo) = ctx.trace.delivery_photo.expect("the photo is kept");
        assert_eq!(time_s, 3.0);
        assert_eq!(photo.dimensions(), (32, 24));
    }

    #[test]
    fn a_camera_fault_costs_the_photo_not_the_delivery() {
        let mut ctx = context(DeliveryTarget::FrontDoor);
        let mut s = FakeSensors::at_height(0.1);
        assert_eq!(
            Release.on_active(&mut ctx, &mut s.tick(3.0)),
            Step::then(Command::Release, Transition::Released)
        );
        assert!(ctx.trace.delivery_photo.is_none());
    }
}
