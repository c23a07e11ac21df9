//! The NEO brushless motor, as a first-order model, and the SPARK's slot PID controller.
//!
//! Motor facts: REV NEO datasheet (free speed 5676 rpm at 12 V, stall current 105 A, free
//! current 1.8 A), also quoted in the seed document ("12V nominal, 5676 RPM free speed").
//! The dynamics are first order: the rotor speed approaches the speed the applied voltage would
//! give unloaded, `ω_ss = V/12 V · 5676 rpm`, with a time constant that stands in for the load
//! the rotor sees (a swerve steering stage is light, a drive motor carries part of the robot).
//! With the output neutral the rotor decays toward rest: quickly in brake mode (windings
//! shorted), slowly in coast.
//!
//! # The motor's feedforward constants (its truth, for characterization)
//!
//! The model is a DC motor (resistance `R = V_nom / I_stall`, speed constant
//! `Kv = ω_free / V_nom`, torque constant `Kt = 1 / Kv`) turning a load whose inertia, reflected
//! to the rotor, is `J`, against Coulomb friction. Written as the voltage it takes (the form
//! WPILib SysId fits, CHARACTERIZE.md §1.4: `V = kS·sgn(v) + kV·v + kA·a`, v and a of the rotor):
//! * `kV = 1 / Kv` — V per rotor rotation per second: `60 · V_nom / free rpm`;
//! * `kA = R · J · Kv · kV = τ · kV` — V per rotor rotation per second², where `τ = R·J·Kv²` is
//!   the loaded time constant ([`NeoParams::time_constant_s`]; `J = J_mechanism / ratio²`
//!   through the gearing: [`NeoParams::with_inertia`]);
//! * `kS` — the friction torque as a voltage, `R · T_friction / Kt` ([`NeoParams::friction_v`]):
//!   below it a rotor at rest does not start (stiction), and a turning one feels it against
//!   its motion, driven or braking.
//!
//! [`NeoParams::feedforward`] gives the three; the tests below check the model has exactly
//! them.

/// Physical constants of a NEO and its load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeoParams {
    /// Free speed at `nominal_voltage`, rpm (NEO datasheet: 5676).
    pub free_speed_rpm: f64,
    /// The voltage the free speed is quoted at, V.
    pub nominal_voltage: f64,
    /// Stall current at `nominal_voltage`, A (NEO datasheet: 105).
    pub stall_current: f64,
    /// Time constant of the loaded rotor under drive or brake, s.
    pub time_constant_s: f64,
    /// Time constant of a coasting rotor (viscous losses only), s.
    pub coast_time_constant_s: f64,
    /// Coulomb friction of rotor, gears and load, as the voltage that balances it (kS), V.
    /// 0 unless a scenario's `[truth]` sets it.
    pub friction_v: f64,
}

/// A motor's feedforward constants in rotor units (SysId's "Simple" model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedforward {
    /// V.
    pub ks: f64,
    /// V per rotor rotation per second.
    pub kv: f64,
    /// V per rotor rotation per second squared.
    pub ka: f64,
}

impl NeoParams {
    /// A NEO turning a swerve module's steering stage (light load).
    pub const STEER: Self = Self {
        free_speed_rpm: 5676.0,
        nominal_voltage: 12.0,
        stall_current: 105.0,
        time_constant_s: 0.03,
        coast_time_constant_s: 0.2,
        friction_v: 0.0,
    };
    /// A NEO driving a wheel on the floor (carries a quarter of the robot's inertia).
    pub const DRIVE: Self = Self {
        free_speed_rpm: 5676.0,
        nominal_voltage: 12.0,
        stall_current: 105.0,
        time_constant_s: 0.25,
        coast_time_constant_s: 1.5,
        friction_v: 0.0,
    };
}

impl NeoParams {
    /// These dynamics with another motor's free speed and stall current (NEO 550, Vortex).
    #[must_use]
    pub const fn with_motor(self, free_speed_rpm: f64, stall_current: f64) -> Self {
        Self {
            free_speed_rpm,
            stall_current,
            ..self
        }
    }

    /// Winding resistance, Ω (`V_nom / I_stall`).
    #[must_use]
    pub fn resistance(&self) -> f64 {
        self.nominal_voltage / self.stall_current
    }

    /// Speed constant, rad/s per V (`ω_free / V_nom`).
    #[must_use]
    pub fn kv_rad_per_s_per_v(&self) -> f64 {
        self.free_speed_rpm / 60.0 * std::f64::consts::TAU / self.nominal_voltage
    }

    /// The inertia at the rotor this model's time constant stands for, kg·m² (`τ / (R·Kv²)`).
    #[must_use]
    pub fn rotor_inertia_kg_m2(&self) -> f64 {
        let kv = self.kv_rad_per_s_per_v();
        self.time_constant_s / (self.resistance() * kv * kv)
    }

    /// These dynamics turning a mechanism of inertia `mechanism_kg_m2` (at the output) through
    /// `ratio` rotor rotations per output rotation: `τ = R · Kv² · J / ratio²`. The coast time
    /// constant (viscous losses) scales with it.
    #[must_use]
    pub fn with_inertia(self, mechanism_kg_m2: f64, ratio: f64) -> Self {
        let kv = self.kv_rad_per_s_per_v();
        let tau = self.resistance() * kv * kv * mechanism_kg_m2 / (ratio * ratio);
        Self {
            time_constant_s: tau,
            coast_time_constant_s: self.coast_time_constant_s * tau / self.time_constant_s,
            ..self
        }
    }

    /// These dynamics with Coulomb friction `volts` (kS).
    #[must_use]
    pub const fn with_friction(self, volts: f64) -> Self {
        Self {
            friction_v: volts,
            ..self
        }
    }

    /// kS, kV, kA of this motor and its load, rotor units (see the module documentation).
    #[must_use]
    pub fn feedforward(&self) -> Feedforward {
        let kv = 60.0 * self.nominal_voltage / self.free_speed_rpm;
        Feedforward {
            ks: self.friction_v,
            kv,
            ka: self.time_constant_s * kv,
        }
    }
}

/// The rotor of one NEO: position and velocity in the motor's own positive direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Neo {
    pub params: NeoParams,
    /// Rotor position, rotations.
    pub position_rot: f64,
    /// Rotor velocity, rpm.
    pub velocity_rpm: f64,
    /// Winding current at the last step, A (magnitude of the torque-producing current).
    pub current_a: f64,
}

impl Neo {
    #[must_use]
    pub const fn new(params: NeoParams) -> Self {
        Self {
            params,
            position_rot: 0.0,
            velocity_rpm: 0.0,
            current_a: 0.0,
        }
    }

    /// Advances the rotor by `dt_s` seconds with `voltage` across it (`None` = output neutral,
    /// `brake` says whether the neutral mode shorts the windings).
    pub fn step(&mut self, dt_s: f64, voltage: Option<f64>, brake: bool) {
        let p = self.params;
        let kv = p.free_speed_rpm / p.nominal_voltage; // rpm per volt
        let v0 = self.velocity_rpm;
        let drive = voltage.unwrap_or(0.0);
        // Friction opposes the motion; a rotor at rest starts only when the drive exceeds it.
        let dir = if v0 != 0.0 {
            v0.signum()
        } else if voltage.is_some() && drive.abs() > p.friction_v {
            drive.signum()
        } else {
            0.0
        };
        let (target, tau) = match voltage {
            Some(v) => ((v - p.friction_v * dir) * kv, p.time_constant_s),
            None if brake => (-p.friction_v * dir * kv, p.time_constant_s),
            // Coasting: the viscous decay, plus friction's deceleration kS / kA.
            None => (
                -p.friction_v * dir * kv * p.coast_time_constant_s / p.time_constant_s,
                p.coast_time_constant_s,
            ),
        };
        // Exact solution of the first-order system over the step (stable for any dt).
        let alpha = 1.0 - (-dt_s / tau).exp();
        let mut v1 = v0 + (target - v0) * alpha;
        if dir == 0.0 {
            // At rest, held by friction.
            v1 = 0.0;
        } else if v1 * dir < 0.0 {
            // It passed through zero within the step: on through it only if the drive beats
            // friction the other way (then friction opposes the new direction), else it stops.
            let through =
                voltage.is_some() && drive.abs() > p.friction_v && drive.signum() == v1.signum();
            v1 = if through {
                v0 + ((drive + p.friction_v * dir) * kv - v0) * alpha
            } else {
                0.0
            };
        }
        // Integrate position with the mean velocity over the step.
        self.position_rot += (v0 + v1) * 0.5 / 60.0 * dt_s;
        self.velocity_rpm = v1;
        // I = (V - back-EMF) / R with R = V_nom / I_stall.
        let resistance = p.nominal_voltage / p.stall_current;
        self.current_a = match voltage {
            Some(v) => ((v - v1 / kv) / resistance).abs(),
            None if brake => (v1 / kv / resistance).abs(),
            None => 0.0,
        };
    }
}

/// One PID slot's gains as the SPARK stores them (parameters 13–20 for slot 0, stride 8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    pub p: f64,
    pub i: f64,
    pub d: f64,
    pub f: f64,
    pub i_zone: f64,
    pub out_min: f64,
    pub out_max: f64,
}

impl Default for PidGains {
    /// REV's defaults (SparkParameters-v0.1.2: P/I/D/F/IZone 0, output −1…1).
    fn default() -> Self {
        Self {
            p: 0.0,
            i: 0.0,
            d: 0.0,
            f: 0.0,
            i_zone: 0.0,
            out_min: -1.0,
            out_max: 1.0,
        }
    }
}

/// The SPARK's closed-loop state: integral accumulator and the previous error, reset whenever
/// the control type changes or the output is disabled.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pid {
    pub i_accum: f64,
    prev_error: Option<f64>,
}

impl Pid {
    pub fn reset(&mut self) {
        self.i_accum = 0.0;
        self.prev_error = None;
    }

    /// One controller update: the duty-cycle output for `error` (setpoint − measurement, in the
    /// units after the conversion factors) and `setpoint` (for the F term).
    pub fn update(&mut self, g: &PidGains, setpoint: f64, error: f64) -> f64 {
        if g.i_zone > 0.0 && error.abs() > g.i_zone {
            self.i_accum = 0.0;
        } else {
            self.i_accum += error;
        }
        let d = self.prev_error.map_or(0.0, |prev| error - prev);
        self.prev_error = Some(error);
        let out = g.p * error + g.i * self.i_accum + g.d * d + g.f * setpoint;
        out.clamp(g.out_min.min(g.out_max), g.out_max.max(g.out_min))
    }
}

/// The shortest signed difference `target − measured` on a wrapped range `[min, max)`.
#[must_use]
pub fn wrapped_error(target: f64, measured: f64, min: f64, max: f64) -> f64 {
    let span = max - min;
    if span <= 0.0 {
        return target - measured;
    }
    let e = (target - measured).rem_euclid(span);
    if e > span / 2.0 { e - span } else { e }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(neo: &mut Neo, seconds: f64, v: Option<f64>, brake: bool) {
        let steps = (seconds / 0.001).round() as usize;
        for _ in 0..steps {
            neo.step(0.001, v, brake);
        }
    }

    #[test]
    fn full_voltage_reaches_the_datasheet_free_speed() {
        let mut neo = Neo::new(NeoParams::STEER);
        run(&mut neo, 1.0, Some(12.0), false);
        assert!(
            (neo.velocity_rpm - 5676.0).abs() < 1.0,
            "{}",
            neo.velocity_rpm
        );
        // Free running draws (nearly) no current in this model.
        assert!(neo.current_a < 1.0);
    }

    #[test]
    fn another_motor_reaches_its_own_free_speed() {
        let mut vortex = Neo::new(NeoParams::DRIVE.with_motor(6784.0, 211.0));
        run(&mut vortex, 3.0, Some(12.0), false);
        assert!(
            (vortex.velocity_rpm - 6784.0).abs() < 1.0,
            "{}",
            vortex.velocity_rpm
        );
    }

    #[test]
    fn first_order_reaches_63_percent_after_one_time_constant() {
        let mut neo = Neo::new(NeoParams::DRIVE);
        run(&mut neo, NeoParams::DRIVE.time_constant_s, Some(6.0), false);
        let frac = neo.velocity_rpm / (5676.0 / 2.0);
        assert!((frac - 0.632).abs() < 0.01, "{frac}");
    }

    #[test]
    fn brake_stops_faster_than_coast() {
        let mut a = Neo::new(NeoParams::DRIVE);
        a.velocity_rpm = 3000.0;
        let mut b = a.clone();
        run(&mut a, 0.5, None, true);
        run(&mut b, 0.5, None, false);
        assert!(a.velocity_rpm < b.velocity_rpm / 2.0);
        assert!(a.velocity_rpm > 0.0);
    }

    #[test]
    fn stall_current_at_full_voltage_from_rest() {
        let mut neo = Neo::new(NeoParams::DRIVE);
        neo.step(1e-6, Some(12.0), false);
        assert!((neo.current_a - 105.0).abs() < 0.1, "{}", neo.current_a);
    }

    /// The model has exactly the kS, kV, kA it reports (SysId's `V = kS·sgn(v) + kV·v + kA·a`,
    /// CHARACTERIZE.md §1.4): steady speed `(V − kS)/kV`, initial acceleration `(V − kS)/kA`.
    #[test]
    fn the_model_has_exactly_its_reported_feedforward() {
        let params = NeoParams::STEER
            .with_inertia(0.004, 12.8)
            .with_friction(0.3);
        let ff = params.feedforward();
        assert!((ff.ks - 0.3).abs() < 1e-12);
        assert!((ff.kv - 12.0 / (5676.0 / 60.0)).abs() < 1e-12);
        let mut neo = Neo::new(params);
        run(&mut neo, 3.0, Some(6.0), false);
        let rps = neo.velocity_rpm / 60.0;
        assert!((rps - (6.0 - 0.3) / ff.kv).abs() < 1e-6, "{rps}");
        // From rest, the first microsecond's acceleration.
        let mut neo = Neo::new(params);
        let dt = 1e-6;
        neo.step(dt, Some(6.0), false);
        let a = neo.velocity_rpm / 60.0 / dt;
        assert!(((a - (6.0 - 0.3) / ff.ka) / a).abs() < 1e-4, "{a}");
        // Backwards, friction the other way.
        let mut neo = Neo::new(params);
        run(&mut neo, 3.0, Some(-4.0), false);
        assert!((neo.velocity_rpm / 60.0 + (4.0 - 0.3) / ff.kv).abs() < 1e-6);
    }

    #[test]
    fn friction_holds_a_rotor_at_rest_below_ks_and_stops_a_turning_one() {
        let params = NeoParams::DRIVE.with_friction(0.5);
        let mut neo = Neo::new(params);
        run(&mut neo, 1.0, Some(0.45), false);
        assert!(neo.velocity_rpm.abs() < 1e-12 && neo.position_rot.abs() < 1e-12);
        run(&mut neo, 2.0, Some(1.0), false);
        assert!(neo.velocity_rpm > 100.0);
        // Neutral, coasting: friction brings it to a stop (without it, it only decays).
        run(&mut neo, 10.0, None, false);
        assert!(neo.velocity_rpm.abs() < 1e-12, "{}", neo.velocity_rpm);
    }

    #[test]
    fn inertia_through_gearing_sets_the_time_constant() {
        let p = NeoParams::STEER;
        let j = p.rotor_inertia_kg_m2();
        // τ = R·Kv²·J: the default time constant is this inertia.
        let back = p.with_inertia(j * 4.0, 2.0);
        assert!((back.time_constant_s - p.time_constant_s).abs() < 1e-12);
        let heavier = p.with_inertia(j * 2.0, 1.0);
        assert!((heavier.time_constant_s - 2.0 * p.time_constant_s).abs() < 1e-12);
        assert!((heavier.feedforward().ka - 2.0 * p.feedforward().ka).abs() < 1e-12);
        assert!(
            p.feedforward().ks == 0.0,
            "no friction unless a scenario sets it"
        );
    }

    #[test]
    fn pid_p_only_clamps_to_output_range() {
        let g = PidGains {
            p: 0.25,
            ..PidGains::default()
        };
        let mut pid = Pid::default();
        assert!((pid.update(&g, 0.0, 2.0) - 0.5).abs() < 1e-12);
        assert!((pid.update(&g, 0.0, 10.0) - 1.0).abs() < 1e-12);
        assert!((pid.update(&g, 0.0, -10.0) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn integral_zone_clears_accumulator() {
        let g = PidGains {
            i: 0.1,
            i_zone: 1.0,
            ..PidGains::default()
        };
        let mut pid = Pid::default();
        pid.update(&g, 0.0, 0.5);
        pid.update(&g, 0.0, 0.5);
        assert!((pid.i_accum - 1.0).abs() < 1e-12);
        pid.update(&g, 0.0, 5.0);
        assert!(pid.i_accum.abs() < 1e-12);
    }

    #[test]
    fn wrapped_error_takes_the_short_way() {
        let tau = std::f64::consts::TAU;
        assert!((wrapped_error(0.1, tau - 0.1, 0.0, tau) - 0.2).abs() < 1e-12);
        assert!((wrapped_error(tau - 0.1, 0.1, 0.0, tau) + 0.2).abs() < 1e-12);
        assert!((wrapped_error(3.0, 1.0, 0.0, 0.0) - 2.0).abs() < 1e-12);
    }
}
