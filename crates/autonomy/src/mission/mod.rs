//! The delivery mission as a state machine, one phase a file.
//!
//! [`Mission::step`] is called at the control rate with the time and the
//! sensors and returns the command for the next step. It only switches
//! between phases, as PX4's navigator switches between its flight modes: each
//! phase is a small type in its own file with `on_activation` (entered) and
//! `on_active` (one step), that returns the command and, when it is done, the
//! [`Transition`] to take. Everything the phases share lives in one
//! [`MissionContext`]; nothing is global, so a run is a pure function of its
//! inputs.
//!
//! ```text
//! Arrive -> Transit -> Settle -> SafeSpot -> MoveToSpot -> Descend -> LandCheck -> Land -> Release -> Done
//!                                  |  ^          |
//!                                  v  |          +-- (re-target: MoveToSpot again)
//!                               Reposition
//! any phase -> Hold (no safe spot: hover and report) | Failed (anything else)
//! ```
//!
//! For the front door, `Descend` hands over to the front-door stage
//! ([`door`]): `DoorSearch -> (DoorFollow ->) DoorApproach -> Land`, or for
//! the frontier baseline `DoorExplore -> DoorApproach -> Land`; a door box
//! seen too far to fix sends Search or Follow to `DoorCloser` and back.

mod arrive;
pub mod config;
pub mod context;
mod descend;
pub mod door;
mod hold;
mod land;
pub mod land_check;
mod move_to_spot;
mod release;
mod reposition;
mod safe_spot;
mod settle;
#[cfg(test)]
mod testing;
mod transit;

pub use config::{
    ConfirmConfig, DescendConfig, DoorConfig, DoorExploration, LandConfig, MissionConfig,
    MissionError, SafeSpotConfig, TransitConfig,
};
pub use context::{MissionContext, Spot};

use crate::trace::{MissionTrace, TraceEvent};
use doorstep_core::{Command, DeliveryTarget, Odometry, Sensors, Vec3};
use doorstep_perception::Segmenter;
use serde::{Deserialize, Serialize};

/// Where the mission is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// First look at the house from the GPS point.
    Arrive,
    /// Flying at constant altitude toward the descent region (Eq. 6), re-segmenting.
    Transit,
    /// Braking to a hover over the region.
    Settle,
    /// Finding the safe spot (Eq. 7, clearance).
    SafeSpot,
    /// No spot, but a near miss: flying over its best point at constant
    /// altitude to search again from straight above it.
    Reposition,
    /// Flying to the spot at constant altitude, and confirming it from above.
    MoveToSpot,
    /// Descending to the hover height.
    Descend,
    /// Front door: yawing about the house's direction, looking for the door.
    DoorSearch,
    /// Front door: flying round the house along its footprint, looking.
    DoorFollow,
    /// Front door, the frontier baseline: exploring frontiers of the voxel
    /// map until the door is seen.
    DoorExplore,
    /// Front door: flying nearer to a door box seen too far to fix.
    DoorCloser,
    /// Front door: flying to the drop point in front of the door.
    DoorApproach,
    /// Looking round at the hover height before landing: nothing may
    /// stand in the way down.
    LandCheck,
    /// Landing.
    Land,
    /// Releasing the package.
    Release,
    /// Delivered.
    Done,
    /// No safe spot: hovering, reported.
    Hold,
    /// Gave up.
    Failed,
}

/// How the mission ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "kebab-case")]
pub enum MissionOutcome {
    /// The package was released.
    Released {
        /// Time (s).
        time_s: f64,
    },
    /// No spot with the required clearance exists in the descent region.
    NoSafeSpot {
        /// Details in words.
        detail: String,
    },
    /// Anything else.
    Failed {
        /// Why.
        reason: String,
    },
}

/// What a phase asks the mission to do after its step.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Transition {
    /// Stay in this phase.
    Stay,
    /// Switch to another phase.
    To(ActivePhase),
    /// Hover and report that there is no safe spot; with `snapshot`, the
    /// latest perception is kept for the pictures under `no-safe-spot`.
    Hold { detail: String, snapshot: bool },
    /// Give up.
    Fail(String),
    /// The package is away.
    Released,
}

/// One step of a phase: the command to send, and what comes next.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Step {
    pub command: Command,
    pub next: Transition,
}

impl Step {
    /// `command`, staying in the phase.
    pub fn stay(command: Command) -> Self {
        Self {
            command,
            next: Transition::Stay,
        }
    }

    /// `command`, then `next`.
    pub fn then(command: Command, next: Transition) -> Self {
        Self { command, next }
    }
}

/// What a phase sees in one step: the time, how long the phase has been
/// active, the odometry read at the step's start, and the sensors.
pub(crate) struct Tick<'a> {
    pub now: f64,
    pub in_phase_s: f64,
    pub odo: Odometry,
    pub sensors: &'a mut dyn Sensors,
}

/// One phase of the mission, as one flight mode of PX4's navigator.
pub(crate) trait PhaseBehaviour {
    /// Called once when the mission enters the phase.
    fn on_activation(&mut self, _ctx: &mut MissionContext) {}

    /// One control step while the phase is active.
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step;
}

impl Tick<'_> {
    /// The estimated position.
    pub fn p(&self) -> Vec3 {
        self.odo.pose.position
    }

    /// The estimated yaw (rad).
    pub fn yaw(&self) -> f32 {
        self.odo.pose.yaw
    }

    /// Whether the vehicle is within the position tolerance of `goal` and
    /// slower than the settle speed.
    pub fn arrived(&self, ctx: &MissionContext, goal: Vec3) -> bool {
        (goal - self.p()).length() < ctx.config.position_tolerance_m
            && self.odo.velocity.length() < ctx.config.settle_speed_mps
    }
}

/// The phase the mission is in, with its own progress.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ActivePhase {
    Arrive(arrive::Arrive),
    Transit(transit::Transit),
    Settle(settle::Settle),
    SafeSpot(safe_spot::SafeSpot),
    Reposition(reposition::Reposition),
    MoveToSpot(move_to_spot::MoveToSpot),
    Descend(descend::Descend),
    DoorSearch(door::search::DoorSearch),
    DoorFollow(door::follow::DoorFollow),
    DoorExplore(Box<door::explore::DoorExplore>),
    DoorCloser(door::closer::DoorCloser),
    DoorApproach(door::approach::DoorApproach),
    LandCheck(land_check::LandCheck),
    Land(land::Land),
    Release(release::Release),
    Done(hold::Done),
    Hold(hold::Hover),
    Failed(hold::Hover),
}

impl ActivePhase {
    /// Its name in the trace and the results.
    pub fn kind(&self) -> Phase {
        match self {
            ActivePhase::Arrive(_) => Phase::Arrive,
            ActivePhase::Transit(_) => Phase::Transit,
            ActivePhase::Settle(_) => Phase::Settle,
            ActivePhase::SafeSpot(_) => Phase::SafeSpot,
            ActivePhase::Reposition(_) => Phase::Reposition,
            ActivePhase::MoveToSpot(_) => Phase::MoveToSpot,
            ActivePhase::Descend(_) => Phase::Descend,
            ActivePhase::DoorSearch(_) => Phase::DoorSearch,
            ActivePhase::DoorFollow(_) => Phase::DoorFollow,
            ActivePhase::DoorExplore(_) => Phase::DoorExplore,
            ActivePhase::DoorCloser(_) => Phase::DoorCloser,
            ActivePhase::DoorApproach(_) => Phase::DoorApproach,
            ActivePhase::LandCheck(_) => Phase::LandCheck,
            ActivePhase::Land(_) => Phase::Land,
            ActivePhase::Release(_) => Phase::Release,
            ActivePhase::Done(_) => Phase::Done,
            ActivePhase::Hold(_) => Phase::Hold,
            ActivePhase::Failed(_) => Phase::Failed,
        }
    }

    fn behaviour(&mut self) -> &mut dyn PhaseBehaviour {
        match self {
            ActivePhase::Arrive(p) => p,
            ActivePhase::Transit(p) => p,
            ActivePhase::Settle(p) => p,
            ActivePhase::SafeSpot(p) => p,
            ActivePhase::Reposition(p) => p,
            ActivePhase::MoveToSpot(p) => p,
            ActivePhase::Descend(p) => p,
            ActivePhase::DoorSearch(p) => p,
            ActivePhase::DoorFollow(p) => p,
            ActivePhase::DoorExplore(p) => p.as_mut(),
            ActivePhase::DoorCloser(p) => p,
            ActivePhase::DoorApproach(p) => p,
            ActivePhase::LandCheck(p) => p,
            ActivePhase::Land(p) => p,
            ActivePhase::Release(p) => p,
            ActivePhase::Done(p) => p,
            ActivePhase::Hold(p) | ActivePhase::Failed(p) => p,
        }
    }
}

/// The delivery mission: the phase it is in and the context they share.
pub struct Mission {
    ctx: MissionContext,
    phase: ActivePhase,
    phase_since_s: f64,
    outcome: Option<MissionOutcome>,
}

impl Mission {
    /// A mission to deliver to `target`, seeing through `segmenter`.
    pub fn new(
        target: DeliveryTarget,
        config: MissionConfig,
        segmenter: Box<dyn Segmenter + Send>,
    ) -> Result<Self, MissionError> {
        Ok(Self {
            ctx: MissionContext::new(target, config, segmenter)?,
            phase: ActivePhase::Arrive(arrive::Arrive),
            phase_since_s: 0.0,
            outcome: None,
        })
    }

    /// The front-door stage's door detector and depth source (without them
    /// a front-door mission fails after the descent, saying so).
    pub fn with_door_senses(mut self, senses: door::DoorSenses) -> Self {
        self.ctx.door_senses = Some(senses);
        self
    }

    /// The front-door stage's senses' name for reports (`oracle+stereo`).
    pub fn door_senses_name(&self) -> Option<String> {
        self.ctx.door_senses.as_ref().map(|s| s.name())
    }

    /// The front-door stage's maps and door track, once it has begun,
    /// taken out of the mission when it is over (for pictures and reports).
    pub fn take_door_stage(&mut self) -> Option<door::DoorStage> {
        self.ctx.door.take()
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase.kind()
    }

    /// How it ended, once it has.
    pub fn outcome(&self) -> Option<&MissionOutcome> {
        self.outcome.as_ref()
    }

    /// What it saw and decided.
    pub fn trace(&self) -> &MissionTrace {
        &self.ctx.trace
    }

    /// The segmenter's name, for reports.
    pub fn segmenter_name(&self) -> &str {
        self.ctx.segmenter_name()
    }

    /// The delivery target.
    pub fn target(&self) -> DeliveryTarget {
        self.ctx.target
    }

    /// One control step: reads the sensors, returns the next command.
    ///
    /// Never panics: a panic inside a phase (a broken invariant in our own
    /// code) is caught here, and the mission fails safe (hover, then abort).
    pub fn step(&mut self, now_s: f64, sensors: &mut dyn Sensors) -> Command {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.step_inner(now_s, sensors)
        }));
        match result {
            Ok(cmd) => cmd,
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                self.apply(
                    now_s,
                    Vec3::ZERO,
                    Transition::Fail(format!("internal error (caught): {what}")),
                );
                Command::Hover
            }
        }
    }

    fn step_inner(&mut self, now: f64, sensors: &mut dyn Sensors) -> Command {
        let odo = sensors.odometry();
        let mut tick = Tick {
            now,
            in_phase_s: now - self.phase_since_s,
            odo,
            sensors,
        };
        let step = self.phase.behaviour().on_active(&mut self.ctx, &mut tick);
        self.apply(now, odo.pose.position, step.next);
        step.command
    }

    /// Carries out a phase's transition: the trace first records why, then
    /// the phase change.
    fn apply(&mut self, now: f64, p_est: Vec3, next: Transition) {
        match next {
            Transition::Stay => {}
            Transition::To(phase) => self.enter(now, phase),
            Transition::Hold { detail, snapshot } => {
                if snapshot {
                    self.ctx.keep_snapshot("no-safe-spot");
                }
                self.ctx.trace.events.push(TraceEvent::Failed {
                    time_s: now,
                    reason: detail.clone(),
                });
                self.outcome = Some(MissionOutcome::NoSafeSpot { detail });
                self.enter(now, ActivePhase::Hold(hold::Hover));
            }
            Transition::Fail(reason) => {
                self.ctx.trace.events.push(TraceEvent::Failed {
                    time_s: now,
                    reason: reason.clone(),
                });
                self.outcome = Some(MissionOutcome::Failed { reason });
                self.enter(now, ActivePhase::Failed(hold::Hover));
            }
            Transition::Released => {
                self.ctx.trace.events.push(TraceEvent::Released {
                    time_s: now,
                    position_est: p_est,
                });
                self.outcome = Some(MissionOutcome::Released { time_s: now });
                self.enter(now, ActivePhase::Done(hold::Done));
            }
        }
    }

    fn enter(&mut self, now: f64, mut to: ActivePhase) {
        if to.kind() == self.phase.kind() {
            return;
        }
        self.ctx.trace.events.push(TraceEvent::Phase {
            time_s: now,
            from: self.phase.kind(),
            to: to.kind(),
        });
        to.behaviour().on_activation(&mut self.ctx);
        self.phase = to;
        self.phase_since_s = now;
    }
}
