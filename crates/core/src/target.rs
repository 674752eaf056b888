//! Where the recipient asked for the package.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A delivery location, as the recipient names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeliveryTarget {
    /// 1 m in front of the front door, on the ground.
    FrontDoor,
    /// The paved area in front of the house (driveway, walkway).
    FrontPaved,
    /// The lawn between the house and the street.
    FrontYard,
    /// The lawn behind the house.
    BackYard,
}

impl DeliveryTarget {
    /// All targets, in the order the paper lists them.
    pub const ALL: [DeliveryTarget; 4] = [
        DeliveryTarget::FrontDoor,
        DeliveryTarget::FrontPaved,
        DeliveryTarget::FrontYard,
        DeliveryTarget::BackYard,
    ];

    /// The command-line name (`front-door`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            DeliveryTarget::FrontDoor => "front-door",
            DeliveryTarget::FrontPaved => "front-paved",
            DeliveryTarget::FrontYard => "front-yard",
            DeliveryTarget::BackYard => "back-yard",
        }
    }
}

impl fmt::Display for DeliveryTarget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The text named no delivery target.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown delivery target '{given}': valid targets are front-door, front-paved, front-yard, back-yard"
)]
pub struct ParseTargetError {
    /// What was given.
    pub given: String,
}

impl FromStr for DeliveryTarget {
    type Err = ParseTargetError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let norm = s.trim().to_ascii_lowercase().replace('_', "-");
        DeliveryTarget::ALL
            .into_iter()
            .find(|t| t.name() == norm)
            .ok_or_else(|| ParseTargetError {
                given: s.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_round_trips() {
        for t in DeliveryTarget::ALL {
            assert_eq!(t.name().parse::<DeliveryTarget>(), Ok(t));
            let json = serde_json::to_string(&t).unwrap();
            assert_eq!(json, format!("\"{}\"", t.name()));
        }
        assert_eq!("Back_Yard".parse(), Ok(DeliveryTarget::BackYard));
    }

    #[test]
    fn unknown_names_list_the_valid_ones() {
        let e = "roof".parse::<DeliveryTarget>().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("'roof'"), "{msg}");
        for t in DeliveryTarget::ALL {
            assert!(msg.contains(t.name()), "{msg}");
        }
    }
}
