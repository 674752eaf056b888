//! Descend: down to the hover height over the confirmed spot, looking down on
//! the way to undo the wind's push.
//!
//! The wind pushes the drone in proportion to the height it descends, and
//! the controller holds its *estimate*, so the truth drifts unseen. At each
//! of `DescendConfig::descent_look_heights_m` the drone segments a down
//! image (rescaled to the network's training scale) and measures the room
//! under the spot; short of the clearance, the spot slides to more room
//! within `DescendConfig::descent_look_radius_m`, inside the region as
//! planned in the confirming image (`doorstep_planning::descent::look`).
//! A look that fails (a sensor, the segmenter) leaves the spot as it was:
//! the descent goes on, as the paper's does.

use super::config::DoorExploration;
use super::context::{MissionContext, PlannedRegion};
use super::land::Land;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use crate::trace::TraceEvent;
use doorstep_core::{Command, DeliveryTarget, Sensors, Vec2, Vec3};
use doorstep_planning::descent::{
    LookConfig, RegionKind, elevated_clearance_map, look_in_region, region_ground_class,
};

/// The hover height counts as reached within this (m).
const AT_HEIGHT_TOLERANCE_M: f32 = 0.1;
/// A look moves the spot only for at least this much more room (m).
const LOOK_MIN_GAIN_M: f32 = 0.1;

/// The Descend phase: the looks still to take, highest first (heights
/// above the ground, m).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Descend {
    looks: Vec<f32>,
}

impl PhaseBehaviour for Descend {
    fn on_activation(&mut self, ctx: &mut MissionContext) {
        let cfg = &ctx.config.descend;
        self.looks = cfg
            .descent_look_heights_m
            .iter()
            .copied()
            .filter(|h| *h >= cfg.descent_look_min_height_m)
            .collect();
        self.looks.sort_by(|a, b| b.total_cmp(a));
    }

    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let Some(spot) = ctx.spot else {
            let reason = "no spot to descend at (internal)".to_string();
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        let range = match tick.sensors.range_down() {
            Ok(r) => r.distance_m,
            Err(e) => {
                let reason = format!("range finder lost during descent: {e}");
                return Step::then(Command::Hover, Transition::Fail(reason));
            }
        };
        let ground_z = tick.p().z - range;
        // A look due at this height; one due above it is skipped (a descent
        // that began below it has nothing to undo).
        let mut spot = spot.ground;
        if self.looks.first().is_some_and(|&h| range <= h) {
            self.looks.remove(0);
            let cfg = &ctx.config.descend;
            let lowest = if RegionKind::for_target(ctx.target) == RegionKind::FrontPaved {
                cfg.descent_look_min_height_m
                    .max(cfg.paved_look_min_height_m)
            } else {
                cfg.descent_look_min_height_m
            };
            if range >= lowest {
                spot = look_on_the_way_down(ctx, tick.sensors, spot);
            }
        }
        let goal = Vec3::new(spot.x, spot.y, ground_z + ctx.config.hover_height_m);
        let command = Command::Position {
            p_world: goal,
            yaw: tick.yaw(),
        };
        let at_height = (range - ctx.config.hover_height_m).abs() < AT_HEIGHT_TOLERANCE_M
            && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
        if !at_height {
            return Step::stay(command);
        }
        ctx.hover_ground_z = Some(ground_z);
        match ctx.target {
            DeliveryTarget::FrontDoor => Step::then(
                command,
                Transition::To(match ctx.config.door.explore {
                    DoorExploration::Route => ActivePhase::DoorSearch(Default::default()),
                    DoorExploration::Frontier => ActivePhase::DoorExplore(Default::default()),
                }),
            ),
            DeliveryTarget::FrontPaved if ctx.config.land.check => Step::then(
                command,
                Transition::To(ActivePhase::LandCheck(Default::default())),
            ),
            _ => Step::then(command, Transition::To(ActivePhase::Land(Land))),
        }
    }
}

/// A look down on the way down: the spot, moved to more room when this image
/// shows it short of the clearance (see the module docs).
fn look_on_the_way_down(ctx: &mut MissionContext, sensors: &mut dyn Sensors, spot: Vec3) -> Vec3 {
    let Ok(frame) = sensors.capture_down() else {
        return spot;
    };
    let height_m = ctx.ground_height(sensors, frame.pose_est.position.z - spot.z);
    let Ok(labels) = ctx.segmenter().segment_at_height(&frame, height_m) else {
        return spot;
    };
    let k = frame
        .intrinsics
        .scaled_to(labels.width() as u32, labels.height() as u32);
    let t_world_cam = frame.t_world_cam_est();
    if ctx.target == DeliveryTarget::FrontDoor {
        ctx.low_look = Some((frame.clone(), labels.clone(), height_m));
    }
    let heights = &ctx.config.descent.obstacle_heights;
    let clearance = elevated_clearance_map(&labels, &k, height_m, heights);
    let clearance_at = |p: Vec3| -> Option<f32> {
        let (u, v) = k.project(t_world_cam.inverse().transform_point(p))?;
        if !(u >= 0.0 && v >= 0.0) {
            return None;
        }
        clearance.get(u as usize, v as usize)
    };
    let here = clearance_at(spot).unwrap_or(f32::NAN);
    let region = RegionKind::for_target(ctx.target);
    let look = LookConfig {
        wanted_clearance_m: ctx.config.descent.clearance_m,
        region_margin_m: ctx.config.descent.region_margin_m,
        inside_first: region == RegionKind::FrontPaved,
        search_radius_m: ctx.config.descend.descent_look_radius_m,
        min_gain_m: LOOK_MIN_GAIN_M,
    };
    let from = k.project(t_world_cam.inverse().transform_point(spot));
    // The region as planned in the image the spot was confirmed in: a look
    // may not slide onto the sidewalk past the driveway's cut, or onto a
    // lawn that belongs to another region.
    let planned = ctx.last.as_ref().map(PlannedRegion::of);
    let in_region = |u: usize, v: usize| -> bool {
        let Some(planned) = &planned else {
            return true;
        };
        planned.contains(t_world_cam.transform_point(k.back_project(
            u as f32 + 0.5,
            v as f32 + 0.5,
            height_m,
        )))
    };
    let moved = from.and_then(|(u, v)| {
        look_in_region(
            &labels,
            &clearance,
            &k,
            height_m,
            Vec2::new(u, v),
            region_ground_class(region),
            &look,
            &in_region,
        )
    });
    let (new_spot, after) =
        match moved.and_then(|r| r.move_to_px.map(|px| (px, r.clearance_after_m))) {
            Some((px, c)) => {
                let g = t_world_cam.transform_point(k.back_project(px.x, px.y, height_m));
                (Vec3::new(g.x, g.y, spot.z), c)
            }
            None => (spot, here),
        };
    let flat = |a: Vec3| Vec2::new(a.x, a.y);
    ctx.trace.events.push(TraceEvent::DescentLook {
        time_s: frame.stamp_s,
        height_m,
        method: "clearance".to_string(),
        clearance_here_m: here,
        moved_m: (flat(new_spot) - flat(spot)).length(),
        clearance_after_m: after,
    });
    if let Some(s) = &mut ctx.spot {
        s.ground = new_spot;
    }
    new_spot
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::context::Spot;
    use crate::mission::testing::{FakeSensors, context};

    fn descending(target: DeliveryTarget, spot: Vec3) -> (MissionContext, Descend) {
        over(context(target), spot)
    }

    fn over(mut ctx: MissionContext, spot: Vec3) -> (MissionContext, Descend) {
        ctx.spot = Some(Spot {
            ground: spot,
            verified: true,
        });
        let mut d = Descend::default();
        d.on_activation(&mut ctx);
        (ctx, d)
    }

    #[test]
    fn it_descends_over_the_spot_and_lands_or_checks_the_way_down_at_the_hover_height() {
        let spot = Vec3::new(0.0, -12.0, 0.0);
        let (mut ctx, mut d) = descending(DeliveryTarget::BackYard, spot);
        assert_eq!(d.looks, vec![15.0, 8.0]);
        let mut high = FakeSensors::at(Vec3::new(0.0, -12.0, 20.0));
        let step = d.on_active(&mut ctx, &mut high.tick(0.0));
        assert_eq!(step.next, Transition::Stay);
        assert!(
            matches!(step.command, Command::Position { p_world, .. } if (p_world.z - 2.0).abs() < 1e-4)
        );
        // At 15 m the first look is taken: the open lawn needs no move.
        let mut mid = FakeSensors::at(Vec3::new(0.0, -12.0, 15.0));
        d.on_active(&mut ctx, &mut mid.tick(10.0));
        assert_eq!(d.looks, vec![8.0]);
        let looks = ctx
            .trace
            .events
            .iter()
            .filter(|e| matches!(e, TraceEvent::DescentLook { .. }))
            .count();
        assert_eq!(looks, 1);
        // The back yard lands at once; the land check looks round over the
        // front paved area only.
        let mut low = FakeSensors::at(Vec3::new(0.0, -12.0, 2.0));
        let step = d.on_active(&mut ctx, &mut low.tick(30.0));
        assert_eq!(step.next, Transition::To(ActivePhase::Land(Land)));
        ctx.target = DeliveryTarget::FrontPaved;
        let step = d.on_active(&mut ctx, &mut low.tick(30.05));
        assert_eq!(
            step.next,
            Transition::To(ActivePhase::LandCheck(Default::default()))
        );
        ctx.config.land.check = false;
        let step = d.on_active(&mut ctx, &mut low.tick(30.1));
        assert_eq!(step.next, Transition::To(ActivePhase::Land(Land)));
    }

    #[test]
    fn the_front_door_stage_flies_on_the_ground_the_range_finder_reads_at_the_hover() {
        // The spot's ground height, estimated from above, 0.8 m above the
        // true ground (door-8101's house 8116 flew its route that high).
        let (mut ctx, mut d) = over(
            crate::mission::testing::door_context(),
            Vec3::new(3.5, 9.0, 0.8),
        );
        let mut low = FakeSensors::at(Vec3::new(3.5, 9.0, 2.0));
        let step = d.on_active(&mut ctx, &mut low.tick(30.0));
        assert!(
            matches!(step.next, Transition::To(ActivePhase::DoorSearch(_))),
            "{:?}",
            step.next
        );
        assert_eq!(ctx.hover_ground_z, Some(0.0));
        ctx.ensure_door_stage().unwrap();
        assert_eq!(ctx.door.as_ref().map(|s| s.ground_z), Some(0.0));
    }

    #[test]
    fn losing_the_range_finder_ends_the_descent() {
        let (mut ctx, mut d) = descending(DeliveryTarget::FrontYard, Vec3::new(0.0, 9.0, 0.0));
        let mut sensors = FakeSensors::at(Vec3::new(0.0, 9.0, 10.0));
        sensors.range_ok = false;
        match d.on_active(&mut ctx, &mut sensors.tick(0.0)).next {
            Transition::Fail(r) => assert!(r.contains("range finder lost"), "{r}"),
            other => panic!("expected a failure, got {other:?}"),
        }
    }

    #[test]
    fn a_look_slides_a_spot_off_an_obstacle_toward_room() {
        // A spot 1 m from the back fence: the 8 m look moves it inward.
        let (mut ctx, mut d) = descending(DeliveryTarget::BackYard, Vec3::new(0.0, -19.0, 0.0));
        d.looks = vec![8.0];
        let mut sensors = FakeSensors::at(Vec3::new(0.0, -19.0, 8.0));
        d.on_active(&mut ctx, &mut sensors.tick(0.0));
        let moved = ctx.spot.expect("the spot").ground;
        assert!(moved.y > -19.0 + 0.2, "{moved:?}");
    }
}
