//! The range finder on DISTANCE_SENSOR.
//!
//! DISTANCE_SENSOR carries distances as whole centimetres (`uint16_t`), so a
//! reading crosses the link rounded to the nearest 1 cm (at most 5 mm off;
//! the simulated range finder's own noise is 2 cm). "Nothing in range" is
//! `current_distance = UINT16_MAX` ("unknown"), which is also larger than
//! `max_distance`, the message's other way of saying no reading.

use mavlink::dialects::common::{DISTANCE_SENSOR_DATA, MavDistanceSensor, MavSensorOrientation};

/// The smallest distance the range finder reports (cm).
pub const MIN_DISTANCE_CM: u16 = 1;
/// DISTANCE_SENSOR's "unknown" distance.
pub const NO_READING_CM: u16 = u16::MAX;

/// DISTANCE_SENSOR for a downward reading (`None`: nothing within
/// `max_distance_m`).
pub fn distance_sensor_for(
    time_boot_ms: u32,
    distance_m: Option<f32>,
    max_distance_m: f32,
) -> DISTANCE_SENSOR_DATA {
    let max_cm = to_cm(max_distance_m).min(NO_READING_CM - 1);
    let current_distance = match distance_m {
        Some(d) if d.is_finite() && d <= max_distance_m => to_cm(d).clamp(MIN_DISTANCE_CM, max_cm),
        _ => NO_READING_CM,
    };
    DISTANCE_SENSOR_DATA {
        time_boot_ms,
        min_distance: MIN_DISTANCE_CM,
        max_distance: max_cm,
        current_distance,
        mavtype: MavDistanceSensor::MAV_DISTANCE_SENSOR_LASER,
        id: 0,
        orientation: MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270,
        covariance: u8::MAX,
    }
}

fn to_cm(m: f32) -> u16 {
    let cm = (m * 100.0).round();
    if cm.is_nan() || cm <= 0.0 {
        0
    } else if cm >= f32::from(u16::MAX) {
        u16::MAX
    } else {
        cm as u16
    }
}

/// The distance a DISTANCE_SENSOR reports (m), `None` when it saw nothing.
pub fn metres_from(m: &DISTANCE_SENSOR_DATA) -> Option<f32> {
    if m.current_distance == NO_READING_CM || m.current_distance > m.max_distance {
        None
    } else {
        Some(f32::from(m.current_distance) / 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_the_centimetre() {
        let m = distance_sensor_for(0, Some(12.344), 100.0);
        assert_eq!(m.current_distance, 1234);
        assert_eq!(metres_from(&m), Some(12.34));
        let m = distance_sensor_for(0, Some(12.346), 100.0);
        assert_eq!(metres_from(&m), Some(12.35));
        assert_eq!(
            m.orientation,
            MavSensorOrientation::MAV_SENSOR_ROTATION_PITCH_270
        );
    }

    #[test]
    fn nothing_in_range_is_no_reading() {
        let m = distance_sensor_for(0, None, 100.0);
        assert_eq!(m.current_distance, NO_READING_CM);
        assert_eq!(metres_from(&m), None);
        let far = distance_sensor_for(0, Some(150.0), 100.0);
        assert_eq!(metres_from(&far), None);
        assert_eq!(m.max_distance, 10_000);
    }

    #[test]
    fn tiny_distances_keep_the_minimum() {
        let m = distance_sensor_for(0, Some(0.0), 100.0);
        assert_eq!(m.current_distance, MIN_DISTANCE_CM);
    }
}
