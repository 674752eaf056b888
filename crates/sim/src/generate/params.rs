//! Generator parameters: ranges and probabilities that shape a neighborhood.

use serde::{Deserialize, Serialize};

use crate::world::DoorPlacement;

/// A closed range `[min, max]` (units in the field name).
pub type Range = [f32; 2];

/// What [`super::generate`] draws from. `Default` is the standard suite's
/// parameters (paper-20 and the empirical suite use them unchanged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorParams {
    /// Lots on each side of the street (the recipient is the middle one of the
    /// first side; odd numbers keep it in the middle).
    pub lots_per_side: u32,
    /// Lot width along the street (m).
    pub lot_width_m: Range,
    /// Lot depth away from the street (m).
    pub lot_depth_m: Range,
    /// Width of the living part along the street (m; the garage is extra).
    pub house_width_m: Range,
    /// Depth of the living part (m).
    pub house_depth_m: Range,
    /// Wall (eave) height (m; above 5 m the house gets a second row of windows).
    pub wall_height_m: Range,
    /// Distance from the lot's front line to the front-most facade (m).
    pub front_setback_m: Range,
    /// Curb-to-curb road width (m).
    pub road_width_m: Range,
    /// Probability that a house is L-shaped even when its door is not
    /// recessed in the L.
    pub p_l_shape: f32,
    /// Relative weights of the front-door placements, in the order of
    /// [`DoorPlacement::ALL`] (plain sight, porch, recessed L, past garage).
    pub door_placement_weights: [f32; 4],
    /// Relative weights of gable, hip and flat roofs.
    pub roof_weights: [f32; 3],
    /// Probability that a front yard is cluttered (trees, more bushes, a car
    /// on the driveway); otherwise it is open lawn.
    pub p_front_cluttered: f32,
    /// Probability of a car on the driveway of an open front.
    pub p_car_open_front: f32,
    /// Number of trees in a back yard (inclusive range, rounded).
    pub back_trees: Range,
    /// Probability that a lot's back yard is fenced.
    pub p_fence: f32,
    /// Expected number of cars parked on the street per lot.
    pub street_cars_per_lot: f32,
    /// Direction the recipient's front faces (rad CCW from east); `None`
    /// draws it from the seed, so fronts face every direction over a suite.
    pub front_facing_rad: Option<f32>,
}

impl Default for GeneratorParams {
    fn default() -> Self {
        Self {
            lots_per_side: 3,
            lot_width_m: [16.0, 26.0],
            lot_depth_m: [32.0, 45.0],
            house_width_m: [9.0, 16.0],
            house_depth_m: [8.0, 12.0],
            wall_height_m: [2.7, 6.0],
            front_setback_m: [7.5, 11.0],
            road_width_m: [7.5, 10.0],
            p_l_shape: 0.3,
            door_placement_weights: [0.3, 0.25, 0.25, 0.2],
            roof_weights: [0.5, 0.38, 0.12],
            p_front_cluttered: 0.5,
            p_car_open_front: 0.3,
            back_trees: [0.0, 3.0],
            p_fence: 0.8,
            street_cars_per_lot: 0.4,
            front_facing_rad: None,
        }
    }
}

impl GeneratorParams {
    /// Parameters with the recipient's front facing `facing_rad`.
    pub fn facing(facing_rad: f32) -> Self {
        Self {
            front_facing_rad: Some(facing_rad),
            ..Self::default()
        }
    }

    /// Weight of one placement.
    pub fn placement_weight(&self, p: DoorPlacement) -> f32 {
        let i = DoorPlacement::ALL.iter().position(|q| *q == p).unwrap_or(0);
        self.door_placement_weights[i]
    }
}

/// A generator parameter that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("generator parameter `{field}` = {value}: {problem}")]
pub struct GenerateError {
    /// The field.
    pub field: &'static str,
    /// Its value, as text.
    pub value: String,
    /// What is wrong and what to do.
    pub problem: String,
}

impl GeneratorParams {
    /// Checks ranges and probabilities. [`super::generate`] never panics on
    /// bad parameters (it clamps them), but a caller loading parameters from
    /// a file should reject them with this message instead.
    pub fn validate(&self) -> Result<(), GenerateError> {
        let ranges: [(&'static str, Range, f32); 8] = [
            ("lot_width_m", self.lot_width_m, 8.0),
            ("lot_depth_m", self.lot_depth_m, 10.0),
            ("house_width_m", self.house_width_m, 5.0),
            ("house_depth_m", self.house_depth_m, 6.0),
            ("wall_height_m", self.wall_height_m, 2.5),
            ("front_setback_m", self.front_setback_m, 5.0),
            ("road_width_m", self.road_width_m, 4.0),
            ("back_trees", self.back_trees, 0.0),
        ];
        for (field, r, min) in ranges {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1] && r[0] >= min) {
                return Err(GenerateError {
                    field,
                    value: format!("[{}, {}]", r[0], r[1]),
                    problem: format!(
                        "must be a finite [min, max] with min <= max and min >= {min}"
                    ),
                });
            }
        }
        let probs = [
            ("p_l_shape", self.p_l_shape),
            ("p_front_cluttered", self.p_front_cluttered),
            ("p_car_open_front", self.p_car_open_front),
            ("p_fence", self.p_fence),
        ];
        for (field, p) in probs {
            if !(0.0..=1.0).contains(&p) {
                return Err(GenerateError {
                    field,
                    value: p.to_string(),
                    problem: "a probability must be in 0..1".into(),
                });
            }
        }
        let weights: [(&'static str, &[f32]); 2] = [
            ("door_placement_weights", &self.door_placement_weights),
            ("roof_weights", &self.roof_weights),
        ];
        for (field, w) in weights {
            if w.iter().any(|x| !x.is_finite() || *x < 0.0) || w.iter().sum::<f32>() <= 0.0 {
                return Err(GenerateError {
                    field,
                    value: format!("{w:?}"),
                    problem: "weights must be finite, not negative, and not all zero".into(),
                });
            }
        }
        if !(self.street_cars_per_lot.is_finite() && self.street_cars_per_lot >= 0.0) {
            return Err(GenerateError {
                field: "street_cars_per_lot",
                value: self.street_cars_per_lot.to_string(),
                problem: "must be a finite number >= 0".into(),
            });
        }
        if self.lots_per_side == 0 {
            return Err(GenerateError {
                field: "lots_per_side",
                value: "0".into(),
                problem:
                    "need at least one lot per side (odd numbers keep the recipient in the middle)"
                        .into(),
            });
        }
        if let Some(a) = self.front_facing_rad
            && !a.is_finite()
        {
            return Err(GenerateError {
                field: "front_facing_rad",
                value: a.to_string(),
                problem: "must be finite (or absent to draw it from the seed)".into(),
            });
        }
        Ok(())
    }
}
