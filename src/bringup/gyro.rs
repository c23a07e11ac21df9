//! `gyro`: the bring-up check of the gyro alone. Nothing is enabled, nothing moves: a person
//! turns the robot by hand while the heading is watched through the rig's heading source (the
//! same one `drive` and `check` read), whichever gyro the profile names.
//!
//! * watching: for a while, every reading (continuous degrees, rate, update rate, state) goes to
//!   the observer ([`Event::GyroSample`], the live dial), and the report sums it up — samples,
//!   measured update rate, heading, its range, bad packets, the state at the end;
//! * `expect_turn_deg` (`--expect-turn 90`): the person is asked to turn the robot that much
//!   counter-clockwise (seen from above) and hold it; the turn the gyro saw must have the same
//!   sign and about the same size. A turn read backwards is the most common gyro bring-up
//!   mistake (a gyro that counts clockwise, or one mounted upside down) and is fixed by
//!   `gyro.yaw_inverted`; a turn of the wrong size is a gyro whose yaw axis is not vertical.

use std::time::Duration;

use serde::Serialize;

use super::heading::{GyroReading, GyroState};
use super::rig::{Rig, RigError};
use super::{Event, Observer};

/// How often the heading is read.
pub const SAMPLE_EVERY: Duration = Duration::from_millis(10);
/// A turn counts as started past this much.
pub const TURN_STARTED_DEG: f64 = 20.0;
/// A turn counts as held when the heading moved less than this over [`HOLD_FOR`].
pub const HOLD_STILL_DEG: f64 = 1.0;
pub const HOLD_FOR: Duration = Duration::from_secs(1);
/// A hand turn within this of the expected one passes (a person judges a quarter turn by eye).
pub const DEFAULT_TURN_TOLERANCE_DEG: f64 = 15.0;

/// What to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroOptions {
    /// How long to watch (with `expect_turn_deg`: the most to wait for the turn).
    pub duration: Duration,
    /// Ask for a counter-clockwise turn of this many degrees and check it.
    pub expect_turn_deg: Option<f64>,
    pub tolerance_deg: f64,
}

impl Default for GyroOptions {
    fn default() -> Self {
        Self {
            duration: Duration::from_secs(5),
            expect_turn_deg: None,
            tolerance_deg: DEFAULT_TURN_TOLERANCE_DEG,
        }
    }
}

/// The turn check's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurnCheck {
    pub expected_deg: f64,
    /// What the gyro saw (`null`: no turn was seen).
    pub measured_deg: Option<f64>,
    pub passed: bool,
    /// What is wrong and which profile key fixes it.
    pub problem: Option<String>,
}

/// The report (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GyroReport {
    pub schema: u32,
    /// `navx`, `pigeon2`, `canandgyro`, `none`.
    pub kind: String,
    /// Where it was read from.
    pub source: String,
    /// Samples received while watching.
    pub samples: u64,
    /// Samples per second while watching, measured.
    pub rate_hz: Option<f64>,
    /// The heading at the end: degrees, counter-clockwise positive, continuous (the profile's
    /// `gyro.yaw_inverted` applied).
    pub heading_deg: Option<f64>,
    pub min_deg: Option<f64>,
    pub max_deg: Option<f64>,
    /// Packets thrown away (serial gyros).
    pub bad_packets: u64,
    /// The gyro's state at the end (`ok`, `calibrating`, `stale`, `no data`, `disconnected`).
    pub status: GyroState,
    /// Why the state is not `ok`.
    pub detail: Option<String>,
    pub magnetic_disturbance: Option<bool>,
    /// The gyro says its yaw is stable (where it says).
    pub yaw_stable: Option<bool>,
    /// How old the last sample was at the end, seconds.
    pub age_s: Option<f64>,
    pub expect_turn: Option<TurnCheck>,
    /// Seconds watched.
    pub duration_s: f64,
}

impl GyroReport {
    /// The gyro answered, fresh and calibrated, and any turn check passed.
    #[must_use]
    pub fn ok(&self) -> bool {
        self.status == GyroState::Ok && self.expect_turn.as_ref().is_none_or(|t| t.passed)
    }
}

/// What the person at the robot does, for the simulator (on a real robot, nothing: a person
/// does it). Called every sample with the time since the turn was asked for.
pub type Person<'a> = &'a mut dyn FnMut(Duration);

/// Judges a hand turn that should have been `expected` degrees counter-clockwise.
#[must_use]
pub fn judge_turn(
    expected: f64,
    measured: Option<f64>,
    tolerance: f64,
    yaw_inverted: bool,
) -> TurnCheck {
    let Some(m) = measured else {
        return TurnCheck {
            expected_deg: expected,
            measured_deg: None,
            passed: false,
            problem: Some(format!(
                "the gyro saw no turn (less than {TURN_STARTED_DEG}°): did the robot turn? Is \
                 the gyro fixed to the robot?"
            )),
        };
    };
    let flip = if yaw_inverted { "false" } else { "true" };
    let problem = if (m - expected).abs() <= tolerance {
        None
    } else if (m + expected).abs() <= tolerance {
        Some(format!(
            "a {expected:+.0}° (counter-clockwise) turn read {m:+.1}°: the gyro counts the \
             wrong way round; set `gyro.yaw_inverted = {flip}` in the profile's [gyro] table"
        ))
    } else if m.signum() == expected.signum() {
        Some(format!(
            "a {expected:+.0}° turn read {m:+.1}°: the sign is right but the size is not — the \
             gyro's yaw axis is not vertical (mount it flat, or set its mounting: the navX's \
             OmniMount in navXUI, the Pigeon 2's MountPose in Tuner X), or the turn was not \
             {:.0}°",
            expected.abs()
        ))
    } else {
        Some(format!(
            "a {expected:+.0}° turn read {m:+.1}°: wrong sign and size; check \
             `gyro.yaw_inverted` ({flip} would flip it) and how the gyro is mounted"
        ))
    };
    TurnCheck {
        expected_deg: expected,
        measured_deg: Some(m),
        passed: problem.is_none(),
        problem,
    }
}

/// Watches the gyro (see the [module docs](self)).
#[allow(clippy::too_many_lines)] // one loop: watch, track, ask, judge
pub fn watch(
    rig: &mut Rig<'_>,
    opts: &GyroOptions,
    obs: &mut dyn Observer,
    person: Person<'_>,
) -> Result<GyroReport, RigError> {
    let kind = rig.gyro().kind.to_string();
    let source = rig
        .gyro_details()
        .map_or_else(|| "no gyro source".to_string(), |(d, _)| d);
    obs.event(&Event::Phase {
        name: "gyro",
        detail: format!("watching {source}; nothing moves"),
    });
    let t0 = rig.now();
    let mut last: GyroReading = rig.gyro();
    let samples0 = last.samples;
    // (time, sample count) of the first and the latest new sample.
    let mut first_new: Option<(Duration, u64)> = None;
    let mut last_new: Option<(Duration, u64)> = None;
    let mut prev_samples = last.samples;
    let (mut min, mut max): (Option<f64>, Option<f64>) = (None, None);
    let mut start_heading: Option<f64> = None;
    let mut asked_at: Option<Duration> = None;
    let mut turn_started = false;
    // (time, heading) history for the hold-still test.
    let mut recent: std::collections::VecDeque<(Duration, f64)> = std::collections::VecDeque::new();
    let mut measured: Option<f64> = None;
    loop {
        let now = rig.now();
        let elapsed = now.saturating_sub(t0);
        if elapsed >= opts.duration {
            break;
        }
        match rig.pump(SAMPLE_EVERY) {
            Ok(()) => {}
            Err(RigError::Stopped(_)) => break,
            Err(e) => return Err(e),
        }
        let g = rig.gyro();
        let now = rig.now();
        if g.samples > prev_samples {
            prev_samples = g.samples;
            first_new.get_or_insert((now, g.samples));
            last_new = Some((now, g.samples));
        }
        if let Some(h) = g.heading_rad.map(f64::to_degrees)
            && g.state == GyroState::Ok
        {
            min = Some(min.map_or(h, |m| m.min(h)));
            max = Some(max.map_or(h, |m| m.max(h)));
            if let Some(expected) = opts.expect_turn_deg {
                let start = *start_heading.get_or_insert_with(|| {
                    obs.event(&Event::Phase {
                        name: "turn",
                        detail: format!(
                            "turn the robot {:.0}° {} (seen from above) by hand, then hold it still",
                            expected.abs(),
                            if expected >= 0.0 {
                                "COUNTER-CLOCKWISE (to the left)"
                            } else {
                                "CLOCKWISE (to the right)"
                            }
                        ),
                    });
                    h
                });
                let at = *asked_at.get_or_insert(now);
                person(now.saturating_sub(at));
                let turned = h - start;
                if !turn_started && turned.abs() >= TURN_STARTED_DEG {
                    turn_started = true;
                }
                recent.push_back((now, h));
                while recent
                    .front()
                    .is_some_and(|&(t, _)| now.saturating_sub(t) > HOLD_FOR)
                {
                    recent.pop_front();
                }
                let span = recent
                    .front()
                    .map_or(Duration::ZERO, |&(t, _)| now.saturating_sub(t));
                let (lo, hi) = recent
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, v)| {
                        (a.min(v), b.max(v))
                    });
                if turn_started && span + SAMPLE_EVERY >= HOLD_FOR && hi - lo < HOLD_STILL_DEG {
                    measured = Some(turned);
                    obs.event(&Event::GyroSample {
                        elapsed: now.saturating_sub(t0),
                        reading: &g,
                        min_deg: min,
                        max_deg: max,
                    });
                    last = g;
                    break;
                }
            }
        }
        obs.event(&Event::GyroSample {
            elapsed: now.saturating_sub(t0),
            reading: &g,
            min_deg: min,
            max_deg: max,
        });
        last = g;
    }
    let end = rig.now();
    let rate_hz = match (first_new, last_new) {
        (Some((ta, na)), Some((tb, nb))) if tb > ta => {
            Some((nb - na) as f64 / tb.saturating_sub(ta).as_secs_f64())
        }
        _ => None,
    };
    let expect_turn = opts.expect_turn_deg.map(|e| {
        let m = measured.or_else(|| {
            // No hold seen: judge what was turned by the end, if a turn started.
            turn_started
                .then(|| {
                    last.heading_rad
                        .map(f64::to_degrees)
                        .zip(start_heading)
                        .map(|(h, s)| h - s)
                })
                .flatten()
        });
        judge_turn(e, m, opts.tolerance_deg, rig.profile.gyro.yaw_inverted)
    });
    Ok(GyroReport {
        schema: 1,
        kind,
        source,
        samples: last.samples.saturating_sub(samples0),
        rate_hz,
        heading_deg: last.heading_rad.map(f64::to_degrees),
        min_deg: min,
        max_deg: max,
        bad_packets: last.bad_packets,
        status: last.state,
        detail: last.detail.clone(),
        magnetic_disturbance: last.magnetic_disturbance,
        yaw_stable: last.yaw_stable,
        age_s: last.age_s,
        expect_turn,
        duration_s: end.saturating_sub(t0).as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_backwards_turn_names_yaw_inverted_and_the_value_that_fixes_it() {
        let ok = judge_turn(90.0, Some(84.0), 15.0, false);
        assert!(ok.passed && ok.problem.is_none());
        let backwards = judge_turn(90.0, Some(-88.0), 15.0, false);
        assert!(!backwards.passed);
        let p = backwards.problem.unwrap();
        assert!(p.contains("gyro.yaw_inverted = true"), "{p}");
        let p = judge_turn(90.0, Some(-88.0), 15.0, true).problem.unwrap();
        assert!(p.contains("gyro.yaw_inverted = false"), "{p}");
        let tilted = judge_turn(90.0, Some(45.0), 15.0, false).problem.unwrap();
        assert!(
            tilted.contains("not vertical") && tilted.contains("MountPose"),
            "{tilted}"
        );
        let none = judge_turn(90.0, None, 15.0, false);
        assert!(!none.passed && none.problem.unwrap().contains("no turn"));
    }
}
