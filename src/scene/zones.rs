//! Where markers may be mounted (`[[no_mount_zone]]`, `[[mount_zone]]`;
//! DESIGN.md 6): regions read as `[[roi]]` is (a polygon, or over a map a
//! mask image), and the one question the optimiser asks of them,
//! [`MountZones::allows`]. A point on a no-mount zone's edge is forbidden,
//! one on a mount zone's edge allowed: both take a polygon as the closed
//! region (its edges decided exactly, [`crate::geometry::on_segment`]); a
//! mask holds the points of its pixels that are in the zone (a point on a
//! pixel edge belongs to the pixel above and to the right of it).
//!
//! Owns the zones and the landmark warnings of `build` and `evaluate`;
//! never draws positions (the optimiser's `Space` does, through
//! [`MountZones::allows`]).

use super::roi::{Roi, RoiShape};
use crate::geometry::{inside_ring, on_segment};
use glam::DVec2;

/// The scene's mount zones: none given, every position W allows is
/// allowed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MountZones {
    /// `[[no_mount_zone]]`, in file order: never a marker there.
    pub forbidden: Vec<Roi>,
    /// `[[mount_zone]]`, in file order: when any is given, markers only
    /// inside one.
    pub allowed: Vec<Roi>,
}

/// Whether `p` is in the zone: in the closed polygon (edges included), or
/// on one of the mask's pixels that are in it.
pub fn zone_contains(zone: &Roi, p: DVec2) -> bool {
    match &zone.shape {
        RoiShape::Polygon(ring) => {
            let n = ring.len();
            (0..n).any(|i| on_segment(ring[i], ring[(i + 1) % n], p)) || inside_ring(ring, p)
        }
        RoiShape::Mask(m) => m.contains(p),
    }
}

impl MountZones {
    /// No zone is given.
    pub fn is_empty(&self) -> bool {
        self.forbidden.is_empty() && self.allowed.is_empty()
    }

    /// A marker may be mounted at `p`: in no no-mount zone and, when
    /// mount zones are given, in one of them.
    pub fn allows(&self, p: DVec2) -> bool {
        !self.forbidden.iter().any(|z| zone_contains(z, p))
            && (self.allowed.is_empty() || self.allowed.iter().any(|z| zone_contains(z, p)))
    }

    /// Why a marker may not be mounted at `p` (`None`: it may): the first
    /// no-mount zone holding it, named, or that it lies in no mount zone.
    pub fn why_not(&self, p: DVec2) -> Option<String> {
        if let Some(q) = self.forbidden.iter().position(|z| zone_contains(z, p)) {
            return Some(format!(
                "stands in no_mount_zone[{q}]{}",
                named(&self.forbidden[q])
            ));
        }
        if !self.allowed.is_empty() && !self.allowed.iter().any(|z| zone_contains(z, p)) {
            let names: Vec<String> = (0..self.allowed.len())
                .map(|q| format!("mount_zone[{q}]{}", named(&self.allowed[q])))
                .collect();
            return Some(format!("lies in no mount zone ({})", names.join(", ")));
        }
        None
    }
}

/// ` "name"` of a named zone, else nothing.
fn named(z: &Roi) -> String {
    z.name
        .as_ref()
        .map(|n| format!(" \"{n}\""))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(name: &str, lo: f64, hi: f64) -> Roi {
        Roi {
            name: Some(name.into()),
            shape: RoiShape::Polygon(vec![
                DVec2::new(lo, lo),
                DVec2::new(hi, lo),
                DVec2::new(hi, hi),
                DVec2::new(lo, hi),
            ]),
        }
    }

    /// An edge point of a no-mount zone is forbidden, of a mount zone
    /// allowed; the vertices too; names in the reason.
    #[test]
    fn edges_forbid_and_allow() {
        let z = MountZones {
            forbidden: vec![square("dock", 0.0, 1.0)],
            allowed: vec![],
        };
        for p in [(0.0, 0.5), (1.0, 1.0), (0.3, 0.0), (0.5, 0.5), (1.0, 0.1)] {
            let p = DVec2::new(p.0, p.1);
            assert!(!z.allows(p), "{p:?}");
        }
        assert!(z.allows(DVec2::new(1.0 + 1e-12, 0.5)));
        assert!(
            z.why_not(DVec2::new(0.0, 0.5))
                .unwrap()
                .contains("no_mount_zone[0] \"dock\"")
        );
        let z = MountZones {
            forbidden: vec![],
            allowed: vec![square("wing", 0.0, 1.0)],
        };
        for p in [(0.0, 0.5), (1.0, 1.0), (0.3, 0.0), (0.5, 0.5)] {
            assert!(z.allows(DVec2::new(p.0, p.1)), "{p:?}");
        }
        assert!(!z.allows(DVec2::new(-1e-12, 0.5)));
        assert!(
            z.why_not(DVec2::new(2.0, 0.5))
                .unwrap()
                .contains("mount_zone[0] \"wing\"")
        );
        // Both: a forbidden square inside the allowed one.
        let z = MountZones {
            forbidden: vec![square("glass", 0.4, 0.6)],
            allowed: vec![square("wing", 0.0, 1.0)],
        };
        assert!(!z.allows(DVec2::new(0.4, 0.5)) && z.allows(DVec2::new(0.2, 0.5)));
        assert!(MountZones::default().allows(DVec2::new(1e9, 0.0)));
    }
}
