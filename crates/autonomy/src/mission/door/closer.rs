//! DoorCloser: a door box seen more than once, but too far for stereo to
//! fix ([`super::shape::MAX_RANGE_M`]), near the chosen roof: fly to a point
//! [`CLOSER_M`] from it, facing it, and look again.
//!
//! The route round the house goes the way of the door prior first, and a
//! door past a garage or on a side wall is often seen from 9-12 m across
//! the front long before the route reaches it (paper-20 house 12). Without
//! this the sighting is dropped and the route flies on away from it. A door
//! fixed on the way or from there is approached; none, the interrupted
//! phase (the search, the route, or the frontier baseline's exploration,
//! which flies nearer the same way) resumes where it was, and the lead is
//! not followed again.

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::path::FlightPath;
use super::{DoorStage, no_stage, to_approach, trace_path};
use crate::trace::TraceEvent;
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_planning::route::find_path;

/// How near the lead the drone flies (m): well inside the range at which a
/// door is fixed, far enough to see the whole door in the 74 deg vertical
/// view at the approach's height.
pub const CLOSER_M: f32 = 4.0;

/// Looks taken at the end of the flight nearer before giving up on it.
const LOOKS_AT_END: usize = 3;

/// A far door box's point this near the roof's outline (m) may be the
/// recipient's door: the 1.5 m a door may stand off the outline and
/// stereo's depth error at 10 m.
const FAR_NEAR_ROOF_M: f32 = 3.0;

/// A far sighting this far behind the house's centre along the front (m)
/// is still kept: a side door may sit a little behind the middle.
const FAR_BACK_SLACK_M: f32 = 1.0;

/// Far sightings within this of each other (m) are one lead.
const LEAD_CLUSTER_M: f32 = 2.5;

/// A lead needs this many sightings: one box in one frame may be anything.
const LEAD_MIN_SIGHTINGS: usize = 2;

/// A lead this near a place already flown nearer to (m) is not followed
/// again.
const LEAD_VISITED_M: f32 = 3.0;

impl DoorStage {
    /// Keeps a far door box's point when it may be the recipient's front
    /// door: within [`FAR_NEAR_ROOF_M`] of the roof's outline (stereo's
    /// error along the ray at 10 m is about 2 m) and not behind the house's
    /// centre along the front.
    pub(super) fn note_far_sighting(&mut self, p: Vec3) {
        if !p.is_finite() {
            return;
        }
        let near_roof = self.footprint.outline.distance(p.truncate()) <= FAR_NEAR_ROOF_M;
        let not_back = self
            .front
            .is_none_or(|f| (p.truncate() - self.house_center()).dot(f) >= -FAR_BACK_SLACK_M);
        if near_roof && not_back {
            self.far_sightings.push(p);
        }
    }

    /// Where to fly nearer to look again, if anywhere: the median (x, y)
    /// of the far sightings within [`LEAD_CLUSTER_M`] of the latest one,
    /// when there are at least [`LEAD_MIN_SIGHTINGS`] of them and none lies
    /// within [`LEAD_VISITED_M`] of a place already flown nearer to.
    pub fn far_lead(&self) -> Option<Vec2> {
        let latest = self.far_sightings.last()?.truncate();
        let lead = super::super::context::median_near(
            &self.far_sightings,
            latest,
            LEAD_CLUSTER_M,
            LEAD_MIN_SIGHTINGS,
        )?;
        let visited = self
            .closer_visits
            .iter()
            .any(|v| v.distance(lead) <= LEAD_VISITED_M);
        (!visited).then_some(lead)
    }
}

/// The DoorCloser phase: the lead, the path to the point near it, and the
/// phase to go back to.
#[derive(Debug, Clone, PartialEq)]
pub struct DoorCloser {
    lead: Option<Vec2>,
    path: FlightPath,
    planned: bool,
    last_look_s: Option<f64>,
    looks_at_end: usize,
    resume: Box<ActivePhase>,
}

impl DoorCloser {
    /// Nearer to the stage's far lead; then back to `resume`.
    pub(crate) fn then(resume: ActivePhase) -> Self {
        Self {
            lead: None,
            path: FlightPath::default(),
            planned: false,
            last_look_s: None,
            looks_at_end: 0,
            resume: Box::new(resume),
        }
    }

    /// Back to the interrupted phase, recording why.
    fn give_up(&self, ctx: &mut MissionContext, now: f64, why: &str) -> Step {
        ctx.trace.events.push(TraceEvent::PerceptionFailed {
            time_s: now,
            reason: format!("flying nearer to a far door box: {why}; going on"),
        });
        Step::then(Command::Hover, Transition::To((*self.resume).clone()))
    }
}

impl PhaseBehaviour for DoorCloser {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let cfg = ctx.config.door.clone();
        let here = tick.p();
        let Some(stage) = ctx.door.as_mut() else {
            return no_stage();
        };
        let z = stage.ground_z + cfg.final_height_m;
        let lead = match self.lead {
            Some(l) => l,
            None => {
                let Some(l) = stage.far_lead() else {
                    return self.give_up(ctx, tick.now, "no lead (internal)");
                };
                stage.closer_visits.push(l);
                self.lead = Some(l);
                l
            }
        };
        if !self.planned {
            self.planned = true;
            let away = (here.truncate() - lead).normalize_or_zero();
            let goal = lead + away * CLOSER_M;
            match find_path(&stage.grid, here.truncate(), goal, cfg.route.snap_radius_m) {
                Ok(flat) => {
                    self.path = FlightPath::new(
                        std::iter::once(here)
                            .chain(flat.iter().skip(1).map(|p| p.extend(z)))
                            .collect(),
                    );
                    trace_path(
                        &mut ctx.trace,
                        tick.now,
                        "nearer to a far door",
                        self.path.points(),
                    );
                }
                Err(e) => return self.give_up(ctx, tick.now, &format!("no path: {e}")),
            }
        }
        let looking = self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s);
        if looking {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
            let Some(stage) = ctx.door.as_ref() else {
                return no_stage();
            };
            if stage.door_found(&cfg) {
                return to_approach();
            }
            if !self.path.is_done()
                && let Err(e) = stage.replan_rest(
                    &stage.grid,
                    tick.now,
                    here,
                    &mut self.path,
                    &cfg,
                    &mut ctx.trace,
                )
            {
                return self.give_up(ctx, tick.now, &format!("the way is blocked: {e}"));
            }
            if self.path.is_done() {
                self.looks_at_end += 1;
                if self.looks_at_end > LOOKS_AT_END {
                    let seen = ctx
                        .door
                        .as_ref()
                        .is_some_and(|s| s.track.estimate().is_some());
                    if seen {
                        return to_approach();
                    }
                    return self.give_up(ctx, tick.now, "no front door fixed from near it");
                }
            }
        }
        let to_lead = lead - here.truncate();
        let yaw = if to_lead.length() > 1e-3 {
            to_lead.y.atan2(to_lead.x)
        } else {
            tick.yaw()
        };
        let goal = self.path.next_point().or(self.path.end()).unwrap_or(here);
        if self.path.on_last_leg() && tick.arrived(ctx, goal) {
            self.path.finish();
        }
        // Through the waypoints, checked on the approach's grid and the
        // voxel map.
        let Some(stage) = ctx.door.as_ref() else {
            return no_stage();
        };
        Step::stay(stage.fly_along(&mut self.path, &stage.approach_grid, tick, yaw, goal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::door::follow::DoorFollow;
    use crate::mission::testing::{FakeSensors, door_context};

    /// The hand-made house (a 14 x 10 m roof at the origin, its front
    /// toward +y), the front-door stage begun over its driveway.
    fn staged() -> MissionContext {
        let mut ctx = door_context();
        ctx.ensure_door_stage().unwrap();
        ctx
    }

    #[test]
    fn a_lead_needs_two_sightings_near_the_roof_and_is_followed_once() {
        let mut ctx = staged();
        let stage = ctx.door.as_mut().unwrap();
        // On the west wall's front corner, 1 m up.
        stage.note_far_sighting(Vec3::new(-7.5, 4.0, 1.0));
        assert_eq!(stage.far_lead(), None, "one sighting is no lead");
        // A box 12 m off the roof is a neighbour's (or the street's).
        stage.note_far_sighting(Vec3::new(-7.0, 17.0, 1.0));
        assert_eq!(stage.far_sightings.len(), 1);
        // Behind the house's centre: the back door.
        stage.note_far_sighting(Vec3::new(-7.5, -4.5, 1.0));
        assert_eq!(stage.far_sightings.len(), 1);
        stage.note_far_sighting(Vec3::new(-7.7, 4.4, 1.0));
        let lead = stage.far_lead().expect("two sightings agree");
        assert!(lead.distance(Vec2::new(-7.6, 4.2)) < 0.3, "{lead}");
        stage.closer_visits.push(lead);
        assert_eq!(stage.far_lead(), None, "followed once");
    }

    #[test]
    fn with_no_door_near_the_lead_it_goes_back_to_the_route() {
        let mut ctx = staged();
        let stage = ctx.door.as_mut().unwrap();
        stage.note_far_sighting(Vec3::new(-7.5, 4.0, 1.0));
        stage.note_far_sighting(Vec3::new(-7.6, 4.2, 1.0));
        let mut closer = DoorCloser::then(ActivePhase::DoorFollow(DoorFollow::default()));
        // The vehicle is wherever it was told to go, at once.
        let mut air = FakeSensors::at(Vec3::new(3.5, 9.0, 1.5));
        let mut next = Transition::Stay;
        for k in 0..400 {
            let step = closer.on_active(&mut ctx, &mut air.tick(100.0 + k as f64 * 0.5));
            if let Command::Position { p_world, yaw } = step.command {
                air.pose.position = p_world;
                air.pose.yaw = yaw;
            }
            if step.next != Transition::Stay {
                next = step.next;
                break;
            }
        }
        assert!(
            matches!(next, Transition::To(ActivePhase::DoorFollow(_))),
            "{next:?}"
        );
        // It went to about 4 m from the lead, and faced it.
        let lead = Vec2::new(-7.55, 4.1);
        let d = air.pose.position.truncate().distance(lead);
        assert!(
            (CLOSER_M - 1.0..=CLOSER_M + 1.0).contains(&d),
            "{d} m from the lead"
        );
        let to = lead - air.pose.position.truncate();
        assert!(super::super::search::yaw_error(air.pose.yaw, to.y.atan2(to.x)).abs() < 0.05);
        assert!(
            ctx.trace.events.iter().any(|e| matches!(e,
            TraceEvent::PerceptionFailed { reason, .. } if reason.contains("no front door fixed")))
        );
        assert_eq!(ctx.door.as_ref().unwrap().far_lead(), None);
    }
}
