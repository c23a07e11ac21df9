//! Planar geometry in WPILib's frame: +x forward, +y left, counter-clockwise positive.
//!
//! The types and their algebra follow WPILib's `edu.wpi.first.math.geometry` (2026 branch;
//! SWERVE.md §2.1 and §2.5): [`Translation2d`], [`Rotation2d`], [`Pose2d`] and [`Twist2d`] with the
//! pose exponential and logarithm. Everything is `Copy`, allocation-free and panic-free.

use core::ops::{Add, Div, Mul, Neg, Sub};

/// Tolerance WPILib uses for `Rotation2d`, `Translation2d` and `Pose2d` equality (SWERVE.md §2.1).
pub const EQ_EPSILON: f64 = 1e-9;

/// Wraps an angle in radians into `[-π, π]` (exactly: `atan2(sin a, cos a)`).
///
/// Non-finite input gives NaN.
#[must_use]
pub fn wrap_radians(a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    s.atan2(c)
}

/// Wraps radians into `(-π, π]` arithmetically; values already in range are returned untouched
/// (so a held heading never drifts by a rounding step). Non-finite input gives NaN.
#[must_use]
pub fn wrap_pi(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
}

/// Wraps rotations into `[0, 1)` (an absolute encoder's range).
#[must_use]
pub fn wrap_unit(r: f64) -> f64 {
    let w = r.rem_euclid(1.0);
    if w >= 1.0 { 0.0 } else { w }
}

/// Wraps an angle in degrees into `(-180, 180]` arithmetically (no trigonometry, so whole degrees
/// stay whole: `wrap_degrees(-180.0) == 180.0`).
#[must_use]
pub fn wrap_degrees(d: f64) -> f64 {
    let r = (d + 180.0).rem_euclid(360.0) - 180.0;
    if r <= -180.0 { r + 360.0 } else { r }
}

/// A 2-D vector / point in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Translation2d {
    pub x: f64,
    pub y: f64,
}

impl Translation2d {
    /// The origin.
    pub const ZERO: Self = Self { x: 0.0, y: 0.0 };

    /// A translation from its components.
    #[must_use]
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// A translation of length `distance` in direction `angle`.
    #[must_use]
    pub fn from_polar(distance: f64, angle: Rotation2d) -> Self {
        Self::new(distance * angle.cos(), distance * angle.sin())
    }

    /// Euclidean length.
    #[must_use]
    pub fn norm(self) -> f64 {
        self.x.hypot(self.y)
    }

    /// Distance to another point.
    #[must_use]
    pub fn distance(self, other: Self) -> f64 {
        (self - other).norm()
    }

    /// Direction of the vector (`Rotation2d(x, y)`; the zero vector gives 0).
    #[must_use]
    pub fn angle(self) -> Rotation2d {
        Rotation2d::from_xy(self.x, self.y)
    }

    /// The vector rotated counter-clockwise by `r`.
    #[must_use]
    pub fn rotate_by(self, r: Rotation2d) -> Self {
        Self::new(
            self.x * r.cos() - self.y * r.sin(),
            self.x * r.sin() + self.y * r.cos(),
        )
    }

    /// WPILib's equality: both components within [`EQ_EPSILON`].
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        (self.x - other.x).abs() < EQ_EPSILON && (self.y - other.y).abs() < EQ_EPSILON
    }

    /// Both components finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Translation2d {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Translation2d {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y)
    }
}

impl Neg for Translation2d {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y)
    }
}

impl Mul<f64> for Translation2d {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        Self::new(self.x * k, self.y * k)
    }
}

impl Div<f64> for Translation2d {
    type Output = Self;
    fn div(self, k: f64) -> Self {
        Self::new(self.x / k, self.y / k)
    }
}

/// A rotation, stored as its cosine and sine (always on the unit circle).
///
/// Unlike WPILib's Java `Rotation2d(double)`, which keeps the raw value (so `Rotation2d(3π/2)`
/// reports 270°), [`Rotation2d::radians`] is always normalised into `[-π, π]`. Equality follows
/// WPILib (`hypot(Δcos, Δsin) < 1e-9`, [`Rotation2d::approx_eq`]), under which 270° and −90° are
/// the same rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation2d {
    cos: f64,
    sin: f64,
}

impl Default for Rotation2d {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Rotation2d {
    /// No rotation (pointing along +x).
    pub const ZERO: Self = Self { cos: 1.0, sin: 0.0 };
    /// Half a turn.
    pub const PI: Self = Self {
        cos: -1.0,
        sin: 0.0,
    };
    /// A quarter turn counter-clockwise (+y).
    pub const CCW_90: Self = Self { cos: 0.0, sin: 1.0 };
    /// A quarter turn clockwise (−y).
    pub const CW_90: Self = Self {
        cos: 0.0,
        sin: -1.0,
    };

    /// A rotation of `radians` (any value; it is reduced onto the unit circle).
    #[must_use]
    pub fn from_radians(radians: f64) -> Self {
        let (sin, cos) = radians.sin_cos();
        Self { cos, sin }
    }

    /// A rotation of `degrees`.
    #[must_use]
    pub fn from_degrees(degrees: f64) -> Self {
        Self::from_radians(degrees.to_radians())
    }

    /// The direction of the vector `(x, y)`, normalised. Like WPILib, a vector shorter than 1e-6
    /// gives the zero rotation (its direction is meaningless).
    #[must_use]
    pub fn from_xy(x: f64, y: f64) -> Self {
        let m = x.hypot(y);
        if m > 1e-6 {
            Self {
                cos: x / m,
                sin: y / m,
            }
        } else {
            Self::ZERO
        }
    }

    /// The angle in radians, in `[-π, π]`.
    #[must_use]
    pub fn radians(self) -> f64 {
        self.sin.atan2(self.cos)
    }

    /// The angle in degrees, in `[-180, 180]`.
    #[must_use]
    pub fn degrees(self) -> f64 {
        self.radians().to_degrees()
    }

    /// Cosine of the angle.
    #[must_use]
    pub const fn cos(self) -> f64 {
        self.cos
    }

    /// Sine of the angle.
    #[must_use]
    pub const fn sin(self) -> f64 {
        self.sin
    }

    /// Tangent of the angle.
    #[must_use]
    pub fn tan(self) -> f64 {
        self.sin / self.cos
    }

    /// `self` followed by `other` (angles add), renormalised like WPILib's `rotateBy`.
    #[must_use]
    pub fn rotate_by(self, other: Self) -> Self {
        Self::from_xy(
            self.cos * other.cos - self.sin * other.sin,
            self.cos * other.sin + self.sin * other.cos,
        )
    }

    /// The inverse rotation.
    #[must_use]
    pub const fn inverse(self) -> Self {
        Self {
            cos: self.cos,
            sin: -self.sin,
        }
    }

    /// WPILib's equality: `hypot(Δcos, Δsin) < 1e-9`.
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        (self.cos - other.cos).hypot(self.sin - other.sin) < EQ_EPSILON
    }

    /// Both components finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.cos.is_finite() && self.sin.is_finite()
    }
}

impl Add for Rotation2d {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        self.rotate_by(o)
    }
}

impl Sub for Rotation2d {
    type Output = Self;
    /// `self − o`, normalised: the signed smallest angle from `o` to `self`.
    fn sub(self, o: Self) -> Self {
        self.rotate_by(o.inverse())
    }
}

impl Neg for Rotation2d {
    type Output = Self;
    fn neg(self) -> Self {
        self.inverse()
    }
}

/// A position and heading on the field (or relative to another pose).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2d {
    pub translation: Translation2d,
    pub rotation: Rotation2d,
}

impl Pose2d {
    /// The origin, facing +x.
    pub const ZERO: Self = Self {
        translation: Translation2d::ZERO,
        rotation: Rotation2d::ZERO,
    };

    /// A pose from its parts.
    #[must_use]
    pub const fn new(translation: Translation2d, rotation: Rotation2d) -> Self {
        Self {
            translation,
            rotation,
        }
    }

    /// A pose from x, y (metres) and a heading in radians.
    #[must_use]
    pub fn from_xy_radians(x: f64, y: f64, radians: f64) -> Self {
        Self::new(Translation2d::new(x, y), Rotation2d::from_radians(radians))
    }

    /// x in metres.
    #[must_use]
    pub const fn x(self) -> f64 {
        self.translation.x
    }

    /// y in metres.
    #[must_use]
    pub const fn y(self) -> f64 {
        self.translation.y
    }

    /// This pose moved by `t`, expressed in this pose's own frame (WPILib `Pose2d.transformBy`,
    /// which is what `Pose2d.plus(Transform2d)` does).
    #[must_use]
    pub fn transform_by(self, t: Self) -> Self {
        Self::new(
            self.translation + t.translation.rotate_by(self.rotation),
            t.rotation.rotate_by(self.rotation),
        )
    }

    /// This pose expressed in the frame of `origin` (WPILib `relativeTo`).
    #[must_use]
    pub fn relative_to(self, origin: Self) -> Self {
        Self::new(
            (self.translation - origin.translation).rotate_by(origin.rotation.inverse()),
            self.rotation - origin.rotation,
        )
    }

    /// The pose exponential: follow `twist` (a constant-curvature arc) from this pose.
    ///
    /// WPILib `Pose2d.exp` (SWERVE.md §2.5): for `|dθ| < 1e-9` the Taylor terms
    /// `s = 1 − dθ²/6`, `c = dθ/2` replace `sin dθ/dθ` and `(1 − cos dθ)/dθ`.
    #[must_use]
    pub fn exp(self, twist: Twist2d) -> Self {
        let (dx, dy, dtheta) = (twist.dx, twist.dy, twist.dtheta);
        let (sin_t, cos_t) = dtheta.sin_cos();
        let (s, c) = if dtheta.abs() < 1e-9 {
            (1.0 - dtheta * dtheta / 6.0, 0.5 * dtheta)
        } else {
            (sin_t / dtheta, (1.0 - cos_t) / dtheta)
        };
        let transform = Self::new(
            Translation2d::new(dx * s - dy * c, dx * c + dy * s),
            Rotation2d::from_xy(cos_t, sin_t),
        );
        self.transform_by(transform)
    }

    /// The pose logarithm: the twist that takes this pose to `end` along a constant-curvature arc.
    ///
    /// WPILib `Pose2d.log` (SWERVE.md §2.5), including the `hypot(h, half)` factor that undoes
    /// the normalisation of `Rotation2d(h, −half)`; copies that drop it are caught by the
    /// `twist_log_hypot_bug_detector` vector test.
    #[must_use]
    pub fn log(self, end: Self) -> Twist2d {
        let t = end.relative_to(self);
        let dtheta = t.rotation.radians();
        let half = dtheta / 2.0;
        let cm1 = t.rotation.cos() - 1.0;
        let h = if cm1.abs() < 1e-9 {
            1.0 - dtheta * dtheta / 12.0
        } else {
            -(half * t.rotation.sin()) / cm1
        };
        let tr = t.translation.rotate_by(Rotation2d::from_xy(h, -half)) * h.hypot(half);
        Twist2d::new(tr.x, tr.y, dtheta)
    }

    /// WPILib's equality: translation and rotation within their tolerances.
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        self.translation.approx_eq(other.translation) && self.rotation.approx_eq(other.rotation)
    }
}

/// A change in pose along a constant-curvature arc, in the starting pose's frame: forward `dx`,
/// left `dy` (metres) and counter-clockwise `dtheta` (radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist2d {
    pub dx: f64,
    pub dy: f64,
    pub dtheta: f64,
}

impl Twist2d {
    /// A twist from its components.
    #[must_use]
    pub const fn new(dx: f64, dy: f64, dtheta: f64) -> Self {
        Self { dx, dy, dtheta }
    }

    /// The twist scaled by `k` (for example a velocity times a period).
    #[must_use]
    pub fn scaled(self, k: f64) -> Self {
        Self::new(self.dx * k, self.dy * k, self.dtheta * k)
    }

    /// WPILib's equality: every component within 1e-9.
    #[must_use]
    pub fn approx_eq(self, other: Self) -> bool {
        (self.dx - other.dx).abs() < EQ_EPSILON
            && (self.dy - other.dy).abs() < EQ_EPSILON
            && (self.dtheta - other.dtheta).abs() < EQ_EPSILON
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact values are the point of these tests
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn wrap_degrees_range() {
        assert_eq!(wrap_degrees(180.0), 180.0);
        assert_eq!(wrap_degrees(-180.0), 180.0);
        assert_eq!(wrap_degrees(-358.0), 2.0);
        assert_eq!(wrap_degrees(540.0), 180.0);
        assert_eq!(wrap_degrees(-90.0), -90.0);
    }

    #[test]
    fn rotation_normalises() {
        assert!((Rotation2d::from_radians(3.0 * PI / 2.0).degrees() + 90.0).abs() < 1e-12);
        assert!(Rotation2d::from_degrees(270.0).approx_eq(Rotation2d::from_degrees(-90.0)));
        let d = Rotation2d::from_degrees(-179.0) - Rotation2d::from_degrees(179.0);
        assert!((d.degrees() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn relative_to_inverts_transform_by() {
        let a = Pose2d::from_xy_radians(1.0, 2.0, 0.3);
        let b = Pose2d::from_xy_radians(-4.0, 0.5, -2.0);
        assert!(a.transform_by(b.relative_to(a)).approx_eq(b));
    }

    /// `wrap_radians` is `atan2(sin a, cos a)`: into [−π, π], the angle kept.
    #[test]
    fn wrap_radians_range() {
        assert!((wrap_radians(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-15);
        assert!((wrap_radians(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-15);
        assert!((wrap_radians(10.0) - (10.0 - 4.0 * PI)).abs() < 1e-14);
        assert!((wrap_radians(0.5) - 0.5).abs() < 1e-15);
        assert!(wrap_radians(f64::NAN).is_nan());
    }

    /// A heading already in (−π, π] comes back bit for bit: the arithmetic wrap would move 0.1
    /// to 0.10000000000000009, and a held heading would drift by that step.
    #[test]
    fn wrap_pi_leaves_values_in_range_untouched() {
        for a in [0.1, -0.1, 0.2, 0.7, 1e-3, PI, -PI + 1e-12] {
            assert_eq!(wrap_pi(a), a, "{a}");
        }
        assert_eq!(wrap_pi(-PI), PI);
        assert!((wrap_pi(0.1 + 2.0 * PI) - 0.1).abs() < 1e-15);
    }

    /// An absolute encoder's range is [0, 1): wrapped from either side, and a value a hair below
    /// 0 (which `rem_euclid` rounds up to exactly 1.0) is 0, never 1.
    #[test]
    fn wrap_unit_range() {
        assert_eq!(wrap_unit(1.25), 0.25);
        assert_eq!(wrap_unit(-0.25), 0.75);
        assert_eq!(wrap_unit(0.5), 0.5);
        assert_eq!(wrap_unit(1.0), 0.0);
        assert_eq!((-1e-20_f64).rem_euclid(1.0), 1.0);
        assert_eq!(wrap_unit(-1e-20), 0.0);
    }

    /// WPILib's `Translation2d` algebra on exact values (SWERVE.md §2.1).
    #[test]
    fn translation_algebra() {
        let a = Translation2d::new(3.0, 4.0);
        let b = Translation2d::new(1.0, -2.0);
        assert_eq!(a.norm(), 5.0);
        assert_eq!(a.distance(b), 40.0_f64.sqrt());
        assert_eq!(b.distance(a), 40.0_f64.sqrt());
        assert_eq!(a + b, Translation2d::new(4.0, 2.0));
        assert_eq!(a - b, Translation2d::new(2.0, 6.0));
        assert_eq!(-a, Translation2d::new(-3.0, -4.0));
        assert_eq!(a * 2.0, Translation2d::new(6.0, 8.0));
        assert_eq!(a / 2.0, Translation2d::new(1.5, 2.0));
        assert_eq!(a.angle(), Rotation2d::from_xy(0.6, 0.8));
        assert_eq!((a.angle().cos(), a.angle().sin()), (0.6, 0.8));
        assert!(
            a.rotate_by(Rotation2d::CCW_90)
                .approx_eq(Translation2d::new(-4.0, 3.0))
        );
        assert!(
            Translation2d::from_polar(2.0, Rotation2d::from_degrees(30.0))
                .approx_eq(Translation2d::new(3.0_f64.sqrt(), 1.0))
        );
        assert!(a.approx_eq(a + Translation2d::new(5e-10, -5e-10)));
        assert!(!a.approx_eq(a + Translation2d::new(2e-9, 0.0)));
        assert!(!a.approx_eq(a + Translation2d::new(0.0, 2e-9)));
        assert!(!a.approx_eq(-a));
        assert!(a.is_finite());
        assert!(!Translation2d::new(f64::NAN, 0.0).is_finite());
        assert!(!Translation2d::new(0.0, f64::INFINITY).is_finite());
    }

    /// WPILib's `Rotation2d`: stored as (cos, sin), `new Rotation2d(x, y)` normalises and gives 0
    /// for a vector under 1e-6, plus and minus rotate.
    #[test]
    fn rotation_algebra() {
        let r = Rotation2d::from_degrees(30.0);
        assert!((r.cos() - 3.0_f64.sqrt() / 2.0).abs() < 1e-15 && (r.sin() - 0.5).abs() < 1e-15);
        assert!((r.tan() - 1.0 / 3.0_f64.sqrt()).abs() < 1e-15);
        assert!((r.radians() - PI / 6.0).abs() < 1e-15 && (r.degrees() - 30.0).abs() < 1e-12);
        assert_eq!(Rotation2d::from_xy(0.0, 2.0), Rotation2d::CCW_90);
        assert_eq!(Rotation2d::from_xy(-3.0, 0.0), Rotation2d::PI);
        assert_eq!(Rotation2d::from_xy(1e-7, 1e-7), Rotation2d::ZERO);
        assert_eq!(Rotation2d::from_xy(0.0, 2e-6), Rotation2d::CCW_90);
        let s = Rotation2d::from_degrees(60.0);
        assert!((r + s).approx_eq(Rotation2d::CCW_90));
        assert!(r.rotate_by(s).approx_eq(Rotation2d::CCW_90));
        assert!((r - s).approx_eq(Rotation2d::from_degrees(-30.0)));
        assert!((-r).approx_eq(Rotation2d::from_degrees(-30.0)));
        assert_eq!(r.inverse().sin(), -r.sin());
        assert!(r.approx_eq(Rotation2d::from_degrees(30.0 + 1e-8)));
        assert!(!r.approx_eq(Rotation2d::from_degrees(30.001)));
        assert!(!r.approx_eq(r.inverse()));
        assert!(r.is_finite());
        assert!(!Rotation2d::from_radians(f64::NAN).is_finite());
        assert_eq!(Rotation2d::default(), Rotation2d::ZERO);
    }

    /// `Pose2d` parts and `Twist2d` scaling and equality.
    #[test]
    fn pose_and_twist_parts() {
        let p = Pose2d::from_xy_radians(1.5, -2.5, 0.25);
        assert_eq!((p.x(), p.y()), (1.5, -2.5));
        assert!((p.rotation.radians() - 0.25).abs() < 1e-15);
        assert!(p.approx_eq(Pose2d::from_xy_radians(1.5, -2.5, 0.25 + 1e-12)));
        assert!(!p.approx_eq(Pose2d::from_xy_radians(1.5, -2.5, 0.2501)));
        assert!(!p.approx_eq(Pose2d::from_xy_radians(1.5001, -2.5, 0.25)));
        let t = Twist2d::new(1.0, -2.0, 0.5);
        assert_eq!(t.scaled(2.0), Twist2d::new(2.0, -4.0, 1.0));
        assert!(t.approx_eq(Twist2d::new(1.0 + 5e-10, -2.0, 0.5)));
        for other in [
            Twist2d::new(1.0 + 2e-9, -2.0, 0.5),
            Twist2d::new(1.0, -2.0 + 2e-9, 0.5),
            Twist2d::new(1.0, -2.0, 0.5 + 2e-9),
        ] {
            assert!(!t.approx_eq(other), "{other:?}");
        }
    }

    /// The tolerances exactly: WPILib's equality is strictly within 1e-9, and `Rotation2d(x, y)`
    /// normalises only a vector strictly longer than 1e-6.
    #[test]
    fn tolerances_are_strict() {
        let o = Translation2d::ZERO;
        assert!(!o.approx_eq(Translation2d::new(EQ_EPSILON, 0.0)));
        assert!(!o.approx_eq(Translation2d::new(0.0, EQ_EPSILON)));
        assert_eq!(Rotation2d::from_xy(0.0, 1e-6), Rotation2d::ZERO);
        let hair = Rotation2d {
            cos: 1.0,
            sin: EQ_EPSILON,
        };
        assert!(!Rotation2d::ZERO.approx_eq(hair));
        let z = Twist2d::default();
        for t in [
            Twist2d::new(EQ_EPSILON, 0.0, 0.0),
            Twist2d::new(0.0, EQ_EPSILON, 0.0),
            Twist2d::new(0.0, 0.0, EQ_EPSILON),
        ] {
            assert!(!z.approx_eq(t), "{t:?}");
        }
        // Finite means both components: half a rotation is not one.
        for half in [(1.0, f64::NAN), (f64::INFINITY, 0.0)] {
            assert!(
                !Rotation2d {
                    cos: half.0,
                    sin: half.1
                }
                .is_finite(),
                "{half:?}"
            );
        }
    }

    /// `exp` and `log` invert each other (WPILib `Pose2d.exp`/`log`) at the small angles where
    /// both switch to their series (|dθ| < 1e-9 in `exp`, |cos dθ − 1| < 1e-9 in `log`): the
    /// series must be the right ones, to 1e-11 (`cos dθ − 1` itself loses digits near 4e-5; a
    /// wrong series term is off by 3e-10).
    #[test]
    fn exp_and_log_invert_each_other_at_small_angles() {
        for dtheta in [5e-10, -5e-10, 4e-5, -4e-5] {
            let t = Twist2d::new(1.0, 0.5, dtheta);
            let p = Pose2d::ZERO.exp(t);
            let back = Pose2d::ZERO.log(p);
            assert!((back.dx - t.dx).abs() < 1e-11, "{dtheta}: {back:?}");
            assert!((back.dy - t.dy).abs() < 1e-11, "{dtheta}: {back:?}");
            assert!((back.dtheta - t.dtheta).abs() < 1e-16, "{dtheta}: {back:?}");
            // The pose itself, by the exact formulas (sin θ/θ and (1 − cos θ)/θ; at 5e-10 the
            // series' terms are below f64's resolution).
            let (s, c) = if dtheta.abs() < 1e-6 {
                (1.0, 0.5 * dtheta)
            } else {
                (dtheta.sin() / dtheta, (1.0 - dtheta.cos()) / dtheta)
            };
            assert!((p.x() - (s - 0.5 * c)).abs() < 1e-12, "{dtheta}: {p:?}");
            assert!((p.y() - (c + 0.5 * s)).abs() < 1e-12, "{dtheta}: {p:?}");
        }
    }
}
