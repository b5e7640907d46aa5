//! The robot's sensors (DESIGN.md 1, 3 and 6): `[sensor]` with `range` and
//! `fov_deg` is one sensor along the robot's heading, as the paper has it;
//! `[[sensors]]` lists several, each with its own mounting angle, opening
//! and range, and `[sensor]` then keeps only `min_landmarks`. A listed
//! sensor may be mounted off the robot's centre (`x`, `y` in the robot's
//! frame); `[sensor]` alone sits at the centre. A pan unit turning sensors
//! mounted off its axis is not modelled, so `[robot] pan_limit_deg` > 0
//! with an offset sensor is refused ([`refuse_pan_with_offsets`]).
//!
//! Owns the sensor types and the validation of both forms (a scene giving
//! both is refused, naming the field and its line). Never decides what a
//! voxel counts (`visibility` does, from these values).

use super::field::{Ctx, range};
use super::raw::{At, Given, RawListedSensor, RawSensor};
use super::{MAX_MIN_LANDMARKS, Sensors};
use crate::error::Result;
use crate::fmt::short;
use glam::DVec2;

/// Most sensors a scene may list (the shaders keep one word per sensor of a
/// cell in registers).
pub const MAX_SENSORS: usize = 8;

/// One sensor of the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Its name in messages and pictures (`[sensor]` alone: "sensor").
    pub name: String,
    /// Mounting angle, radians counter-clockwise from the robot's heading.
    pub yaw: f64,
    /// Opening alpha, radians in (0, 2 pi].
    pub fov: f64,
    /// Range p in scene units; `None` is infinite.
    pub range: Option<f64>,
    /// Nearest distance it detects at (0: none).
    pub min_range: f64,
    /// Where it is mounted, in the robot's frame: x along the heading, y
    /// to its left, scene units ((0, 0): the robot's centre). At heading
    /// theta it stands at the robot's position plus this turned by theta.
    pub offset: DVec2,
}

impl Sensor {
    /// Where the sensor stands when the robot is at `x` with heading
    /// `theta`.
    pub fn position(&self, x: DVec2, theta: f64) -> DVec2 {
        x + DVec2::from_angle(theta).rotate(self.offset)
    }
}

impl Sensors {
    /// One sensor along the heading: what `[sensor]` with `range` and
    /// `fov_deg` gives.
    pub fn single(range: Option<f64>, fov: f64, min_landmarks: u32) -> Sensors {
        Sensors {
            min_landmarks,
            list: vec![Sensor {
                name: "sensor".into(),
                yaw: 0.0,
                fov,
                range,
                min_range: 0.0,
                offset: DVec2::ZERO,
            }],
            listed: false,
        }
    }

    /// The farthest range of any sensor (`None`: one is infinite): how far
    /// anything can be seen at all.
    pub fn range(&self) -> Option<f64> {
        self.list
            .iter()
            .try_fold(0.0f64, |far, h| h.range.map(|r| far.max(r)))
    }

    /// Whether some sensor is mounted off the robot's centre.
    pub fn has_offsets(&self) -> bool {
        self.list.iter().any(|h| h.offset != DVec2::ZERO)
    }

    /// The one sensor of a scene with `[sensor]` alone.
    pub fn only(&self) -> Option<&Sensor> {
        match self.list.as_slice() {
            [h] if !self.listed => Some(h),
            _ => None,
        }
    }

    /// The sensors in words, as the summaries and the pictures give them,
    /// `step_deg` the layer width (the opening a voxel is counted with is
    /// alpha - step): for `[sensor]` alone one line, "opening 90 deg
    /// (effective 85 deg), range inf"; else one line per sensor, "front:
    /// yaw 0 deg, opening 90 deg (effective 85 deg), range 8 from 0.5",
    /// and where it is mounted off the robot's centre ", at x 0.4 y 0
    /// (robot frame)".
    pub fn describe(&self, step_deg: f64) -> Vec<String> {
        use crate::fmt::deg;
        let words = |h: &Sensor| {
            let near = if h.min_range > 0.0 {
                format!(" from {}", short(h.min_range))
            } else {
                String::new()
            };
            let range = h.range.map_or("inf".to_string(), short);
            let opening = h.fov.to_degrees();
            let (fov, effective) = (deg(opening), deg(opening - step_deg));
            let at = if h.offset != DVec2::ZERO {
                format!(
                    ", at x {} y {} (robot frame)",
                    short(h.offset.x),
                    short(h.offset.y)
                )
            } else {
                String::new()
            };
            format!("opening {fov} deg (effective {effective} deg), range {range}{near}{at}")
        };
        match self.only() {
            Some(h) => vec![words(h)],
            None => (self.list.iter())
                .map(|h| {
                    format!(
                        "{}: yaw {} deg, {}",
                        h.name,
                        deg(h.yaw.to_degrees()),
                        words(h)
                    )
                })
                .collect(),
        }
    }
}

/// The sensors of a scene and the narrowest opening in degrees, with the
/// field that gave it (what the theta step is checked against).
pub(super) struct Validated {
    pub sensors: Sensors,
    pub narrowest: Given<f64>,
    pub narrowest_field: String,
}

/// `[sensor]` and `[[sensors]]`, checked together.
pub(super) fn sensors(
    cx: &Ctx,
    table: &Given<RawSensor>,
    listed: &[Given<RawListedSensor>],
) -> Result<Validated> {
    let raw = &table.value;
    // Checked after the range and the opening, so that a file with several
    // faults is refused for the same one every time.
    let min_landmarks = || {
        let l = &raw.min_landmarks;
        if !(1..=MAX_MIN_LANDMARKS).contains(&l.value) {
            let v = l.value.to_string();
            let m = format!("{v} is not valid; give a whole number from 1 to {MAX_MIN_LANDMARKS}");
            return Err(cx.refuse("sensor.min_landmarks", l, v, m));
        }
        Ok(l.value as u32)
    };
    if listed.is_empty() {
        let (Some(r), Some(f)) = (&raw.range, &raw.fov_deg) else {
            let missing = if raw.range.is_none() {
                "range"
            } else {
                "fov_deg"
            };
            return Err(cx.invalid(
                format!("sensor.{missing}"),
                cx.lines.of(&table.at),
                format!(
                    "missing; give the sensor's `{missing}` in [sensor] (or list the robot's sensors as [[sensors]], each with name, yaw_deg, fov_deg and range)"
                ),
            ));
        };
        let range = range(cx, r, "sensor.range")?;
        let fov = opening(cx, f, "sensor.fov_deg")?;
        return Ok(Validated {
            sensors: Sensors::single(range, fov, min_landmarks()?),
            narrowest: f.clone(),
            narrowest_field: "sensor.fov_deg".into(),
        });
    }
    // Both forms at once: say which field to take away.
    let given = [("fov_deg", raw.fov_deg.as_ref().map(|g| &g.at))]
        .into_iter()
        .chain([("range", raw.range.as_ref().map(|g| &g.at))]);
    for (name, at) in given {
        let Some(at) = at else { continue };
        let m = "this scene lists its sensors as [[sensors]], each with its own fov_deg and range; [sensor] then gives only min_landmarks";
        return Err(match at {
            At::Span(_) => cx.invalid(
                format!("sensor.{name}"),
                cx.lines.of(at),
                format!("{m}: remove `{name}` from [sensor]"),
            ),
            At::Override(flag) => super::overrides::refusal(
                flag,
                &format!("sensor.{name}"),
                cx.origin,
                "given".into(),
                format!("{m}, so it cannot be overridden; edit the sensors in the file"),
            ),
        });
    }
    if listed.len() > MAX_SENSORS {
        return Err(cx.invalid(
            format!("sensors[{MAX_SENSORS}]"),
            cx.lines.of(&listed[MAX_SENSORS].at),
            format!(
                "{} sensors listed; at most {MAX_SENSORS} are supported",
                listed.len()
            ),
        ));
    }
    let mut out: Vec<Sensor> = Vec::with_capacity(listed.len());
    let (mut narrowest, mut narrowest_field) = (&listed[0].value.fov_deg, String::new());
    for (s, g) in listed.iter().enumerate() {
        let h = head(cx, s, &g.value, &g.at, &out)?;
        if s == 0 || g.value.fov_deg.value < narrowest.value {
            narrowest = &g.value.fov_deg;
            narrowest_field = format!("sensors[{s}].fov_deg");
        }
        out.push(h);
    }
    Ok(Validated {
        sensors: Sensors {
            min_landmarks: min_landmarks()?,
            list: out,
            listed: true,
        },
        narrowest: narrowest.clone(),
        narrowest_field,
    })
}

/// An opening in (0, 360] degrees, in radians.
fn opening(cx: &Ctx, f: &Given<f64>, field: &str) -> Result<f64> {
    if !(f.value.is_finite() && f.value > 0.0 && f.value <= 360.0) {
        let v = short(f.value);
        let m = format!("{v} is not a valid opening; give degrees in (0, 360]");
        return Err(cx.refuse(field, f, v, m));
    }
    Ok(f.value.to_radians())
}

/// Sensor `s` of `[[sensors]]`, its table at `at`; `before` are the ones
/// already read. Names are distinct, the defaulted ones ("sensor N")
/// included.
fn head(cx: &Ctx, s: usize, raw: &RawListedSensor, at: &At, before: &[Sensor]) -> Result<Sensor> {
    let field = |f: &str| format!("sensors[{s}].{f}");
    let name = match &raw.name {
        Some(n) => {
            let t = n.value.trim();
            if t.is_empty() {
                let m = "an empty name; give the sensor a name (e.g. \"front\")".to_string();
                return Err(cx.invalid(field("name"), cx.lines.of(&n.at), m));
            }
            if let Some(k) = before.iter().position(|h| h.name == t) {
                let m = format!(
                    "\"{t}\" is already the name of sensors[{k}]; give each sensor its own name"
                );
                return Err(cx.invalid(field("name"), cx.lines.of(&n.at), m));
            }
            t.to_string()
        }
        None => {
            let name = format!("sensor {s}");
            if let Some(k) = before.iter().position(|h| h.name == name) {
                let m = format!(
                    "this sensor has no name, and its default name \"{name}\" is already the name of sensors[{k}]; give each sensor its own name (name = \"...\")"
                );
                return Err(cx.invalid(field("name"), cx.lines.of(at), m));
            }
            name
        }
    };
    let yaw = match &raw.yaw_deg {
        Some(y) if y.value.is_finite() && y.value.abs() <= 360.0 => y.value.to_radians(),
        Some(y) => {
            let v = short(y.value);
            let m = format!(
                "{v} is not a valid mounting angle; give degrees in [-360, 360], counter-clockwise from the robot's heading"
            );
            return Err(cx.refuse(&field("yaw_deg"), y, v, m));
        }
        None => 0.0,
    };
    let fov = opening(cx, &raw.fov_deg, &field("fov_deg"))?;
    let range = range(cx, &raw.range, &field("range"))?;
    let min_range = match &raw.min_range {
        None => 0.0,
        Some(m) => {
            let bad = if !(m.value.is_finite() && m.value >= 0.0) {
                Some("give a distance >= 0".to_string())
            } else if range.is_some_and(|r| m.value >= r) {
                Some(format!(
                    "it must be below the sensor's range {}",
                    short(range.unwrap_or(0.0))
                ))
            } else {
                None
            };
            if let Some(why) = bad {
                let v = short(m.value);
                let msg = format!("{v} is not a valid min_range: {why}");
                return Err(cx.refuse(&field("min_range"), m, v, msg));
            }
            m.value
        }
    };
    let coord = |g: &Option<Given<f64>>, axis: &str, along: &str| -> Result<f64> {
        let Some(c) = g else { return Ok(0.0) };
        if !(c.value.is_finite() && c.value.abs() <= MAX_OFFSET) {
            let v = short(c.value);
            let m = format!(
                "{v} is not a valid mounting position; give scene units in [-{MAX_OFFSET}, {MAX_OFFSET}] in the robot's frame ({axis} {along}; 0 is the robot's centre)"
            );
            return Err(cx.refuse(&field(axis), c, v, m));
        }
        Ok(c.value)
    };
    let offset = DVec2::new(
        coord(&raw.x, "x", "along the heading")?,
        coord(&raw.y, "y", "to the robot's left")?,
    );
    Ok(Sensor {
        name,
        yaw,
        fov,
        range,
        min_range,
        offset,
    })
}

/// Farthest a sensor may be mounted from the robot's centre along either
/// axis, scene units: far beyond any vehicle, and it keeps the
/// visibility stage's blocks of cells (visibility/offset.rs) bounded.
pub const MAX_OFFSET: f64 = 100.0;

/// `[robot] pan_limit_deg` > 0 turns the sensors about the robot's centre;
/// a sensor mounted off it would turn about the pan unit's own axis,
/// which is not modelled: refused, naming the field.
pub(super) fn refuse_pan_with_offsets(
    cx: &Ctx,
    robot: Option<&Given<f64>>,
    sensors: &Sensors,
) -> Result<()> {
    let (Some(p), Some(s)) = (
        robot.filter(|p| p.value > 0.0),
        sensors.list.iter().position(|h| h.offset != DVec2::ZERO),
    ) else {
        return Ok(());
    };
    let v = short(p.value);
    let m = format!(
        "{v} is not valid with sensors[{s}] (\"{}\") mounted off the robot's centre: the pan of a sensor off its axis is not modelled; give pan_limit_deg = 0, or mount the sensors at x = 0, y = 0",
        sensors.list[s].name
    );
    Err(cx.refuse("robot.pan_limit_deg", p, v, m))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One spelling for every reader: "inf" for an infinite range, degrees
    /// without the rounding of radians, the effective opening alpha - step.
    #[test]
    fn sensors_are_described_once() {
        let one = Sensors::single(None, 90f64.to_radians(), 2);
        assert_eq!(
            one.describe(5.0),
            ["opening 90 deg (effective 85 deg), range inf"]
        );
        let near = |name: &str, yaw: f64, range: Option<f64>| {
            let mut h = one.list[0].clone();
            h.name = name.into();
            h.yaw = yaw.to_radians();
            h.fov = 270f64.to_radians();
            h.range = range;
            h.min_range = if range.is_some() { 0.5 } else { 0.0 };
            h
        };
        let two = Sensors {
            min_landmarks: 2,
            list: vec![near("front", 0.0, Some(8.0)), near("rear", 180.0, None)],
            listed: true,
        };
        assert_eq!(
            two.describe(5.0),
            [
                "front: yaw 0 deg, opening 270 deg (effective 265 deg), range 8 from 0.5",
                "rear: yaw 180 deg, opening 270 deg (effective 265 deg), range inf"
            ]
        );
    }
}
