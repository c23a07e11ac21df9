//! The simulated navX in real time, as `swerve sim --navx-pty` plays it: the robot stepping on a
//! monotonic clock, the navX served on a pty by [`serve_pty`], and the tool's own heading
//! source reading the slave as it reads `/dev/ttyACM0`. Waits are on observable conditions
//! (samples counted, the port gone), bounded.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use swerve_bringup::bringup::heading::{GyroState, HeadingSource, NavxHeading};
use swerve_bringup::can::{Bus, Clock, MemHub};
use swerve_bringup::devices::navx::driver::{NavxConfig, Opener};
use swerve_bringup::serial::pty::PtyPair;
use swerve_bringup::serial::{Link, Port};
use swerve_bringup::sim::navx::serve_pty;
use swerve_bringup::sim::{Scenario, SimHandle, SimRobot, SimSpec, run_realtime};

struct Running {
    sim: SimHandle,
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    path: std::path::PathBuf,
    _hub: MemHub,
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn start(scenario: &str) -> Running {
    let hub = MemHub::new(Clock::monotonic());
    let mut robot_bus = hub.endpoint("robot");
    let sc = Scenario::parse("s.toml", scenario).unwrap();
    let sim = SimHandle::new(SimRobot::new(SimSpec::seed_robot(), &sc, robot_bus.now()).unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let pair = PtyPair::open().unwrap();
    let path = pair.slave_path().to_path_buf();
    let mut threads = Vec::new();
    {
        let (sim, stop) = (sim.clone(), Arc::clone(&stop));
        threads.push(std::thread::spawn(move || {
            run_realtime(&sim, &mut robot_bus, &stop, None, |_, _| {}).unwrap();
        }));
    }
    {
        let (sim, stop) = (sim.clone(), Arc::clone(&stop));
        let waker = sim.navx_waker().unwrap();
        threads.push(std::thread::spawn(move || {
            serve_pty(pair, &stop, &waker, |f| {
                sim.lock().with_navx(|d, now, heading| f(d, now, heading));
            })
            .unwrap();
        }));
    }
    Running {
        sim,
        stop,
        threads,
        path,
        _hub: hub,
    }
}

fn heading_source(path: &std::path::Path, t0: Instant) -> (NavxHeading, impl Fn() -> Duration) {
    let p = path.to_path_buf();
    let make = move || -> Opener {
        let p = p.clone();
        Box::new(move || Ok(Box::new(Port::open(&p)?) as Box<dyn Link>))
    };
    let now = move || t0.elapsed();
    (
        NavxHeading::new(NavxConfig::default(), Box::new(make), "pty", now()),
        now,
    )
}

/// Reads until `done` holds (or 10 s), every 10 ms.
fn read_until(
    h: &mut NavxHeading,
    now: &dyn Fn() -> Duration,
    done: impl Fn(&swerve_bringup::bringup::heading::GyroReading) -> bool,
) -> swerve_bringup::bringup::heading::GyroReading {
    let limit = now() + Duration::from_secs(10);
    loop {
        let r = h.read(now());
        if done(&r) || now() > limit {
            return r;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_real_time_navx_streams_the_robots_heading_at_the_asked_rate() {
    let run = start("");
    let t0 = Instant::now();
    let (mut h, now) = heading_source(&run.path, t0);
    let r = read_until(&mut h, &now, |r| r.samples >= 150);
    assert_eq!(r.state, GyroState::Ok, "{r:?}");
    assert_eq!(r.bad_packets, 0);
    assert!(r.heading_rad.unwrap().abs() < 1e-9, "{r:?}");
    // A person turns the robot 45° counter-clockwise by hand.
    run.sim.lock().turn_robot_by_hand(45f64.to_radians());
    let r = read_until(&mut h, &now, |r| {
        r.heading_rad
            .is_some_and(|x| (x.to_degrees() - 45.0).abs() < 0.02)
    });
    assert!(
        (r.heading_rad.unwrap().to_degrees() - 45.0).abs() < 0.02,
        "{r:?}"
    );
    // Real time: about 100 updates a second (the rate asked for). Generous bounds: this
    // checks the rate was taken up, not the machine's timing.
    let hz = r.update_hz.unwrap();
    assert!((60.0..=140.0).contains(&hz), "{hz}");
}

#[test]
fn unplugged_the_real_time_navx_port_goes_away() {
    let run = start("[[fault]]\nkind = \"navx_unplugged\"\nafter_ms = 600\n");
    let t0 = Instant::now();
    let (mut h, now) = heading_source(&run.path, t0);
    let r = read_until(&mut h, &now, |r| r.samples > 0);
    assert_eq!(r.state, GyroState::Ok, "{r:?}");
    let r = read_until(&mut h, &now, |r| r.state == GyroState::Disconnected);
    assert_eq!(r.state, GyroState::Disconnected, "{r:?}");
    assert!(!run.path.exists(), "the pty is gone with the device");
}
