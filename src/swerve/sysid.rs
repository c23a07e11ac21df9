//! Characterization math: WPILib SysId's "Simple" feedforward fit, its preprocessing and data
//! checks, position gains for a spin motor from the fit, and AdvantageKit's wheel-radius
//! formula. No I/O and no clock (the procedure in `bringup::characterize` collects the data);
//! unlike the rest of the core these functions allocate (they work on whole logs).
//!
//! Sources (`../shared/reference/CHARACTERIZE.md`, read from allwpilib v2026.2.2 and
//! AdvantageKit `main`):
//! * the model and regression, §1.4: `a = α·v + β·V + γ·sgn(v)` over the four tests stacked,
//!   no intercept, ordinary least squares by Cholesky; `kS = −γ/β`, `kV = −α/β`, `kA = 1/β`;
//! * preprocessing, §1.3: quasistatic points with `|V| ≤ 0` or `|v|` under the velocity
//!   threshold (the smallest quasistatic noise floor: RMS of `v[i−4]` minus the 9-sample moving
//!   average) are dropped; acceleration is the 3-point central difference of velocity over the
//!   mean `dt` (samples with `0 < dt < 0.5 s`), end points get 0 and every `a == 0` point is
//!   dropped; each dynamic test is trimmed to start at its peak acceleration and end when `|v|`
//!   first passes 90 % of its top speed;
//! * checks, §1.3: at least 2 samples per test, data left after trimming, gains with
//!   `kS ≥ 0`, `kV ≥ 0`, `kA > 0`, and the excitation check SysId's GUI turns off
//!   (`CheckOLSDataQuality`: for each eigenpair of `XᵀX`, `|λ · largest component| ≤ 10` means
//!   that regressor was not excited); SysId's docs: an acceleration R² under 0.2 makes kA
//!   "of dubious quality";
//! * wheel radius, §2.1: `r = Σ|Δyaw| · drive-base radius / mean wheel rotation (rad)`, with
//!   under one full turn refused (6328's "Not enough data").

// Vendor and tool names (SysId, AdvantageKit, AdvantageScope) are quoted as prose.
#![allow(clippy::doc_markdown)]
// The linear algebra keeps the textbook's names (A, b, L, x, λ, P, Q, R).
#![allow(clippy::many_single_char_names)]

use core::f64::consts::TAU;

/// A fitted kS this close below 0 is taken as 0, V.
pub const KS_ZERO_V: f64 = 0.01;

/// One of SysId's four tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TestKind {
    QuasistaticForward,
    QuasistaticReverse,
    DynamicForward,
    DynamicReverse,
}

impl TestKind {
    /// The four, in the order they run.
    pub const ALL: [Self; 4] = [
        Self::QuasistaticForward,
        Self::QuasistaticReverse,
        Self::DynamicForward,
        Self::DynamicReverse,
    ];

    /// SysId's test-state string (`sysid-test-state-<mech>`; the exact lowercase names,
    /// allwpilib #6188).
    #[must_use]
    pub const fn state_name(self) -> &'static str {
        match self {
            Self::QuasistaticForward => "quasistatic-forward",
            Self::QuasistaticReverse => "quasistatic-reverse",
            Self::DynamicForward => "dynamic-forward",
            Self::DynamicReverse => "dynamic-reverse",
        }
    }

    #[must_use]
    pub const fn is_dynamic(self) -> bool {
        matches!(self, Self::DynamicForward | Self::DynamicReverse)
    }

    /// +1 forward, −1 reverse.
    #[must_use]
    pub const fn sign(self) -> f64 {
        match self {
            Self::QuasistaticForward | Self::DynamicForward => 1.0,
            _ => -1.0,
        }
    }

    /// The voltage the test commands `t` seconds in: `±ramp·t` or `±step`.
    #[must_use]
    pub fn voltage(self, t: f64, ramp_v_per_s: f64, step_v: f64) -> f64 {
        if self.is_dynamic() {
            self.sign() * step_v
        } else {
            self.sign() * ramp_v_per_s * t
        }
    }
}

/// One logged sample: time (s), applied voltage (V), position and velocity in the mechanism's
/// units (rotations and rotations per second here).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample {
    pub t: f64,
    pub voltage: f64,
    pub position: f64,
    pub velocity: f64,
}

/// One test's samples.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TestData {
    pub kind: TestKind,
    pub samples: Vec<Sample>,
}

/// A point the regression used (for plots and residuals).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Point {
    pub kind: TestKind,
    pub voltage: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

/// The feedforward fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Fit {
    /// V.
    pub ks: f64,
    /// V per unit per second.
    pub kv: f64,
    /// V per unit per second squared.
    pub ka: f64,
    /// Adjusted R² of the acceleration fit.
    pub r2: f64,
    /// RMS residual of the acceleration fit, units/s².
    pub rmse: f64,
    /// Points used.
    pub n: usize,
    /// The quasistatic velocity threshold that was applied, units/s.
    pub velocity_threshold: f64,
    /// Data-quality warnings (each a sentence).
    pub warnings: Vec<String>,
    /// Whether the gains pass SysId's sanity checks (`kS ≥ 0`, `kV ≥ 0`, `kA > 0`) and the
    /// excitation check.
    pub valid: bool,
    #[serde(skip)]
    pub points: Vec<Point>,
}

/// Why no fit could be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FitError {
    #[error("{0}: fewer than 2 samples (SysId's InvalidDataError): did the test run?")]
    TooFewSamples(&'static str),
    #[error(
        "no quasistatic data above the velocity threshold (SysId's NoQuasistaticDataError): the \
         mechanism barely moved — check that the motor turns it and the ramp ran long enough"
    )]
    NoQuasistaticData,
    #[error(
        "no dynamic data left after trimming (SysId's NoDynamicDataError): the step did not \
         accelerate the mechanism"
    )]
    NoDynamicData,
    #[error(
        "the data do not determine kS, kV and kA (the regression is singular): run all four tests"
    )]
    Singular,
}

/// Velocity by central difference of position (one-sided at the ends): position is what a
/// SPARK reports without filtering, where its velocity is an 8-tap moving average of 32 ms
/// samples (CHARACTERIZE.md §1.5, SysId's `kREVNEOBuiltIn` preset: 112 ms of delay).
pub fn velocity_from_position(samples: &mut [Sample]) {
    let n = samples.len();
    if n < 2 {
        return;
    }
    let pos: Vec<(f64, f64)> = samples.iter().map(|s| (s.t, s.position)).collect();
    for (i, s) in samples.iter_mut().enumerate() {
        let (a, b) = if i == 0 {
            (0, 1)
        } else if i == n - 1 {
            (n - 2, n - 1)
        } else {
            (i - 1, i + 1)
        };
        let dt = pos[b].0 - pos[a].0;
        s.velocity = if dt > 0.0 {
            (pos[b].1 - pos[a].1) / dt
        } else {
            0.0
        };
    }
}

/// SysId's noise floor of a velocity series: RMS of `v[i−4] − mean(v[i−8..=i])`.
#[must_use]
pub fn noise_floor(v: &[f64]) -> f64 {
    const WINDOW: usize = 9;
    if v.len() < WINDOW {
        return 0.0;
    }
    let mut sum = 0.0;
    let mut n = 0usize;
    for i in (WINDOW - 1)..v.len() {
        let mean = v[i + 1 - WINDOW..=i].iter().sum::<f64>() / WINDOW as f64;
        let d = v[i - WINDOW / 2] - mean;
        sum += d * d;
        n += 1;
    }
    (sum / n as f64).sqrt()
}

/// Accelerations by 3-point central difference over the mean `dt` of `samples` (those with
/// `0 < dt < 0.5 s`); 0 at the ends (SysId then drops every point with `a == 0`).
#[must_use]
pub fn accelerations(samples: &[Sample]) -> Vec<f64> {
    let n = samples.len();
    let dts: Vec<f64> = samples
        .windows(2)
        .map(|w| w[1].t - w[0].t)
        .filter(|&d| d > 0.0 && d < 0.5)
        .collect();
    let mut a = vec![0.0; n];
    if dts.is_empty() || n < 3 {
        return a;
    }
    let dt = dts.iter().sum::<f64>() / dts.len() as f64;
    for i in 1..n - 1 {
        a[i] = (samples[i + 1].velocity - samples[i - 1].velocity) / (2.0 * dt);
    }
    a
}

/// Fits kS, kV, kA to the tests (see the module documentation for every step).
///
/// # Errors
/// As SysId: a test with fewer than 2 samples, nothing left of the quasistatic or dynamic data,
/// or data that cannot determine the three gains.
#[allow(clippy::too_many_lines)] // SysId's pipeline, one step after another
pub fn fit(tests: &[TestData]) -> Result<Fit, FitError> {
    for t in tests {
        if t.samples.len() < 2 {
            return Err(FitError::TooFewSamples(t.kind.state_name()));
        }
    }
    let threshold = tests
        .iter()
        .filter(|t| !t.kind.is_dynamic())
        .map(|t| noise_floor(&t.samples.iter().map(|s| s.velocity).collect::<Vec<_>>()))
        .fold(f64::INFINITY, f64::min);
    let threshold = if threshold.is_finite() {
        threshold
    } else {
        0.0
    };
    let mut points = Vec::new();
    let mut qs_points = 0;
    let mut dyn_points = 0;
    for t in tests {
        let acc = accelerations(&t.samples);
        let mut keep: Vec<(Sample, f64)> = t.samples.iter().copied().zip(acc).collect();
        if t.kind.is_dynamic() {
            let sign = t.kind.sign();
            let Some(peak) = keep
                .iter()
                .enumerate()
                .max_by(|a, b| (a.1.1 * sign).total_cmp(&(b.1.1 * sign)))
                .map(|(i, _)| i)
            else {
                continue;
            };
            let top = keep.iter().map(|p| p.0.velocity.abs()).fold(0.0, f64::max);
            let end = keep
                .iter()
                .position(|p| p.0.velocity.abs() > 0.9 * top)
                .unwrap_or(keep.len() - 1)
                .max(peak);
            keep = keep[peak..=end].to_vec();
        } else {
            keep.retain(|(s, _)| {
                s.voltage.abs() > 0.0 && s.velocity.abs() >= threshold && s.velocity != 0.0
            });
        }
        keep.retain(|(s, a)| *a != 0.0 && s.velocity != 0.0);
        if t.kind.is_dynamic() {
            dyn_points += keep.len();
        } else {
            qs_points += keep.len();
        }
        points.extend(keep.into_iter().map(|(s, a)| Point {
            kind: t.kind,
            voltage: s.voltage,
            velocity: s.velocity,
            acceleration: a,
        }));
    }
    if tests.iter().any(|t| !t.kind.is_dynamic()) && qs_points == 0 {
        return Err(FitError::NoQuasistaticData);
    }
    if tests.iter().any(|t| t.kind.is_dynamic()) && dyn_points == 0 {
        return Err(FitError::NoDynamicData);
    }
    let row = |p: &Point| [p.velocity, p.voltage, p.velocity.signum()];
    let mut xtx = [[0.0; 3]; 3];
    let mut xty = [0.0; 3];
    let mut yty = 0.0;
    for p in &points {
        let x = row(p);
        for i in 0..3 {
            for j in 0..3 {
                xtx[i][j] += x[i] * x[j];
            }
            xty[i] += x[i] * p.acceleration;
        }
        yty += p.acceleration * p.acceleration;
    }
    let b = cholesky_solve(xtx, xty).ok_or(FitError::Singular)?;
    let (alpha, beta, gamma) = (b[0], b[1], b[2]);
    if beta == 0.0 {
        return Err(FitError::Singular);
    }
    let n = points.len();
    let sse: f64 = points
        .iter()
        .map(|p| {
            let x = row(p);
            let e = p.acceleration - (alpha * x[0] + beta * x[1] + gamma * x[2]);
            e * e
        })
        .sum();
    let dof = n.saturating_sub(3).max(1) as f64;
    // Adjusted R², the total sum of squares uncentered (the model has no intercept).
    let r2 = if yty > 0.0 {
        1.0 - (sse / dof) / (yty / (n.max(2) - 1) as f64)
    } else {
        0.0
    };
    let (mut ks, kv, ka) = (-gamma / beta, -alpha / beta, 1.0 / beta);
    let mut warnings = Vec::new();
    // A mechanism with (almost) no friction fits a kS a hair either side of 0: within
    // KS_ZERO_V it is 0, not the wrong sign.
    if (-KS_ZERO_V..0.0).contains(&ks) {
        warnings.push(format!(
            "kS {ks:.4} V is within {KS_ZERO_V} V of 0: taken as 0 (almost no friction)"
        ));
        ks = 0.0;
    }
    let mut valid = true;
    for (name, bad) in [("kS", ks < 0.0), ("kV", kv < 0.0), ("kA", ka <= 0.0)] {
        if bad {
            valid = false;
            warnings.push(format!(
                "{name} has the wrong sign (SysId marks it invalid): is the motor or its \
                 encoder inverted, or did the mechanism bind?"
            ));
        }
    }
    for (j, lambda_coef) in excitation(xtx) {
        if lambda_coef.abs() <= 10.0 {
            valid = false;
            warnings.push(match j {
                0 => "kV is under-excited (SysId's data-quality check): the data need at \
                      least 2 steady-state velocity events to separate kS from kV"
                    .to_string(),
                1 => "kA is under-excited (SysId's data-quality check): the data need at \
                      least 1 acceleration event (a dynamic test)"
                    .to_string(),
                _ => "kS is under-excited (SysId's data-quality check): run both directions"
                    .to_string(),
            });
        }
    }
    if r2 < 0.2 {
        warnings.push(format!(
            "acceleration R² {r2:.2} is under 0.2: kA is of dubious quality (SysId's docs)"
        ));
    }
    Ok(Fit {
        ks,
        kv,
        ka,
        r2,
        rmse: (sse / n.max(1) as f64).sqrt(),
        n,
        velocity_threshold: threshold,
        warnings,
        valid,
        points,
    })
}

/// Solves `A x = b` for a symmetric positive-definite 3×3 `A` by Cholesky (`LLᵀ`).
#[allow(clippy::needless_range_loop)] // index arithmetic on a 3×3 matrix
fn cholesky_solve(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                if d <= a[i][i].abs() * 1e-14 || d <= 0.0 {
                    return None;
                }
                l[i][j] = d.sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    let mut y = [0.0; 3];
    for i in 0..3 {
        let s: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
        y[i] = (b[i] - s) / l[i][i];
    }
    let mut x = [0.0; 3];
    for i in (0..3).rev() {
        let s: f64 = (i + 1..3).map(|k| l[k][i] * x[k]).sum();
        x[i] = (y[i] - s) / l[i][i];
    }
    Some(x)
}

/// For each eigenpair of the symmetric `m` (Jacobi rotations): the index of the eigenvector's
/// largest-magnitude component and `λ ·` that component (SysId's `CheckOLSDataQuality`).
#[allow(clippy::needless_range_loop)] // index arithmetic on a 3×3 matrix
fn excitation(m: [[f64; 3]; 3]) -> Vec<(usize, f64)> {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..100 {
        let (mut p, mut q, mut off) = (0, 1, 0.0);
        for i in 0..3 {
            for j in i + 1..3 {
                if a[i][j].abs() > off {
                    off = a[i][j].abs();
                    p = i;
                    q = j;
                }
            }
        }
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-15 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
        let t = if theta == 0.0 { 1.0 } else { t };
        let c = 1.0 / (t * t + 1.0).sqrt();
        let s = t * c;
        for k in 0..3 {
            let akp = a[k][p];
            let akq = a[k][q];
            a[k][p] = c * akp - s * akq;
            a[k][q] = s * akp + c * akq;
        }
        for k in 0..3 {
            let apk = a[p][k];
            let aqk = a[q][k];
            a[p][k] = c * apk - s * aqk;
            a[q][k] = s * apk + c * aqk;
        }
        for row in &mut v {
            let vp = row[p];
            let vq = row[q];
            row[p] = c * vp - s * vq;
            row[q] = s * vp + c * vq;
        }
    }
    (0..3)
        .map(|e| {
            let j = (0..3)
                .max_by(|&x, &y| v[x][e].abs().total_cmp(&v[y][e].abs()))
                .unwrap_or(0);
            (j, a[e][e] * v[j][e])
        })
        .collect()
}

/// What limits a motor's output, for predicting a closed loop with it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Drive {
    /// Full output, V (the bus, or the voltage compensation).
    pub full_v: f64,
    /// The controller's current limit, A.
    pub current_limit_a: f64,
    /// Winding resistance, Ω (nominal voltage / stall current).
    pub resistance_ohm: f64,
    /// The controller's loop period, s (a SPARK: 1 ms).
    pub period_s: f64,
    /// Measurement-to-output delay assumed, s.
    pub delay_s: f64,
}

/// A step response's figures, as `step` measures them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Response {
    pub rise_s: Option<f64>,
    pub overshoot_pct: f64,
    /// `None`: never settled within the band.
    pub settling_s: Option<f64>,
}

/// The plant a fit describes (kS, kV, kA of the motor, rotor units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Plant {
    pub ks: f64,
    pub kv: f64,
    pub ka: f64,
}

/// Simulates the motor controller's position loop (`duty = kp·e + kd·ė`, clamped to ±1, the
/// current limit capping the winding voltage, friction `kS` holding the rotor at rest) on
/// `plant` for a step of `step` units, and measures it with a settling band of `band` units.
#[must_use]
pub fn position_step(
    plant: Plant,
    drive: Drive,
    kp: f64,
    kd: f64,
    step: f64,
    band: f64,
    duration_s: f64,
) -> Response {
    let dt = drive.period_s;
    let steps = (duration_s / dt).round() as usize;
    let delay = (drive.delay_s / dt).round() as usize;
    let tau = (plant.ka / plant.kv).max(1e-6);
    let alpha = 1.0 - (-dt / tau).exp();
    let headroom = drive.current_limit_a * drive.resistance_ohm;
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let mut history = vec![0.0; delay + 1];
    let mut prev_e: Option<f64> = None;
    let mut trace = Vec::with_capacity(steps);
    for k in 0..steps {
        let measured = history[k % (delay + 1)];
        let e = step - measured;
        let de = prev_e.map_or(0.0, |p| (e - p) / dt);
        prev_e = Some(e);
        let duty = (kp * e + kd * de).clamp(-1.0, 1.0);
        let back = plant.kv * v;
        let volts = (duty * drive.full_v).clamp(back - headroom, back + headroom);
        let dir = if v != 0.0 {
            v.signum()
        } else if volts.abs() > plant.ks {
            volts.signum()
        } else {
            0.0
        };
        let target = (volts - plant.ks * dir) / plant.kv;
        let mut v1 = v + (target - v) * alpha;
        if dir == 0.0 || v1 * dir < 0.0 {
            v1 = 0.0;
        }
        x += (v + v1) * 0.5 * dt;
        v = v1;
        history[k % (delay + 1)] = x;
        trace.push(x);
    }
    let time = |i: usize| (i + 1) as f64 * dt;
    let t10 = trace.iter().position(|&p| p >= 0.1 * step);
    let t90 = trace.iter().position(|&p| p >= 0.9 * step);
    let peak = trace.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let last_out = trace.iter().rposition(|&p| (step - p).abs() > band);
    Response {
        rise_s: t10.zip(t90).map(|(a, b)| time(b) - time(a)),
        overshoot_pct: ((peak / step - 1.0) * 100.0).max(0.0),
        settling_s: match last_out {
            None => Some(0.0),
            Some(i) if i + 1 < trace.len() => Some(time(i + 1)),
            Some(_) => None,
        },
    }
}

/// Position gains chosen from a fit, and what they are predicted to do.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PositionGains {
    /// Duty cycle per unit of error.
    pub kp: f64,
    /// Duty cycle per unit per second of error rate.
    pub kd: f64,
    /// Predicted worst settling time over the design steps, s.
    pub predicted_settling_s: f64,
    /// Predicted worst overshoot over the design steps, %.
    pub predicted_overshoot_pct: f64,
    /// How the gains were chosen, one sentence.
    pub method: String,
}

/// Chooses position gains for `plant` by searching a grid of `kp` (log-spaced over
/// `kp_range`) and `kd` for the shortest worst-case settling time over `steps` (units) with a
/// `band`, subject to at most 5 % overshoot on the fitted plant and at most 10 % on a
/// pessimistic one (kS and kA 30 % higher, the delay doubled) — the identified model's
/// simulated step response, current limit and friction included, instead of a linear rule
/// that the saturated, current-limited loop would not follow (CHARACTERIZE.md §3.2's
/// candidates, LQR and SIMC, are both linear). `None` when no candidate meets the limits.
#[must_use]
pub fn choose_position_gains(
    plant: Plant,
    drive: Drive,
    steps: &[f64],
    band: f64,
    kp_range: (f64, f64),
    kd_max: f64,
) -> Option<PositionGains> {
    const KP_N: usize = 16;
    const KD_N: usize = 11;
    let pessimistic = (
        Plant {
            ks: plant.ks * 1.3,
            ka: plant.ka * 1.3,
            ..plant
        },
        Drive {
            delay_s: drive.delay_s * 2.0,
            ..drive
        },
    );
    let mut best: Option<(f64, f64, f64, f64, f64)> = None;
    for i in 0..KP_N {
        let kp = kp_range.0 * (kp_range.1 / kp_range.0).powf(i as f64 / (KP_N - 1) as f64);
        for j in 0..KD_N {
            let kd = kd_max * j as f64 / (KD_N - 1) as f64;
            let mut worst_settle: f64 = 0.0;
            let mut worst_over: f64 = 0.0;
            let mut ok = true;
            for &s in steps {
                let r = position_step(plant, drive, kp, kd, s, band, 1.5);
                let p = position_step(pessimistic.0, pessimistic.1, kp, kd, s, band, 1.5);
                match (r.settling_s, p.settling_s) {
                    (Some(a), Some(_)) if r.overshoot_pct <= 5.0 && p.overshoot_pct <= 10.0 => {
                        worst_settle = worst_settle.max(a);
                        worst_over = worst_over.max(r.overshoot_pct);
                    }
                    _ => ok = false,
                }
            }
            // Ties (within a loop period) go to the smaller gains.
            if ok && best.is_none_or(|b| worst_settle < b.0 - drive.period_s * 0.5) {
                best = Some((worst_settle, worst_over, kp, kd, 0.0));
            }
        }
    }
    best.map(|(settle, over, kp, kd, _)| PositionGains {
        kp,
        kd,
        predicted_settling_s: settle,
        predicted_overshoot_pct: over,
        method: format!(
            "grid search ({KP_N} kP × {KD_N} kD) on the fitted model's simulated step response \
             (1 kHz loop, {:.0} ms delay, {:.0} A current limit, friction): shortest settling \
             with ≤ 5 % overshoot, ≤ 10 % with kS and kA +30 % and twice the delay",
            drive.delay_s * 1000.0,
            drive.current_limit_a
        ),
    })
}

/// Velocity gain for a motor controller's velocity loop from a fit: SysId's velocity LQR
/// (CHARACTERIZE.md §1.5: `A = −kV/kA`, `B = 1/kA`, discretized at the loop period, Bryson's
/// rule `Q = 1/qv²`, `R = 1/r²`), the scalar discrete Riccati equation solved in closed form.
/// Returns volts per unit per second; 0 when `kA` is too small (SysId: `Ka < 1e-7`).
#[must_use]
pub fn velocity_lqr_kp(plant: Plant, period_s: f64, max_error: f64, max_effort_v: f64) -> f64 {
    if plant.ka < 1e-7 || plant.kv <= 0.0 {
        return 0.0;
    }
    let a_c = -plant.kv / plant.ka;
    let b_c = 1.0 / plant.ka;
    let a = (a_c * period_s).exp();
    let b = (a - 1.0) * b_c / a_c;
    let q = 1.0 / (max_error * max_error);
    let r = 1.0 / (max_effort_v * max_effort_v);
    // P = a²P − a²b²P²/(r + b²P) + q  ⇔  b²P² + (r − a²r − q b²)P − q r = 0.
    let qa = b * b;
    let qb = r - a * a * r - q * b * b;
    let qc = -q * r;
    let p = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    a * b * p / (r + b * b * p)
}

/// A wheel-radius result.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WheelRadius {
    /// Per module, m.
    pub per_module_m: Vec<f64>,
    /// From the mean wheel rotation (AdvantageKit's), m.
    pub mean_m: f64,
    /// The gyro's accumulated |Δyaw|, rad.
    pub gyro_rad: f64,
}

/// Why no wheel radius.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WheelRadiusError {
    #[error(
        "the robot turned {0:.2} rad, under one full turn (2π): not enough data (6328's rule); \
         run longer"
    )]
    UnderOneTurn(f64),
    #[error("a wheel did not turn: check the drive motors")]
    WheelStill,
}

/// AdvantageKit's wheel radius: `r = gyro · R_base / wheel`, per module and from the mean of
/// the wheels' rotation (radians each).
///
/// # Errors
/// Under one full turn of the robot, or a wheel that did not turn.
pub fn wheel_radius(
    gyro_rad: f64,
    drive_base_radius_m: f64,
    wheel_rad: &[f64],
) -> Result<WheelRadius, WheelRadiusError> {
    if gyro_rad.abs() < TAU {
        return Err(WheelRadiusError::UnderOneTurn(gyro_rad.abs()));
    }
    if wheel_rad.is_empty() || wheel_rad.iter().any(|w| w.abs() < 1e-9) {
        return Err(WheelRadiusError::WheelStill);
    }
    let mean = wheel_rad.iter().map(|w| w.abs()).sum::<f64>() / wheel_rad.len() as f64;
    Ok(WheelRadius {
        per_module_m: wheel_rad
            .iter()
            .map(|w| gyro_rad.abs() * drive_base_radius_m / w.abs())
            .collect(),
        mean_m: gyro_rad.abs() * drive_base_radius_m / mean,
        gyro_rad: gyro_rad.abs(),
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // the hand-computed values are exact in binary
mod tests {
    use super::*;

    /// Generates the four tests on an exact plant (the sim's model) at `dt`.
    fn synthetic(p: Plant, dt: f64, ramp: f64, step: f64, secs: f64) -> Vec<TestData> {
        TestKind::ALL
            .iter()
            .map(|&kind| {
                let (mut x, mut v) = (0.0f64, 0.0f64);
                let mut samples = Vec::new();
                let sub = 100;
                let h = dt / f64::from(sub);
                let mut t = 0.0;
                while t < secs {
                    let volts = kind.voltage(t, ramp, step);
                    samples.push(Sample {
                        t,
                        voltage: volts,
                        position: x,
                        velocity: 0.0,
                    });
                    for _ in 0..sub {
                        let dir = if v != 0.0 {
                            v.signum()
                        } else if volts.abs() > p.ks {
                            volts.signum()
                        } else {
                            0.0
                        };
                        let a = if dir == 0.0 {
                            0.0
                        } else {
                            (volts - p.ks * dir - p.kv * v) / p.ka
                        };
                        let v1 = v + a * h;
                        x += (v + v1) * 0.5 * h;
                        v = if dir != 0.0 && v1 * dir < 0.0 {
                            0.0
                        } else {
                            v1
                        };
                    }
                    t += dt;
                }
                velocity_from_position(&mut samples);
                TestData { kind, samples }
            })
            .collect()
    }

    #[test]
    fn fit_recovers_an_exact_plant() {
        let p = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.004,
        };
        let tests = synthetic(p, 0.005, 1.0, 7.0, 3.0);
        let f = fit(&tests).unwrap();
        assert!((f.ks - p.ks).abs() / p.ks < 0.03, "{f:?}");
        assert!((f.kv - p.kv).abs() / p.kv < 0.03, "{f:?}");
        assert!((f.ka - p.ka).abs() / p.ka < 0.10, "{f:?}");
        assert!(f.r2 > 0.9, "{}", f.r2);
        assert!(f.valid, "{:?}", f.warnings);
    }

    #[test]
    fn quasistatic_alone_under_excites_ka_and_says_so() {
        let p = Plant {
            ks: 0.2,
            kv: 0.12,
            ka: 0.004,
        };
        let mut tests = synthetic(p, 0.005, 1.0, 7.0, 3.0);
        tests.retain(|t| !t.kind.is_dynamic());
        match fit(&tests) {
            Ok(f) => assert!(
                !f.valid && f.warnings.iter().any(|w| w.contains("kA")),
                "{f:?}"
            ),
            Err(e) => assert_eq!(e, FitError::Singular),
        }
    }

    #[test]
    fn a_test_that_never_moved_is_refused() {
        let tests = vec![TestData {
            kind: TestKind::QuasistaticForward,
            samples: (0..50)
                .map(|i| Sample {
                    t: f64::from(i) * 0.01,
                    voltage: 0.01 * f64::from(i),
                    position: 0.0,
                    velocity: 0.0,
                })
                .collect(),
        }];
        assert_eq!(fit(&tests), Err(FitError::NoQuasistaticData));
        let one = vec![TestData {
            kind: TestKind::DynamicForward,
            samples: vec![],
        }];
        assert_eq!(fit(&one), Err(FitError::TooFewSamples("dynamic-forward")));
    }

    #[test]
    fn noise_floor_of_a_line_is_zero_and_of_noise_is_not() {
        let line: Vec<f64> = (0..40).map(f64::from).collect();
        assert!(noise_floor(&line) < 1e-12);
        let alt: Vec<f64> = (0..40)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert!(noise_floor(&alt) > 0.5);
    }

    #[test]
    fn excitation_of_a_diagonal_matrix_is_its_diagonal() {
        let e = excitation([[100.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 50.0]]);
        let mut got: Vec<(usize, f64)> = e;
        got.sort_by_key(|x| x.0);
        assert_eq!(got[1].0, 1);
        assert!((got[1].1 - 5.0).abs() < 1e-9);
        assert!((got[0].1 - 100.0).abs() < 1e-9);
    }

    #[test]
    fn cholesky_solves_and_refuses_singular() {
        let a = [[4.0, 2.0, 0.0], [2.0, 3.0, 1.0], [0.0, 1.0, 2.0]];
        let x = cholesky_solve(a, [2.0, 5.0, 3.0]).unwrap();
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| a[i][j] * x[j]).sum();
            assert!((r - [2.0, 5.0, 3.0][i]).abs() < 1e-12);
        }
        assert!(
            cholesky_solve(
                [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                [1.0; 3]
            )
            .is_none()
        );
    }

    fn neo_drive() -> Drive {
        Drive {
            full_v: 12.0,
            current_limit_a: 20.0,
            resistance_ohm: 12.0 / 105.0,
            period_s: 0.001,
            delay_s: 0.001,
        }
    }

    #[test]
    fn friction_leaves_a_small_p_gain_short_of_a_tight_band() {
        let plant = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.0033,
        };
        // kS / (kP · 12 V) = 0.083 rotations of error, outside a 0.07-rotation band.
        let r = position_step(plant, neo_drive(), 0.25, 0.0, 3.2, 0.07, 1.5);
        assert_eq!(r.settling_s, None, "{r:?}");
        let r = position_step(plant, neo_drive(), 0.6, 0.0, 3.2, 0.07, 1.5);
        assert!(r.settling_s.is_some(), "{r:?}");
    }

    #[test]
    fn chosen_gains_meet_their_own_limits() {
        let plant = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.0033,
        };
        let g = choose_position_gains(
            plant,
            neo_drive(),
            &[3.2, 1.07, 0.36],
            0.071,
            (0.2, 2.0),
            0.02,
        )
        .unwrap();
        assert!(g.predicted_overshoot_pct <= 5.0);
        for s in [3.2, 1.07, 0.36] {
            let r = position_step(plant, neo_drive(), g.kp, g.kd, s, 0.071, 1.5);
            assert!(r.overshoot_pct <= 5.0 && r.settling_s.is_some(), "{r:?}");
        }
    }

    #[test]
    fn velocity_lqr_is_positive_and_grows_with_tighter_tolerance() {
        let p = Plant {
            ks: 0.1,
            kv: 0.12,
            ka: 0.02,
        };
        let loose = velocity_lqr_kp(p, 0.001, 1.0, 7.0);
        let tight = velocity_lqr_kp(p, 0.001, 0.1, 7.0);
        assert!(loose > 0.0 && tight > loose, "{loose} {tight}");
        assert!(velocity_lqr_kp(Plant { ka: 0.0, ..p }, 0.001, 1.0, 7.0).abs() < f64::MIN_POSITIVE);
    }

    /// AdvantageKit's formula (CHARACTERIZE.md §2.1) on exact numbers.
    #[test]
    fn wheel_radius_from_gyro_and_wheels() {
        let base = 0.4;
        // One and a half turns: each wheel rolls 3π·0.4 m; at r = 0.05 that is 3π·8 rad.
        let turn = 3.0 * core::f64::consts::PI;
        let wheel = turn * base / 0.05;
        let r = wheel_radius(turn, base, &[wheel, wheel, wheel * 1.01, wheel]).unwrap();
        assert!((r.per_module_m[0] - 0.05).abs() < 1e-12);
        assert!(r.per_module_m[2] < 0.05);
        assert!(matches!(
            wheel_radius(6.0, base, &[1.0; 4]),
            Err(WheelRadiusError::UnderOneTurn(_))
        ));
        assert_eq!(
            wheel_radius(7.0, base, &[1.0, 0.0, 1.0, 1.0]),
            Err(WheelRadiusError::WheelStill)
        );
    }

    /// CHARACTERIZE.md §1.1: quasistatic `V(t) = ±rampRate·t`, dynamic `V = ±stepVoltage`, and
    /// SysId's test-state strings (allwpilib #6188).
    #[test]
    fn the_four_tests_command_sysids_voltages_and_names() {
        let volts: Vec<f64> = TestKind::ALL
            .iter()
            .map(|k| k.voltage(3.0, 0.5, 7.0))
            .collect();
        assert_eq!(volts, [1.5, -1.5, 7.0, -7.0]);
        let signs: Vec<f64> = TestKind::ALL.iter().map(|k| k.sign()).collect();
        assert_eq!(signs, [1.0, -1.0, 1.0, -1.0]);
        let names: Vec<&str> = TestKind::ALL.iter().map(|k| k.state_name()).collect();
        assert_eq!(
            names,
            [
                "quasistatic-forward",
                "quasistatic-reverse",
                "dynamic-forward",
                "dynamic-reverse"
            ]
        );
        assert_eq!(TestKind::QuasistaticForward.voltage(0.0, 1.0, 7.0), 0.0);
    }

    fn at(t: f64, position: f64) -> Sample {
        Sample {
            t,
            voltage: 0.0,
            position,
            velocity: -1.0,
        }
    }

    /// Central differences inside, one-sided at both ends, on `x = t²` (so every difference is a
    /// different number); a repeated timestamp gives 0, never a division by zero.
    #[test]
    fn velocity_from_position_differences_exactly() {
        let mut s: Vec<Sample> = (0..6).map(|i| at(f64::from(i), f64::from(i * i))).collect();
        velocity_from_position(&mut s);
        let v: Vec<f64> = s.iter().map(|x| x.velocity).collect();
        assert_eq!(v, [1.0, 2.0, 4.0, 6.0, 8.0, 9.0]);
        let mut two = [at(0.0, 1.0), at(0.5, 2.0)];
        velocity_from_position(&mut two);
        assert_eq!((two[0].velocity, two[1].velocity), (2.0, 2.0));
        let mut same_t = [at(1.0, 1.0), at(1.0, 2.0)];
        velocity_from_position(&mut same_t);
        assert_eq!((same_t[0].velocity, same_t[1].velocity), (0.0, 0.0));
        // One sample has no difference: left as it was.
        let mut one = [at(0.0, 5.0)];
        velocity_from_position(&mut one);
        assert_eq!(one[0].velocity, -1.0);
    }

    /// SysId's noise floor, by hand: `v[i−4]` against the mean of the 9 samples ending at `i`.
    #[test]
    fn noise_floor_by_hand() {
        // One window: mean 1, its middle sample 9 → RMS 8.
        let mut v = vec![0.0, 0.0, 0.0, 0.0, 9.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(noise_floor(&v), 8.0);
        // Two windows: differences 8 and −1 → √(65/2).
        v.push(0.0);
        assert!((noise_floor(&v) - 32.5_f64.sqrt()).abs() < 1e-12);
        // Under 9 samples there is no window.
        assert_eq!(noise_floor(&v[..8]), 0.0);
    }

    /// Central differences over the mean `dt` of the intervals with `0 < dt < 0.5 s` (an
    /// interval of 0 or of 0.5 s is left out of the mean), 0 at the ends.
    #[test]
    fn accelerations_by_hand() {
        let s: Vec<Sample> = [
            (0.0, 0.0),
            (0.125, 1.0),
            (0.25, 4.0),
            (0.25, 9.0),
            (0.75, 16.0),
        ]
        .iter()
        .map(|&(t, velocity)| Sample {
            t,
            voltage: 0.0,
            position: 0.0,
            velocity,
        })
        .collect();
        let a = accelerations(&s);
        let want = [0.0, 16.0, 32.0, 48.0, 0.0];
        assert_eq!(a.len(), 5);
        for (got, want) in a.iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "{a:?}");
        }
        // Three samples are enough for one difference; two are not.
        assert!((accelerations(&s[..3])[1] - 16.0).abs() < 1e-9);
        assert_eq!(accelerations(&s[..2]), [0.0, 0.0]);
        // No usable interval at all: zeros, not NaN.
        let still: Vec<Sample> = s.iter().map(|x| Sample { t: 1.0, ..*x }).collect();
        assert_eq!(accelerations(&still), [0.0; 5]);
    }

    /// SysId's minimum is 2 samples a test (InvalidDataError below it): 2 pass that check, and
    /// fail later for what they are, too little motion.
    #[test]
    fn two_samples_are_enough_to_be_looked_at() {
        let two = vec![TestData {
            kind: TestKind::QuasistaticForward,
            samples: vec![at(0.0, 0.0), at(0.02, 0.0)],
        }];
        assert_eq!(fit(&two), Err(FitError::NoQuasistaticData));
        let one = vec![TestData {
            kind: TestKind::QuasistaticReverse,
            samples: vec![at(0.0, 0.0)],
        }];
        assert_eq!(
            fit(&one),
            Err(FitError::TooFewSamples("quasistatic-reverse"))
        );
    }

    /// The preprocessing as CHARACTERIZE.md §1.3 states it, checked on the fit's own points:
    /// the threshold is the smallest quasistatic noise floor; quasistatic points have a voltage,
    /// `|v|` at or above it and `a ≠ 0`; each dynamic test runs from its peak acceleration (in
    /// its own direction) to the first sample past 90 % of its top speed.
    #[test]
    fn preprocessing_keeps_what_sysid_keeps() {
        let p = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.004,
        };
        let mut tests = synthetic(p, 0.005, 1.0, 7.0, 3.0);
        // A moving sample logged at 0 V: SysId drops quasistatic points with |V| ≤ 0.
        let mid = tests[0].samples.len() / 2;
        assert!(tests[0].samples[mid].velocity.abs() > 0.1);
        tests[0].samples[mid].voltage = 0.0;
        let f = fit(&tests).unwrap();
        let floor =
            |t: &TestData| noise_floor(&t.samples.iter().map(|s| s.velocity).collect::<Vec<_>>());
        let qs = floor(&tests[0]).min(floor(&tests[1]));
        assert!(
            qs > 0.0 && f.velocity_threshold == qs,
            "{} {qs}",
            f.velocity_threshold
        );
        assert!(floor(&tests[2]).min(floor(&tests[3])) != qs);
        assert_eq!(f.n, f.points.len());
        for t in &tests {
            let mine: Vec<&Point> = f.points.iter().filter(|x| x.kind == t.kind).collect();
            assert!(!mine.is_empty(), "{:?}", t.kind);
            if !t.kind.is_dynamic() {
                assert!(
                    mine.iter().all(|x| x.voltage != 0.0
                        && x.velocity.abs() >= qs
                        && x.acceleration != 0.0)
                );
                continue;
            }
            let acc = accelerations(&t.samples);
            let sign = t.kind.sign();
            let peak = acc
                .iter()
                .map(|a| a * sign)
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(mine[0].acceleration * sign, peak, "{:?}", t.kind);
            let top = t
                .samples
                .iter()
                .map(|s| s.velocity.abs())
                .fold(0.0, f64::max);
            let first_fast = t
                .samples
                .iter()
                .find(|s| s.velocity.abs() > 0.9 * top)
                .unwrap();
            assert_eq!(
                mine.last().unwrap().velocity,
                first_fast.velocity,
                "{:?}",
                t.kind
            );
            assert!(
                mine[..mine.len() - 1]
                    .iter()
                    .all(|x| x.velocity.abs() <= 0.9 * top)
            );
        }
    }

    /// The reported R² and RMSE are those of the model `a = α·v + β·V + γ·sgn(v)` with the
    /// reported gains (`α = −kV/kA`, `β = 1/kA`, `γ = −kS/kA`, CHARACTERIZE.md §1.4) over the
    /// reported points: R² adjusted for 3 regressors, the total sum of squares uncentered.
    #[test]
    fn fit_reports_its_own_residuals() {
        let p = Plant {
            ks: 0.3,
            kv: 0.12,
            ka: 0.006,
        };
        let mut tests = synthetic(p, 0.005, 1.0, 6.0, 3.0);
        // Noise, so the residuals are not all zero: a deterministic ±2 % on every velocity.
        for t in &mut tests {
            for (i, s) in t.samples.iter_mut().enumerate() {
                s.velocity *= if i % 3 == 0 { 1.02 } else { 0.99 };
            }
        }
        let f = fit(&tests).unwrap();
        let (alpha, beta, gamma) = (-f.kv / f.ka, 1.0 / f.ka, -f.ks / f.ka);
        let n = f.points.len() as f64;
        let sse: f64 = f
            .points
            .iter()
            .map(|x| {
                let e = x.acceleration
                    - (alpha * x.velocity + beta * x.voltage + gamma * x.velocity.signum());
                e * e
            })
            .sum();
        let sst: f64 = f
            .points
            .iter()
            .map(|x| x.acceleration * x.acceleration)
            .sum();
        assert!(sse > 0.0);
        let rmse = (sse / n).sqrt();
        let r2 = 1.0 - (sse / (n - 3.0)) / (sst / (n - 1.0));
        assert!((f.rmse - rmse).abs() <= 1e-9 * rmse, "{} {rmse}", f.rmse);
        assert!((f.r2 - r2).abs() <= 1e-9, "{} {r2}", f.r2);
        assert!(f.r2 < 1.0);
    }

    /// Dynamic tests whose mechanism never moved have nothing to trim to: NoDynamicData, the
    /// error SysId raises, not a panic.
    #[test]
    fn dynamic_tests_that_never_moved_are_refused() {
        let p = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.004,
        };
        let mut tests = synthetic(p, 0.005, 1.0, 7.0, 3.0);
        for t in &mut tests[2..] {
            for s in &mut t.samples {
                s.position = 0.0;
                s.velocity = 0.0;
            }
        }
        assert_eq!(fit(&tests).err(), Some(FitError::NoDynamicData));
    }

    /// The closed form against the Riccati recursion it solves, iterated to convergence (an
    /// independent route to the same `K`, CHARACTERIZE.md §1.5), and SysId's `Ka < 1e-7` cut.
    #[test]
    fn velocity_lqr_matches_the_iterated_riccati_equation() {
        let p = Plant {
            ks: 0.1,
            kv: 0.12,
            ka: 0.02,
        };
        let (dt, qv, rv) = (0.02, 0.5, 7.0);
        let a = (-p.kv / p.ka * dt).exp();
        let b = (a - 1.0) * (1.0 / p.ka) / (-p.kv / p.ka);
        let (q, r) = (1.0 / (qv * qv), 1.0 / (rv * rv));
        let mut pp = q;
        for _ in 0..10_000 {
            pp = a * a * pp - a * a * b * b * pp * pp / (r + b * b * pp) + q;
        }
        let k = a * b * pp / (r + b * b * pp);
        let got = velocity_lqr_kp(p, dt, qv, rv);
        assert!((got - k).abs() <= 1e-9 * k, "{got} {k}");
        // At kA = 1e-7 (a 1 µs loop, so the discretized plant is not 0) a gain; just under, 0.
        assert!(velocity_lqr_kp(Plant { ka: 1e-7, ..p }, 1e-6, qv, rv) > 0.0);
        assert_eq!(
            velocity_lqr_kp(Plant { ka: 0.9e-7, ..p }, 1e-6, qv, rv),
            0.0
        );
        assert_eq!(velocity_lqr_kp(Plant { kv: 0.0, ..p }, dt, qv, rv), 0.0);
    }

    /// AdvantageKit's formula on the mean wheel, for either direction of turn; exactly one
    /// turn is enough, a wheel turning 1e-9 rad counts as turning.
    #[test]
    fn wheel_radius_either_direction_and_its_limits() {
        let base = 0.4;
        let w = [80.0, -100.0, 120.0, 100.0];
        let r = wheel_radius(-4.0 * core::f64::consts::PI, base, &w).unwrap();
        let gyro = 4.0 * core::f64::consts::PI;
        assert_eq!(r.gyro_rad, gyro);
        assert!((r.mean_m - gyro * base / 100.0).abs() < 1e-15);
        assert!((r.per_module_m[1] - gyro * base / 100.0).abs() < 1e-15);
        assert!((r.per_module_m[0] - gyro * base / 80.0).abs() < 1e-15);
        assert!(wheel_radius(TAU, base, &w).is_ok());
        assert!(wheel_radius(-TAU, base, &[1e-9; 4]).is_ok());
        assert_eq!(
            wheel_radius(TAU, base, &[]),
            Err(WheelRadiusError::WheelStill)
        );
        assert_eq!(
            wheel_radius(-6.0, base, &w),
            Err(WheelRadiusError::UnderOneTurn(6.0))
        );
    }

    /// Jacobi on a coupled matrix with known eigenpairs: [[3, 1], [1, 2]] has λ = 2.5 ± √1.25
    /// with eigenvectors (1, λ − 3) (largest component first for the larger λ, second for the
    /// smaller), and 7 is alone.
    #[test]
    fn excitation_of_a_coupled_matrix() {
        let mut e = excitation([[3.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 7.0]]);
        e.sort_by_key(|x| x.0);
        let big = 2.5 + 1.25_f64.sqrt();
        let small = 2.5 - 1.25_f64.sqrt();
        let comp = |l: f64| {
            let (x, y) = (1.0_f64, l - 3.0);
            x.abs().max(y.abs()) / x.hypot(y)
        };
        assert_eq!(e.iter().map(|x| x.0).collect::<Vec<_>>(), [0, 1, 2]);
        assert!((e[0].1.abs() - big * comp(big)).abs() < 1e-9, "{e:?}");
        assert!((e[1].1.abs() - small * comp(small)).abs() < 1e-9, "{e:?}");
        assert!((e[2].1.abs() - 7.0).abs() < 1e-9, "{e:?}");
    }

    /// A fitted kS within 0.01 V below 0 is 0 with a warning and a valid fit; further below, it
    /// is SysId's wrong sign and the fit is invalid.
    #[test]
    fn a_slightly_negative_ks_is_zero_and_a_negative_one_is_invalid() {
        for (ks, clamped) in [(-0.005, true), (-0.05, false)] {
            let p = Plant {
                ks,
                kv: 0.1268,
                ka: 0.004,
            };
            let f = fit(&synthetic(p, 0.005, 1.0, 7.0, 3.0)).unwrap();
            let said = |w: &str| f.warnings.iter().any(|x| x.contains(w));
            if clamped {
                assert!(
                    f.ks == 0.0 && f.valid && said("taken as 0"),
                    "{:?}",
                    f.warnings
                );
            } else {
                assert!(
                    f.ks < -0.01 && !f.valid && said("kS has the wrong sign"),
                    "{:?}",
                    f.warnings
                );
            }
        }
    }

    /// SysId's `CheckOLSDataQuality` names the regressor that was not excited: a mechanism
    /// that never gets past 0.07 units/s (kV 100) leaves Σv² tiny, so kV is flagged and the fit
    /// is invalid, though its numbers are right.
    #[test]
    fn a_barely_moving_mechanism_under_excites_kv() {
        let p = Plant {
            ks: 0.25,
            kv: 100.0,
            ka: 5.0,
        };
        let f = fit(&synthetic(p, 0.005, 1.0, 7.0, 3.0)).unwrap();
        assert!((f.kv - p.kv).abs() / p.kv < 0.01, "{}", f.kv);
        assert!(!f.valid);
        assert_eq!(f.warnings.len(), 1, "{:?}", f.warnings);
        assert!(
            f.warnings[0].starts_with("kV is under-excited"),
            "{:?}",
            f.warnings
        );
    }

    /// SysId's docs: an acceleration R² under 0.2 makes kA "of dubious quality". Velocity noise
    /// of ±3 units/s (differentiated, it swamps the acceleration) brings R² there.
    #[test]
    fn noise_that_swamps_the_acceleration_is_reported() {
        let p = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.004,
        };
        let mut tests = synthetic(p, 0.005, 1.0, 7.0, 3.0);
        for t in &mut tests {
            for (i, s) in t.samples.iter_mut().enumerate() {
                s.velocity += 3.0 * (i as f64 * 2.3).sin();
            }
        }
        let f = fit(&tests).unwrap();
        assert!(f.r2 < 0.2, "{}", f.r2);
        assert!(
            f.warnings.iter().any(|w| w.contains("is under 0.2")),
            "{:?}",
            f.warnings
        );
        // The clean data say nothing of the kind.
        let clean = fit(&synthetic(p, 0.005, 1.0, 7.0, 3.0)).unwrap();
        assert!(clean.warnings.is_empty(), "{:?}", clean.warnings);
    }

    /// A pivot that is positive but under 1e-14 of its diagonal is numerically singular: None,
    /// not a solution divided by 1e-15.
    #[test]
    fn cholesky_refuses_a_nearly_singular_matrix() {
        let a = [[1.0, 1.0, 0.0], [1.0, 1.0 + 1e-15, 0.0], [0.0, 0.0, 1.0]];
        assert!(a[1][1] - a[0][1] * a[0][1] > 0.0);
        assert!(cholesky_solve(a, [1.0; 3]).is_none());
    }

    /// The linear regime against a plain RK4 integration of the textbook motor
    /// `kA·x″ = 12·kP·(s − x) − kV·x′` (no friction, no saturation: `kP·s` < 1, a current limit
    /// out of reach): rise time, overshoot and settling agree within the simulator's 1 ms steps.
    #[test]
    fn position_step_agrees_with_the_linear_motor_when_nothing_saturates() {
        let plant = Plant {
            ks: 0.0,
            kv: 0.1268,
            ka: 0.0033,
        };
        let drive = Drive {
            current_limit_a: 1e6,
            delay_s: 0.0,
            ..neo_drive()
        };
        let (kp, step, band) = (0.3, 1.0, 0.02);
        let got = position_step(plant, drive, kp, 0.0, step, band, 1.5);
        // RK4 at 10 µs.
        let h = 1e-5;
        let (mut x, mut v, mut t) = (0.0_f64, 0.0_f64, 0.0_f64);
        let acc = |x: f64, v: f64| (12.0 * kp * (step - x) - plant.kv * v) / plant.ka;
        let (mut t10, mut t90, mut peak, mut last_out) = (None, None, 0.0_f64, 0.0);
        while t < 1.5 {
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += h;
            if t10.is_none() && x >= 0.1 * step {
                t10 = Some(t);
            }
            if t90.is_none() && x >= 0.9 * step {
                t90 = Some(t);
            }
            peak = peak.max(x);
            if (step - x).abs() > band {
                last_out = t;
            }
        }
        let rise = t90.unwrap() - t10.unwrap();
        let over = (peak / step - 1.0) * 100.0;
        assert!(over > 5.0, "an underdamped case: {over}");
        assert!(
            (got.rise_s.unwrap() - rise).abs() < 0.003,
            "{got:?} rise {rise}"
        );
        assert!(
            (got.overshoot_pct - over).abs() < 1.5,
            "{got:?} overshoot {over}"
        );
        assert!(
            (got.settling_s.unwrap() - last_out).abs() < 0.01,
            "{got:?} settling {last_out}"
        );
    }

    /// Saturated against a current limit: the winding gets `I·R` above the back-EMF, so the
    /// rotor accelerates at `I·R/kA` from rest and the rise from 10 % to 90 % of a step is
    /// `√(1.8·s/a) − √(0.2·s/a)` (before the 12 V ceiling: kV·v + I·R stays under 12 V here).
    #[test]
    fn position_step_under_a_current_limit_accelerates_at_ir_over_ka() {
        let plant = Plant {
            ks: 0.0,
            kv: 0.1268,
            ka: 0.0033,
        };
        let drive = neo_drive();
        let a = drive.current_limit_a * drive.resistance_ohm / plant.ka;
        let step = 3.0;
        assert!(
            plant.kv * (1.8 * step * a).sqrt() + drive.current_limit_a * drive.resistance_ohm
                < 12.0
        );
        let rise = (1.8 * step / a).sqrt() - (0.2 * step / a).sqrt();
        let got = position_step(plant, drive, 100.0, 0.0, step, 0.05, 1.5);
        assert!(
            (got.rise_s.unwrap() - rise).abs() < 0.03 * rise,
            "{got:?} rise {rise}"
        );
    }

    /// What the response says at its limits: no gain never moves (no rise, no overshoot, never
    /// settles); a step inside the band is settled from the start.
    #[test]
    fn position_step_at_its_limits() {
        let plant = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.0033,
        };
        let r = position_step(plant, neo_drive(), 0.0, 0.0, 1.0, 0.05, 0.5);
        assert_eq!((r.rise_s, r.overshoot_pct, r.settling_s), (None, 0.0, None));
        let r = position_step(plant, neo_drive(), 1.0, 0.0, 0.04, 0.05, 0.5);
        assert_eq!(r.settling_s, Some(0.0));
    }

    /// The documented contract of the gain search, checked against the simulator itself: the
    /// gains lie on the 16 × 11 grid, the predictions are the worst case of their own step
    /// responses, no grid point that meets the limits (≤ 5 % overshoot, ≤ 10 % on the pessimistic
    /// plant: kS and kA +30 %, twice the delay) settles more than half a period sooner, and
    /// impossible limits give None.
    #[test]
    fn chosen_gains_are_the_best_on_the_grid() {
        let plant = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.0033,
        };
        let drive = neo_drive();
        let steps = [3.2, 1.07, 0.36];
        let (band, range, kd_max) = (0.071, (0.2, 2.0), 0.02);
        let g = choose_position_gains(plant, drive, &steps, band, range, kd_max).unwrap();
        let kp_at = |i: usize| range.0 * (range.1 / range.0).powf(i as f64 / 15.0);
        assert!((0..16).any(|i| (kp_at(i) - g.kp).abs() < 1e-12), "{g:?}");
        assert!(
            (0..11).any(|j| (kd_max * f64::from(j) / 10.0 - g.kd).abs() < 1e-12),
            "{g:?}"
        );
        let worst = |kp: f64, kd: f64| -> Option<(f64, f64)> {
            let mut w = (0.0_f64, 0.0_f64);
            for &st in &steps {
                let r = position_step(plant, drive, kp, kd, st, band, 1.5);
                let pess = position_step(
                    Plant {
                        ks: plant.ks * 1.3,
                        ka: plant.ka * 1.3,
                        ..plant
                    },
                    Drive {
                        delay_s: drive.delay_s * 2.0,
                        ..drive
                    },
                    kp,
                    kd,
                    st,
                    band,
                    1.5,
                );
                if r.overshoot_pct > 5.0 || pess.overshoot_pct > 10.0 || pess.settling_s.is_none() {
                    return None;
                }
                w = (w.0.max(r.settling_s?), w.1.max(r.overshoot_pct));
            }
            Some(w)
        };
        let mine = worst(g.kp, g.kd).expect("the chosen gains meet the limits");
        assert_eq!((g.predicted_settling_s, g.predicted_overshoot_pct), mine);
        // Ties (within half a period) go to the smaller gains: a later point replaces the best
        // only when it is more than half a period better, so every feasible point searched
        // before the chosen one (kP outer, kD inner) settles later than it.
        let ci = (0..16).find(|&i| (kp_at(i) - g.kp).abs() < 1e-12).unwrap();
        let cj = (0..11)
            .find(|&j| (kd_max * f64::from(j) / 10.0 - g.kd).abs() < 1e-12)
            .unwrap();
        let half = drive.period_s * 0.5;
        for i in 0..16 {
            for j in 0..11 {
                if let Some((settle, _)) = worst(kp_at(i), kd_max * f64::from(j) / 10.0) {
                    assert!(settle >= mine.0 - half, "{i} {j}: {settle} < {mine:?}");
                    if (i, j) < (ci, cj) {
                        assert!(settle > mine.0, "{i} {j}: {settle} ties {mine:?}");
                    }
                }
            }
        }
        assert!(g.method.contains("16 kP × 11 kD") && g.method.contains("1 ms delay, 20 A"));
        // A gain range far too small to overcome friction inside the band: nothing qualifies.
        assert_eq!(
            choose_position_gains(plant, drive, &steps, band, (0.01, 0.02), kd_max),
            None
        );
    }

    /// The measurement delay is whole loop periods of dead time: 20 ms of it makes the same
    /// loop ring (far more overshoot) where none settles cleanly.
    #[test]
    fn position_step_delays_the_measurement() {
        let plant = Plant {
            ks: 0.0,
            kv: 0.1268,
            ka: 0.0033,
        };
        let at = |delay_s: f64| {
            let drive = Drive {
                current_limit_a: 1e6,
                delay_s,
                ..neo_drive()
            };
            position_step(plant, drive, 0.3, 0.0, 1.0, 0.02, 1.5)
        };
        let (prompt, late) = (at(0.0), at(0.02));
        assert!(
            late.overshoot_pct > prompt.overshoot_pct + 10.0,
            "{prompt:?} {late:?}"
        );
    }

    /// A fully coupled symmetric 3×3 matrix needs many Jacobi rotations, each mixing the
    /// eigenvector columns already rotated. Checked against an independent computation: the
    /// eigenvalues as the roots of the characteristic polynomial (the trigonometric solution of
    /// a cubic with three real roots, Smith, "Eigenvalues of a symmetric 3×3 matrix", CACM 4(4),
    /// 1961), each eigenvector as the cross product of two rows of `A − λI`, itself checked by
    /// `A·v = λ·v`. The second matrix's first pivot has nearly equal diagonal entries (a
    /// rotation of almost exactly 45°).
    #[test]
    fn excitation_of_fully_coupled_matrices() {
        for m in [
            [[6.0, -2.0, 1.0], [-2.0, 3.0, 2.5], [1.0, 2.5, -1.0]],
            [[5.0, 3.0, 0.5], [3.0, 5.001, 1.0], [0.5, 1.0, -2.0]],
        ] {
            excitation_agrees_with_the_characteristic_polynomial(m);
        }
    }

    /// Diagonal entries equal but for 1e-60, coupled by 1: one rotation of exactly 45° (`t =
    /// 1/(|θ| + √(θ² + 1))` with θ = 5e-61) diagonalises the pair, to eigenvalues ±1 with
    /// eigenvectors (1, ±1)/√2, so `λ ·` the largest component is ±1/√2. A rotation angle
    /// that is only nearly right for small θ converges too slowly to get there in the
    /// iteration's 100 rotations.
    #[test]
    fn excitation_of_a_nearly_equal_diagonal_pair() {
        let mut got: Vec<f64> = excitation([[0.0, 1.0, 0.0], [1.0, 1e-60, 0.0], [0.0, 0.0, 2.0]])
            .iter()
            .map(|x| x.1.abs())
            .collect();
        got.sort_by(f64::total_cmp);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            got.iter()
                .zip([h, h, 2.0])
                .all(|(g, w)| (g - w).abs() < 1e-12),
            "{got:?}"
        );
    }

    fn excitation_agrees_with_the_characteristic_polynomial(m: [[f64; 3]; 3]) {
        let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
        let off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        let p = (((0..3).map(|i| (m[i][i] - q).powi(2)).sum::<f64>() + 2.0 * off) / 6.0).sqrt();
        let b = |i: usize, j: usize| (m[i][j] - if i == j { q } else { 0.0 }) / p;
        let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
            - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
            + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
        let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let lambdas = [0.0, 1.0, 2.0].map(|k: f64| q + 2.0 * p * (phi + k * TAU / 3.0).cos());
        let mut want: Vec<(usize, f64)> = lambdas
            .iter()
            .map(|&l| {
                // The longest cross product of two rows of A − λI (two rows may be parallel).
                let row = |i: usize| [0, 1, 2].map(|j| m[i][j] - if i == j { l } else { 0.0 });
                let cross = |a: [f64; 3], b: [f64; 3]| {
                    [
                        a[1] * b[2] - a[2] * b[1],
                        a[2] * b[0] - a[0] * b[2],
                        a[0] * b[1] - a[1] * b[0],
                    ]
                };
                let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let v = [(0, 1), (0, 2), (1, 2)]
                    .map(|(a, b)| cross(row(a), row(b)))
                    .into_iter()
                    .max_by(|a, b| norm(*a).total_cmp(&norm(*b)))
                    .unwrap();
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                let v = v.map(|c| c / n);
                for i in 0..3 {
                    let av: f64 = (0..3).map(|j| m[i][j] * v[j]).sum();
                    assert!((av - l * v[i]).abs() < 1e-12, "the oracle: λ {l}, v {v:?}");
                }
                let j = (0..3)
                    .max_by(|&x, &y| v[x].abs().total_cmp(&v[y].abs()))
                    .unwrap();
                (j, (l * v[j]).abs())
            })
            .collect();
        // Eigenvalues at least 3 apart (7.01, 3.57, −2.58; 8.11, 2.03, −2.14): none degenerate.
        assert!(
            lambdas
                .iter()
                .all(|&l| lambdas.iter().filter(|&&k| (k - l).abs() < 0.5).count() == 1)
        );
        let mut got: Vec<(usize, f64)> = excitation(m).iter().map(|&(j, x)| (j, x.abs())).collect();
        want.sort_by(|a, b| a.1.total_cmp(&b.1));
        got.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert_eq!(got.len(), 3);
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.0, w.0, "{m:?}: {got:?} {want:?}");
            assert!((g.1 - w.1).abs() < 1e-12, "{m:?}: {got:?} {want:?}");
        }
    }

    /// The sample times, exactly: with no inertia (kA = 0) and no limit, a saturated loop
    /// (`kP` = 1000) moves the rotor at full speed, 12 V / kV = 1 unit/s, from the first period
    /// on; the first period's trapezoid (speed 0 → 1) makes the position at the end of period n
    /// `(n − ½)·dt`. With 10 ms periods a 1-unit step with a 0.05 band is first inside the band
    /// at the end of period 96 (0.955; period 95 ends at 0.945) and never leaves it: settled at
    /// 0.96 s. 10 % is reached at the end of period 11 (0.105), 90 % at the end of period 91
    /// (0.905): a 0.8 s rise. Past the target (1.005 at the end of period 101) the loop
    /// reverses, and a speed that would cross zero stops at rest (the friction model) for that
    /// period, so the rotor coasts half a period's travel further: a 1.01 peak, 1 % overshoot,
    /// then chatter within ±0.01. A settling time counted a period early or late is off by
    /// 10 ms.
    #[test]
    fn position_step_times_its_samples_exactly() {
        let plant = Plant {
            ks: 0.0,
            kv: 12.0,
            ka: 0.0,
        };
        let drive = Drive {
            full_v: 12.0,
            current_limit_a: 1e6,
            resistance_ohm: 0.1,
            period_s: 0.01,
            delay_s: 0.0,
        };
        let r = position_step(plant, drive, 1000.0, 0.0, 1.0, 0.05, 1.5);
        assert!((r.settling_s.unwrap() - 0.96).abs() < 1e-9, "{r:?}");
        assert!((r.rise_s.unwrap() - 0.8).abs() < 1e-9, "{r:?}");
        assert!((r.overshoot_pct - 1.0).abs() < 1e-9, "{r:?}");
    }

    /// One grid point of the gain search, measured as the search's contract describes it.
    #[derive(Debug, Clone, Copy)]
    struct Candidate {
        kp: f64,
        kd: f64,
        /// The fitted plant's worst settling time (`None`: some step never settles).
        settle: Option<f64>,
        /// The fitted plant's worst overshoot, %.
        over: f64,
        /// The pessimistic plant's (kS and kA +30 %, twice the delay) worst overshoot, %.
        pess_over: f64,
        /// Whether the pessimistic plant settled every step.
        pess_settled: bool,
    }

    impl Candidate {
        fn measure(plant: Plant, drive: Drive, steps: &[f64], band: f64, kp: f64, kd: f64) -> Self {
            let pess = Plant {
                ks: plant.ks * 1.3,
                ka: plant.ka * 1.3,
                ..plant
            };
            let pess_drive = Drive {
                delay_s: drive.delay_s * 2.0,
                ..drive
            };
            let mut c = Candidate {
                kp,
                kd,
                settle: Some(0.0),
                over: 0.0,
                pess_over: 0.0,
                pess_settled: true,
            };
            for &s in steps {
                let r = position_step(plant, drive, kp, kd, s, band, 1.5);
                let p = position_step(pess, pess_drive, kp, kd, s, band, 1.5);
                c.settle = c.settle.zip(r.settling_s).map(|(a, b)| a.max(b));
                c.over = c.over.max(r.overshoot_pct);
                c.pess_over = c.pess_over.max(p.overshoot_pct);
                c.pess_settled &= p.settling_s.is_some();
            }
            c
        }

        /// Both plants settle, ≤ 5 % overshoot on the fitted one, ≤ 10 % on the pessimistic.
        fn meets_the_limits(&self) -> bool {
            self.settle.is_some() && self.pess_settled && self.over <= 5.0 && self.pess_over <= 10.0
        }
    }

    /// A plant and grid where the limits decide: a 40 A limit, kP up to 5 and kD up to 0.02
    /// (the same NEO fit). Every grid point that settles sooner overshoots more than 5 % on the
    /// fitted plant or 10 % on the pessimistic one, and some only the latter; the shortest
    /// settling that meets both is reached by two grid points, and the first searched (the
    /// smaller gains) is chosen. Derived here from the documented contract over the whole grid
    /// (kP outer, kD inner).
    #[test]
    fn the_limits_and_the_tie_rule_decide_the_chosen_gains() {
        let plant = Plant {
            ks: 0.25,
            kv: 0.1268,
            ka: 0.0033,
        };
        let drive = Drive {
            current_limit_a: 40.0,
            ..neo_drive()
        };
        let steps = [3.2, 1.07, 0.36];
        let (band, range, kd_max): (f64, (f64, f64), f64) = (0.071, (0.2, 5.0), 0.02);
        let grid: Vec<Candidate> = (0..16_u8)
            .flat_map(|i| (0..11_u8).map(move |j| (i, j)))
            .map(|(i, j)| {
                let kp = range.0 * (range.1 / range.0).powf(f64::from(i) / 15.0);
                let kd = kd_max * f64::from(j) / 10.0;
                Candidate::measure(plant, drive, &steps, band, kp, kd)
            })
            .collect();
        let half = drive.period_s * 0.5;
        let best = grid
            .iter()
            .filter(|c| c.meets_the_limits())
            .filter_map(|c| c.settle)
            .fold(f64::INFINITY, f64::min);
        let winners: Vec<&Candidate> = grid
            .iter()
            .filter(|c| c.meets_the_limits() && c.settle.is_some_and(|s| s < best + half))
            .collect();
        assert!(winners.len() >= 2, "a tie: {winners:?}");
        // The limits bind: every point that settles sooner fails one, some only the pessimistic.
        let faster: Vec<&Candidate> = grid
            .iter()
            .filter(|c| c.pess_settled && c.settle.is_some_and(|s| s < best - half))
            .collect();
        assert!(faster.iter().all(|c| !c.meets_the_limits()), "{faster:?}");
        assert!(
            faster.iter().any(|c| c.over <= 5.0 && c.pess_over > 10.0),
            "{faster:?}"
        );
        let g = choose_position_gains(plant, drive, &steps, band, range, kd_max).unwrap();
        let first = winners[0];
        assert_eq!(
            (
                g.kp,
                g.kd,
                Some(g.predicted_settling_s),
                g.predicted_overshoot_pct
            ),
            (first.kp, first.kd, first.settle, first.over),
            "{g:?}, the first of {winners:?}"
        );
    }
}
