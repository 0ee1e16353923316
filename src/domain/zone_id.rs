//! Zone ids and their hierarchy. A zone id such as `D-16.2C` is inner id `2C` (block 2,
//! letter C) of super-zone `D-16` (region `D`, number 16); its ancestors are `D-16.2`,
//! `D-16` and `D`. The station's own zone node is `station:<station code>`. Ids of other
//! shapes are kept as they are: they just have fewer (or no) parts.

use serde::{Deserialize, Serialize};
use std::borrow::Borrow;
use std::fmt;

/// A zone id, e.g. `D-16.2C`. Never empty when it comes from a [`crate::domain::Stop`].
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ZoneId(String);

/// The prefix of the station's zone node.
const STATION_PREFIX: &str = "station:";

/// The zone every stop takes when no stop of the route has a zone at all.
pub const UNZONED: &str = "unzoned";

impl ZoneId {
    pub fn new(id: impl Into<String>) -> ZoneId {
        ZoneId(id.into())
    }

    /// The station's own zone node, `station:<station code>`. Keyed by the code (not the
    /// station's stop id, which changes from route to route) so that counts accumulate.
    pub fn station(station_code: &str) -> ZoneId {
        ZoneId(format!("{STATION_PREFIX}{station_code}"))
    }

    /// [`UNZONED`] as an id.
    pub fn unzoned() -> ZoneId {
        ZoneId(UNZONED.to_owned())
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// True for the station's zone node.
    pub fn is_station(&self) -> bool {
        self.0.starts_with(STATION_PREFIX)
    }

    /// The ancestors, nearest first: `D-16.2C` -> `D-16.2`, `D-16`, `D`.
    pub fn ancestors(&self) -> Vec<&str> {
        zone_ancestors(&self.0)
    }

    /// The nearest ancestor (`D-16.2C` -> `D-16.2`), if any.
    pub fn parent(&self) -> Option<&str> {
        self.ancestors().first().copied()
    }

    /// The inner id of a `<super-zone>.<number><letter>` id: `D-16.2C` -> (`D-16`, 2, `C`).
    pub fn inner(&self) -> Option<InnerId<'_>> {
        InnerId::parse(&self.0)
    }

    /// The super-zone of an id with an inner id: `D-16.2C` -> (`D`, 16).
    pub fn super_zone(&self) -> Option<SuperZone<'_>> {
        self.inner().and_then(|inner| inner.super_zone_id())
    }
}

/// The ancestors of a zone id's text, nearest first (see [`ZoneId::ancestors`]). Each level
/// strips the trailing letters, then the `.` part, then the `-` part; the zone model keys
/// its levels by these texts.
pub fn zone_ancestors(zone: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut current = zone;
    loop {
        let next = parent(current);
        match next {
            Some(p) if !p.is_empty() && p != current => {
                out.push(p);
                current = p;
            }
            _ => return out,
        }
    }
}

fn parent(zone: &str) -> Option<&str> {
    let trimmed = zone.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    if trimmed.len() < zone.len() && trimmed.contains(['-', '.']) {
        return Some(trimmed);
    }
    zone.rfind(['.', '-']).map(|at| &zone[..at])
}

/// A super-zone id `<region>-<number>`, e.g. `D-16` = (`D`, 16).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SuperZone<'a> {
    pub region: &'a str,
    pub number: u32,
}

impl<'a> SuperZone<'a> {
    fn parse(text: &'a str) -> Option<Self> {
        let (region, number) = text.rsplit_once('-')?;
        Some(SuperZone {
            region,
            number: number.parse().ok()?,
        })
    }

    /// Super-zones of one region whose numbers differ by one (`D-16` ~ `D-17`).
    pub fn adjacent(&self, other: &Self) -> bool {
        self.region == other.region && self.number.abs_diff(other.number) == 1
    }
}

/// The inner id of a zone id `<super_zone>.<number><letter>`, e.g. `D-16.2C` = (`D-16`, 2, `C`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InnerId<'a> {
    /// The text before the `.`.
    pub super_zone: &'a str,
    pub number: u32,
    /// One ASCII letter.
    pub letter: &'a str,
}

impl<'a> InnerId<'a> {
    fn parse(zone: &'a str) -> Option<Self> {
        let (super_zone, inner) = zone.rsplit_once('.')?;
        let digits = inner.len() - inner.trim_start_matches(|c: char| c.is_ascii_digit()).len();
        let letter = &inner[digits..];
        if digits == 0 || letter.len() != 1 || !letter.chars().all(|c| c.is_ascii_alphabetic()) {
            return None;
        }
        Some(InnerId {
            super_zone,
            number: inner[..digits].parse().ok()?,
            letter,
        })
    }

    /// The super-zone's parts (`D-16` -> (`D`, 16)), when it has them.
    pub fn super_zone_id(&self) -> Option<SuperZone<'a>> {
        SuperZone::parse(self.super_zone)
    }

    /// Inner ids one step apart in one super-zone: the next letter in the same numbered
    /// block, or the same letter in the next block (`D-16.2C` ~ `D-16.2D`, `D-16.3C`).
    pub fn neighbours(&self, other: &Self) -> bool {
        if self.super_zone != other.super_zone {
            return false;
        }
        let dl = (self.letter_code() - other.letter_code()).abs();
        let dn = (i64::from(self.number) - i64::from(other.number)).abs();
        (dn == 0 && dl == 1) || (dn == 1 && dl == 0)
    }

    /// The same letter (`D-16.2C`, `D-16.3C`): with [`Self::neighbours`], a block step.
    pub fn same_letter(&self, other: &Self) -> bool {
        self.letter_code() == other.letter_code()
    }

    fn letter_code(&self) -> i64 {
        i64::from(self.letter.as_bytes()[0].to_ascii_uppercase())
    }
}

impl fmt::Display for ZoneId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl AsRef<str> for ZoneId {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

/// Maps keyed by zone id are looked up by `&str`.
impl Borrow<str> for ZoneId {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl From<String> for ZoneId {
    fn from(id: String) -> ZoneId {
        ZoneId(id)
    }
}

impl From<&str> for ZoneId {
    fn from(id: &str) -> ZoneId {
        ZoneId(id.to_owned())
    }
}

impl From<ZoneId> for String {
    fn from(id: ZoneId) -> String {
        id.0
    }
}

impl PartialEq<str> for ZoneId {
    fn eq(&self, other: &str) -> bool {
        self.0 == other
    }
}

impl PartialEq<String> for ZoneId {
    fn eq(&self, other: &String) -> bool {
        &self.0 == other
    }
}

impl PartialEq<&str> for ZoneId {
    fn eq(&self, other: &&str) -> bool {
        self.0 == *other
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zone_id_gives_its_parts_and_ancestors() {
        let z = ZoneId::from("D-16.2C");
        assert_eq!(z.ancestors(), ["D-16.2", "D-16", "D"]);
        assert_eq!(z.parent(), Some("D-16.2"));
        assert_eq!(
            z.inner(),
            Some(InnerId {
                super_zone: "D-16",
                number: 2,
                letter: "C"
            })
        );
        assert_eq!(
            z.super_zone(),
            Some(SuperZone {
                region: "D",
                number: 16
            })
        );
        assert!(!z.is_station());
        let s = ZoneId::station("DLA3");
        assert_eq!(s, "station:DLA3");
        assert!(s.is_station());
        assert_eq!(s.inner(), None);
        // Other shapes keep what parts they have.
        assert_eq!(ZoneId::from("Z").ancestors(), Vec::<&str>::new());
        assert_eq!(ZoneId::from("D-16.2CC").inner(), None);
        assert_eq!(ZoneId::from("D-x.2C").super_zone(), None);
    }

    #[test]
    fn a_zone_id_is_its_text_on_the_wire() {
        let z = ZoneId::from("A-1.1A");
        assert_eq!(serde_json::to_string(&z).unwrap(), "\"A-1.1A\"");
        assert_eq!(serde_json::from_str::<ZoneId>("\"A-1.1A\"").unwrap(), z);
        let map: std::collections::HashMap<ZoneId, u8> = [(z.clone(), 1)].into();
        assert_eq!(map.get("A-1.1A"), Some(&1));
    }
}
