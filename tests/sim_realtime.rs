//! The real-time runner (what `swerve sim -i IFACE` uses) on an in-memory hub with a monotonic
//! clock, in a thread, talking to a tool endpoint: the same loop as on vcan0, without a kernel
//! CAN interface. Asserts behaviour only, never timing.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use swerve_bringup::can::clock::Clock;
use swerve_bringup::can::mem::MemHub;
use swerve_bringup::can::{Bus, Frame};
use swerve_bringup::sim::spark::{api, arb_id};
use swerve_bringup::sim::{Scenario, SimEvent, SimHandle, SimRobot, SimSpec, run_realtime};

#[test]
fn realtime_runner_plays_the_robot_until_stopped() {
    let hub = MemHub::new(Clock::monotonic());
    let mut tool = hub.endpoint("tool");
    let mut sim_bus = hub.endpoint("sim");
    let robot = SimRobot::new(SimSpec::seed_robot(), &Scenario::default(), sim_bus.now()).unwrap();
    let handle = SimHandle::new(robot);
    let stop = Arc::new(AtomicBool::new(false));
    let thread = {
        let handle = handle.clone();
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            let mut events = Vec::new();
            let r = run_realtime(&handle, &mut sim_bus, &stop, None, |_, e| {
                events.push(e.clone());
            });
            (r, events)
        })
    };
    // Wait (bounded) for a STATUS_0 from every SPARK, then ask SPARK 3 its firmware version.
    let mut seen = std::collections::BTreeSet::new();
    let give_up = tool.now() + Duration::from_secs(20);
    while seen.len() < 8 && tool.now() < give_up {
        if let Some(f) = tool.recv(Duration::from_millis(100)).unwrap()
            && f.id() & !0x3F == arb_id(api::STATUS_0, 0)
        {
            seen.insert(f.id() & 0x3F);
        }
    }
    assert_eq!(seen.len(), 8, "STATUS_0 from {seen:?}");
    tool.send(&Frame::remote(arb_id(api::GET_FIRMWARE_VERSION, 3), 8).unwrap())
        .unwrap();
    let mut answered = false;
    while !answered && tool.now() < give_up {
        if let Some(f) = tool.recv(Duration::from_millis(100)).unwrap() {
            answered = f.id() == arb_id(api::GET_FIRMWARE_VERSION, 3) && f.data()[0] == 26;
        }
    }
    assert!(answered, "firmware version answered");
    stop.store(true, Ordering::SeqCst);
    let (result, events) = thread.join().unwrap();
    result.unwrap();
    let ups = events
        .iter()
        .filter(|e| matches!(e, SimEvent::DeviceUp(_)))
        .count();
    assert_eq!(
        ups,
        8 + 4 + 1,
        "8 SPARKs, 4 CANcoders, the NavX: {events:?}"
    );
}

#[test]
fn realtime_runner_stops_at_its_deadline() {
    let hub = MemHub::new(Clock::monotonic());
    let _tool = hub.endpoint("tool");
    let mut sim_bus = hub.endpoint("sim");
    let robot = SimRobot::new(SimSpec::seed_robot(), &Scenario::default(), sim_bus.now()).unwrap();
    let handle = SimHandle::new(robot);
    let stop = AtomicBool::new(false);
    let until = sim_bus.now() + Duration::from_millis(50);
    run_realtime(&handle, &mut sim_bus, &stop, Some(until), |_, _| {}).unwrap();
    assert!(sim_bus.now() >= until);
    assert!(handle.lock().now() + Duration::from_millis(2) >= Duration::from_millis(50));
}

#[test]
fn realtime_sim_in_a_thread_serves_the_tool_and_stops_cleanly() {
    use swerve_bringup::sim::RealtimeSim;
    let mut rt = RealtimeSim::start(SimSpec::seed_robot(), &Scenario::default()).unwrap();
    let give_up = rt.bus.now() + Duration::from_secs(20);
    let mut got = None;
    while got.is_none() && rt.bus.now() < give_up {
        got = rt
            .bus
            .recv(Duration::from_millis(100))
            .unwrap()
            .filter(|f| f.id() & !0x3F == arb_id(api::STATUS_0, 0));
    }
    assert!(got.is_some(), "a STATUS_0 arrived");
    assert!(rt.sim.navx().unwrap().connected);
    assert!(
        rt.sim.lock().now() > Duration::ZERO,
        "the robot's time moves on its own"
    );
    rt.stop().unwrap();
    // Dropping without stop() also ends the thread (nothing to assert but that it returns).
    drop(RealtimeSim::start(SimSpec::seed_robot(), &Scenario::default()).unwrap());
}

#[test]
fn a_stalled_runner_says_so() {
    // Hold the robot's lock (as a slow machine would starve the runner) and check the runner
    // reports how far it fell behind instead of silently timing out every heartbeat.
    use std::sync::Mutex;
    let hub = MemHub::new(Clock::monotonic());
    let _tool = hub.endpoint("tool");
    let mut sim_bus = hub.endpoint("sim");
    let robot = SimRobot::new(SimSpec::seed_robot(), &Scenario::default(), sim_bus.now()).unwrap();
    let handle = SimHandle::new(robot);
    let stop = Arc::new(AtomicBool::new(false));
    let stalls = Arc::new(Mutex::new(Vec::new()));
    let thread = {
        let (handle, stop, stalls) = (handle.clone(), Arc::clone(&stop), Arc::clone(&stalls));
        std::thread::spawn(move || {
            run_realtime(&handle, &mut sim_bus, &stop, None, |_, e| {
                if let SimEvent::Stalled(d) = e {
                    stalls.lock().unwrap().push(*d);
                }
            })
            .unwrap();
        })
    };
    while handle.lock().now() < Duration::from_millis(20) {
        std::thread::yield_now();
    }
    {
        let _guard = handle.lock();
        std::thread::sleep(Duration::from_millis(300));
    }
    // Warnings are rate-limited to one a second, so wait (bounded) for the one about this stall.
    let give_up = std::time::Instant::now() + Duration::from_secs(10);
    while !stalls
        .lock()
        .unwrap()
        .iter()
        .any(|d| *d >= Duration::from_millis(250))
        && std::time::Instant::now() < give_up
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    stop.store(true, Ordering::SeqCst);
    thread.join().unwrap();
    let stalls = stalls.lock().unwrap();
    assert!(
        stalls.iter().any(|d| *d >= Duration::from_millis(250)),
        "{stalls:?}"
    );
}

/// What lets the real-time runner sleep between frames (issue 15): no tick before the robot's
/// `next_wake` sends anything, so sleeping until then and catching up in the same 1 ms ticks
/// loses nothing and changes nothing. Checked tick by tick over 3 s of the seed robot and of the
/// `MAXSwerve` profile's robot (navX, duty-cycle encoders on the SPARKs), with a SPARK enabled by a
/// heartbeat halfway, against a twin that is stepped every tick and must end bit-identical.
#[test]
fn no_tick_before_next_wake_sends_anything_and_sleeping_changes_nothing() {
    use swerve_bringup::devices::rev::{SetpointKind, SparkMessage};
    let maxswerve = swerve_bringup::profile::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/profiles/rev-maxswerve-example.toml"
    )))
    .unwrap();
    let specs = [
        SimSpec::seed_robot(),
        SimSpec::from_profile(&maxswerve.profile).unwrap().0,
    ];
    for spec in specs {
        let tick = Duration::from_millis(1);
        let drive = spec.modules[0].drive_id;
        let mut ticked = SimRobot::new(spec.clone(), &Scenario::default(), Duration::ZERO).unwrap();
        let mut slept = SimRobot::new(spec, &Scenario::default(), Duration::ZERO).unwrap();
        let start = slept.truth();
        // The first module's drive SPARK, enabled by heartbeat and given 20 % duty.
        let heartbeat = SparkMessage::secondary_heartbeat_for(&[drive])
            .encode(0)
            .unwrap();
        let duty = SparkMessage::setpoint(SetpointKind::DutyCycle, 0.2)
            .encode(drive)
            .unwrap();
        let (mut wakes, mut ticks) = (0u32, 0u32);
        let mut wake = slept.next_wake();
        let end = Duration::from_secs(3);
        let mut t = Duration::ZERO;
        while t < end {
            t += tick;
            ticks += 1;
            ticked.advance_to(t);
            let due = ticked.has_outgoing() || ticked.navx_pending().0;
            assert!(
                !due || t >= wake,
                "a frame at {t:?} before the wake-up at {wake:?}"
            );
            let ours = (
                ticked.take_outgoing(),
                ticked.with_navx(|d, _, _| d.take_out()),
            );
            // Every 20 ms from 1.5 s: a heartbeat and a setpoint arrive (both robots get them
            // at the same time, so the sleeper wakes for them as the runner does for a frame).
            let frame_now = t >= end / 2 && t.as_millis().is_multiple_of(20);
            if t >= wake || frame_now {
                wakes += 1;
                slept.advance_to(t);
                let theirs = (
                    slept.take_outgoing(),
                    slept.with_navx(|d, _, _| d.take_out()),
                );
                assert_eq!(theirs, ours, "at {t:?}");
                wake = slept.next_wake();
            }
            if frame_now {
                for f in [&heartbeat, &duty] {
                    ticked.receive(f);
                    slept.receive(f);
                }
                wake = wake.min(slept.next_wake());
            }
        }
        slept.advance_to(end);
        assert_eq!(slept.truth(), ticked.truth());
        assert_ne!(
            slept.truth().modules,
            start.modules,
            "the duty-cycle setpoint moved a module"
        );
        assert!(wakes < ticks, "{wakes} wake-ups for {ticks} ticks");
    }
}
