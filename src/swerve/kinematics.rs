//! Swerve kinematics for N modules at arbitrary positions, and wheel-speed desaturation.
//!
//! WPILib `SwerveDriveKinematics` (2026 branch; SWERVE.md §2.2). The inverse model for module
//! `i` at `(xᵢ, yᵢ)` turning about a centre of rotation `(cx, cy)` is
//! `vᵢ = (vx − ω·(yᵢ − cy), vy + ω·(xᵢ − cx))`; the forward model is its least-squares
//! (pseudo-inverse) solution about the robot centre. Storage is fixed-size (up to
//! [`MAX_MODULES`]), so nothing here allocates, ever.

use thiserror::Error;

use super::geometry::{Rotation2d, Translation2d, Twist2d};
use super::state::{ChassisSpeeds, SwerveModulePosition, SwerveModuleState};

/// Most modules a [`SwerveKinematics`] holds. FRC swerve robots have 4 (a few have 3 or 6).
pub const MAX_MODULES: usize = 8;

/// Below this wheel speed (m/s) a module keeps its previous heading instead of taking
/// `atan2` of a near-zero vector (WPILib's 1e-6; the seed's `Constants.SMALL`).
pub const HEADING_HOLD_SPEED: f64 = 1e-6;

/// Why a set of module positions cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    #[error("a swerve drive needs at least 2 modules, got {0}")]
    TooFewModules(usize),
    #[error("at most {MAX_MODULES} modules are supported, got {0}")]
    TooManyModules(usize),
    #[error("module {index} has a non-finite position ({x}, {y})")]
    NonFinite { index: usize, x: f64, y: f64 },
    #[error(
        "the modules are all at (nearly) the same point; their positions cannot determine rotation"
    )]
    Coincident,
}

/// Kinematics of one swerve drivetrain: module positions (robot frame, metres, in a fixed module
/// order used everywhere) and the remembered module headings.
///
/// The only state is the headings: when a module's commanded speed is (nearly) zero it keeps
/// pointing where it last pointed (WPILib `m_moduleHeadings`, `testConserveWheelAngle`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwerveKinematics {
    n: usize,
    modules: [Translation2d; MAX_MODULES],
    headings: [Rotation2d; MAX_MODULES],
    /// `(AᵀA)⁻¹` for the inverse matrix `A` built about the robot centre; the forward solution
    /// is `(AᵀA)⁻¹ Aᵀ v`, the pseudo-inverse WPILib uses (A has full column rank).
    ata_inv: [[f64; 3]; 3],
}

impl SwerveKinematics {
    /// Kinematics for modules at `positions` (robot frame, metres). All headings start at 0.
    pub fn new(positions: &[Translation2d]) -> Result<Self, KinematicsError> {
        let n = positions.len();
        if n < 2 {
            return Err(KinematicsError::TooFewModules(n));
        }
        if n > MAX_MODULES {
            return Err(KinematicsError::TooManyModules(n));
        }
        let mut modules = [Translation2d::ZERO; MAX_MODULES];
        let (mut sx, mut sy, mut srr) = (0.0, 0.0, 0.0);
        for (i, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(KinematicsError::NonFinite {
                    index: i,
                    x: p.x,
                    y: p.y,
                });
            }
            modules[i] = *p;
            sx += p.x;
            sy += p.y;
            srr += p.x * p.x + p.y * p.y;
        }
        let nf = n as f64;
        // Spread Σ|rᵢ − r̄|² = (n·Σ|r|² − Σx² − Σy²)/n; zero iff the modules coincide.
        let spread = srr - (sx * sx + sy * sy) / nf;
        if spread <= 1e-12 {
            return Err(KinematicsError::Coincident);
        }
        // AᵀA = [[n, 0, −Σy], [0, n, Σx], [−Σy, Σx, Σ|r|²]]; invert by cofactors.
        let m = [[nf, 0.0, -sy], [0.0, nf, sx], [-sy, sx, srr]];
        let ata_inv = invert3(&m).ok_or(KinematicsError::Coincident)?;
        Ok(Self {
            n,
            modules,
            headings: [Rotation2d::ZERO; MAX_MODULES],
            ata_inv,
        })
    }

    /// Number of modules.
    #[must_use]
    pub const fn len(&self) -> usize {
        self.n
    }

    /// Never true: a drivetrain has at least 2 modules.
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Module positions, in module order.
    #[must_use]
    pub fn modules(&self) -> &[Translation2d] {
        &self.modules[..self.n]
    }

    /// The remembered module headings (the angle each module is held at when its speed is zero).
    #[must_use]
    pub fn headings(&self) -> &[Rotation2d] {
        &self.headings[..self.n]
    }

    /// Sets the remembered headings (WPILib `resetHeadings`), for example from the absolute
    /// encoders at startup so a zero command leaves every wheel where it is.
    ///
    /// # Panics
    /// If `headings.len()` differs from the module count.
    pub fn reset_headings(&mut self, headings: &[Rotation2d]) {
        assert_eq!(headings.len(), self.n, "one heading per module");
        self.headings[..self.n].copy_from_slice(headings);
    }

    /// Inverse kinematics about the robot centre: each module's speed and angle for `speeds`.
    /// See [`SwerveKinematics::to_module_states_about`].
    ///
    /// # Panics
    /// If `out.len()` differs from the module count.
    pub fn to_module_states(&mut self, speeds: ChassisSpeeds, out: &mut [SwerveModuleState]) {
        self.to_module_states_about(speeds, Translation2d::ZERO, out);
    }

    /// Inverse kinematics about the centre of rotation `cor` (robot frame, metres).
    ///
    /// Speeds are non-negative (`hypot`) and angles come from `atan2`, as in WPILib. A module
    /// whose speed is at most [`HEADING_HOLD_SPEED`] keeps its remembered heading; an exactly zero
    /// command gives speed 0 and the remembered heading for every module. Non-finite speeds are
    /// treated as a zero command, so NaN never reaches a motor controller.
    ///
    /// # Panics
    /// If `out.len()` differs from the module count.
    pub fn to_module_states_about(
        &mut self,
        speeds: ChassisSpeeds,
        cor: Translation2d,
        out: &mut [SwerveModuleState],
    ) {
        assert_eq!(out.len(), self.n, "one output state per module");
        let zero = (speeds.vx == 0.0 && speeds.vy == 0.0 && speeds.omega == 0.0)
            || !speeds.is_finite()
            || !cor.is_finite();
        for (i, o) in out.iter_mut().enumerate() {
            if zero {
                *o = SwerveModuleState::new(0.0, self.headings[i]);
                continue;
            }
            let p = self.modules[i];
            let x = speeds.vx - speeds.omega * (p.y - cor.y);
            let y = speeds.vy + speeds.omega * (p.x - cor.x);
            let speed = x.hypot(y);
            let angle = if speed > HEADING_HOLD_SPEED {
                Rotation2d::from_xy(x, y)
            } else {
                self.headings[i]
            };
            self.headings[i] = angle;
            *o = SwerveModuleState::new(speed, angle);
        }
    }

    /// Inverse kinematics into an array, for callers that know the module count at compile time.
    ///
    /// # Panics
    /// If `N` differs from the module count.
    pub fn module_states<const N: usize>(
        &mut self,
        speeds: ChassisSpeeds,
        cor: Translation2d,
    ) -> [SwerveModuleState; N] {
        let mut out = [SwerveModuleState::default(); N];
        self.to_module_states_about(speeds, cor, &mut out);
        out
    }

    /// Forward kinematics: the chassis speeds that best explain the module states (least squares,
    /// about the robot centre).
    ///
    /// # Panics
    /// If `states.len()` differs from the module count.
    #[must_use]
    pub fn to_chassis_speeds(&self, states: &[SwerveModuleState]) -> ChassisSpeeds {
        assert_eq!(states.len(), self.n, "one state per module");
        let [vx, vy, omega] = self.solve(states.iter().map(|s| s.velocity()));
        ChassisSpeeds::new(vx, vy, omega)
    }

    /// The robot's twist from each module's travelled distance and direction over one interval
    /// (WPILib `toTwist2d(deltas)`: the same least squares applied to `(d·cos θ, d·sin θ)`).
    ///
    /// # Panics
    /// If `deltas.len()` differs from the module count.
    #[must_use]
    pub fn to_twist(&self, deltas: &[SwerveModulePosition]) -> Twist2d {
        assert_eq!(deltas.len(), self.n, "one delta per module");
        let [dx, dy, dtheta] = self.solve(
            deltas
                .iter()
                .map(|d| Translation2d::from_polar(d.distance_m, d.angle)),
        );
        Twist2d::new(dx, dy, dtheta)
    }

    /// The twist between two sets of module positions (WPILib `toTwist2d(start, end)`: distance
    /// `end − start` along `end`'s angle).
    ///
    /// # Panics
    /// If either slice's length differs from the module count.
    #[must_use]
    pub fn to_twist_between(
        &self,
        start: &[SwerveModulePosition],
        end: &[SwerveModulePosition],
    ) -> Twist2d {
        assert_eq!(start.len(), self.n, "one start position per module");
        assert_eq!(end.len(), self.n, "one end position per module");
        let [dx, dy, dtheta] = self.solve(
            start
                .iter()
                .zip(end)
                .map(|(s, e)| Translation2d::from_polar(e.distance_m - s.distance_m, e.angle)),
        );
        Twist2d::new(dx, dy, dtheta)
    }

    /// `(AᵀA)⁻¹ Aᵀ v` for per-module velocity vectors `v` in module order.
    fn solve(&self, v: impl Iterator<Item = Translation2d>) -> [f64; 3] {
        let mut b = [0.0; 3];
        for (p, vi) in self.modules[..self.n].iter().zip(v) {
            b[0] += vi.x;
            b[1] += vi.y;
            b[2] += -p.y * vi.x + p.x * vi.y;
        }
        let m = &self.ata_inv;
        [
            m[0][0] * b[0] + m[0][1] * b[1] + m[0][2] * b[2],
            m[1][0] * b[0] + m[1][1] * b[1] + m[1][2] * b[2],
            m[2][0] * b[0] + m[2][1] * b[1] + m[2][2] * b[2],
        ]
    }
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    if det.abs() < f64::MIN_POSITIVE || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    Some([
        [
            c00 * inv,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv,
        ],
        [
            c01 * inv,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv,
        ],
        [
            c02 * inv,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv,
        ],
    ])
}

/// WPILib `desaturateWheelSpeeds(states, maxModuleSpeed)` (SWERVE.md §2.2, simple overload): if
/// any module is faster than `max_speed` (by absolute value — allwpilib #5268), scale every speed
/// by the same factor so the fastest is exactly `max_speed`. Ratios and signs are kept.
/// Returns the scale applied (1 when nothing changed).
pub fn desaturate(states: &mut [SwerveModuleState], max_speed: f64) -> f64 {
    let real_max = max_abs_speed(states);
    if real_max > max_speed && real_max.is_finite() && max_speed >= 0.0 {
        for s in states.iter_mut() {
            s.speed_mps = s.speed_mps / real_max * max_speed;
        }
        max_speed / real_max
    } else {
        1.0
    }
}

/// WPILib's smooth `desaturateWheelSpeeds(states, desiredChassisSpeeds, maxModule,
/// maxTranslation, maxRotation)` (SWERVE.md §2.2, allwpilib PR #4516): the fastest module is
/// capped at `k · max_module` where `k = max(|v|/max_translation, |ω|/max_rotation)`, so the
/// stick's magnitude maps to wheel speed even at the edge of the stick. Unchanged if either limit
/// or every speed is zero. Returns the scale applied.
pub fn desaturate_smooth(
    states: &mut [SwerveModuleState],
    desired: ChassisSpeeds,
    max_module: f64,
    max_translation: f64,
    max_rotation: f64,
) -> f64 {
    let real_max = max_abs_speed(states);
    if max_translation == 0.0 || max_rotation == 0.0 || real_max == 0.0 || !real_max.is_finite() {
        return 1.0;
    }
    let k_t = desired.translation_speed() / max_translation;
    let k_r = desired.omega.abs() / max_rotation;
    let k = k_t.max(k_r);
    let scale = (k * max_module / real_max).min(1.0);
    if !scale.is_finite() {
        return 1.0;
    }
    for s in states.iter_mut() {
        s.speed_mps *= scale;
    }
    scale
}

fn max_abs_speed(states: &[SwerveModuleState]) -> f64 {
    states.iter().fold(0.0_f64, |m, s| m.max(s.speed_mps.abs()))
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // the scales and speeds compared are exact by construction
mod tests {
    use super::*;

    #[test]
    fn rejects_unusable_module_sets() {
        let p = Translation2d::new(0.3, 0.3);
        assert_eq!(
            SwerveKinematics::new(&[p]),
            Err(KinematicsError::TooFewModules(1))
        );
        assert_eq!(
            SwerveKinematics::new(&[p; 9]),
            Err(KinematicsError::TooManyModules(9))
        );
        assert_eq!(
            SwerveKinematics::new(&[p, p, p]),
            Err(KinematicsError::Coincident)
        );
        assert!(matches!(
            SwerveKinematics::new(&[p, Translation2d::new(f64::NAN, 0.0)]),
            Err(KinematicsError::NonFinite { index: 1, .. })
        ));
        // Two modules are enough (WPILib's minimum), and a three-module robot works.
        assert!(SwerveKinematics::new(&[p, -p]).is_ok());
        let tri = [
            Translation2d::new(0.3, 0.0),
            Translation2d::new(-0.15, 0.26),
            Translation2d::new(-0.15, -0.26),
        ];
        let mut k = SwerveKinematics::new(&tri).unwrap();
        let s = k.module_states::<3>(ChassisSpeeds::new(0.5, -0.2, 1.1), Translation2d::ZERO);
        let back = k.to_chassis_speeds(&s);
        assert!((back.vx - 0.5).abs() < 1e-12 && (back.vy + 0.2).abs() < 1e-12);
        assert!((back.omega - 1.1).abs() < 1e-12);
    }

    #[test]
    #[should_panic(expected = "one output state per module")]
    fn wrong_output_length_panics() {
        let mut k =
            SwerveKinematics::new(&[Translation2d::new(0.3, 0.3), Translation2d::new(-0.3, -0.3)])
                .unwrap();
        let mut out = [SwerveModuleState::default(); 3];
        k.to_module_states(ChassisSpeeds::new(1.0, 0.0, 0.0), &mut out);
    }

    fn square() -> SwerveKinematics {
        SwerveKinematics::new(&crate::swerve::constants::rectangle_modules(0.6, 0.5)).unwrap()
    }

    #[test]
    fn accessors_report_the_modules_and_the_remembered_headings() {
        let positions = crate::swerve::constants::rectangle_modules(0.6, 0.5);
        let mut k = square();
        assert_eq!((k.len(), k.is_empty()), (4, false));
        assert_eq!(k.modules(), &positions[..]);
        assert_eq!(k.headings(), &[Rotation2d::ZERO; 4][..]);
        // Turning in place points every module a different way, and the kinematics remember it.
        let s = k.module_states::<4>(ChassisSpeeds::new(0.0, 0.0, 1.0), Translation2d::ZERO);
        let angles: Vec<Rotation2d> = s.iter().map(|m| m.angle).collect();
        assert!(angles[0] != angles[1] && angles[0] != angles[3]);
        assert_eq!(k.headings(), &angles[..]);
    }

    /// SWERVE.md §2.2 (WPILib `SwerveDriveKinematics.toSwerveModuleStates`): a module whose speed
    /// is at most 1e-6 keeps its previous heading, at exactly 1e-6 too.
    #[test]
    fn a_module_at_exactly_the_hold_speed_keeps_its_heading() {
        let mut k = square();
        k.reset_headings(&[Rotation2d::CCW_90; 4]);
        let still = k.module_states::<4>(
            ChassisSpeeds::new(HEADING_HOLD_SPEED, 0.0, 0.0),
            Translation2d::ZERO,
        );
        for m in still {
            assert_eq!(
                (m.speed_mps, m.angle),
                (HEADING_HOLD_SPEED, Rotation2d::CCW_90)
            );
        }
        let moving = k.module_states::<4>(
            ChassisSpeeds::new(2.0 * HEADING_HOLD_SPEED, 0.0, 0.0),
            Translation2d::ZERO,
        );
        for m in moving {
            assert_eq!(m.angle, Rotation2d::ZERO);
        }
    }

    /// Positions whose squares overflow f64 give a NaN `AᵀA`: refused, never a kinematics whose
    /// forward solution is NaN.
    #[test]
    fn positions_too_large_for_the_arithmetic_are_refused() {
        let far = [
            Translation2d::new(1e200, 1e200),
            Translation2d::new(-1e200, -1e200),
        ];
        assert!(SwerveKinematics::new(&far).is_err());
    }

    fn speeds(v: &[f64]) -> Vec<SwerveModuleState> {
        v.iter()
            .map(|&s| SwerveModuleState::new(s, Rotation2d::ZERO))
            .collect()
    }

    /// WPILib's smooth `desaturateWheelSpeeds` returns early, changing nothing, when either
    /// attainable maximum is 0 or every wheel is still (SWERVE.md §2.2); and a wheel speed that
    /// is not finite is left to the caller instead of turning every speed into NaN.
    #[test]
    fn smooth_desaturation_changes_nothing_without_limits_or_finite_speeds() {
        // Without the guard, a 0 limit gives 0/0 = NaN for the other axis, which f64::max
        // ignores, and the slow command would scale the wheels down.
        let mut s = speeds(&[2.0, -1.0]);
        let slow_turn = ChassisSpeeds::new(0.0, 0.0, 0.5);
        assert_eq!(desaturate_smooth(&mut s, slow_turn, 4.0, 0.0, 10.0), 1.0);
        assert_eq!(s, speeds(&[2.0, -1.0]));
        let slow_drive = ChassisSpeeds::new(0.5, 0.0, 0.0);
        assert_eq!(desaturate_smooth(&mut s, slow_drive, 4.0, 4.0, 0.0), 1.0);
        assert_eq!(s, speeds(&[2.0, -1.0]));
        let mut wild = speeds(&[f64::INFINITY, 1.0]);
        assert_eq!(
            desaturate_smooth(&mut wild, slow_drive, 4.0, 4.0, 10.0),
            1.0
        );
        assert_eq!(wild[1].speed_mps, 1.0);
        // With limits and finite speeds the same slow command does scale (the guard is not all).
        assert!(desaturate_smooth(&mut s, slow_drive, 4.0, 4.0, 10.0) < 1.0);
    }

    /// WPILib scales only when the fastest wheel is *faster* than the limit (`realMax > max`):
    /// at exactly the limit the states are untouched, bit for bit (2.9 / 4.5 · 4.5 would be
    /// 2.8999999999999995).
    #[test]
    fn desaturate_at_exactly_the_limit_changes_nothing() {
        let mut s = speeds(&[4.5, 2.9, -4.5]);
        assert_eq!(desaturate(&mut s, 4.5), 1.0);
        assert_eq!(s, speeds(&[4.5, 2.9, -4.5]));
    }
}
