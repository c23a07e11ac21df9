//! Faults of the link between the tool and an in-process simulated robot (a scenario's
//! `adapter_unplugged` and `laptop_freeze`): they happen at the tool's end of the bus, so they
//! wrap the tool's endpoint instead of changing the robot.
//!
//! * `adapter_unplugged`: from `after_ms` on, every send and receive fails with `ENODEV`
//!   ([`BusError::Gone`]), as a USB-CAN adapter pulled out of the laptop does.
//! * `laptop_freeze`: at `after_ms` the tool stops running for `ms` (a laptop that swaps, a
//!   process stopped in a debugger): the bus clock jumps by `ms` inside the tool's next bus
//!   call, while the robot runs on — the way a real bus's clock keeps going while a process is
//!   not scheduled.

use std::time::Duration;

use crate::can::fault::{Failure, FaultBus, Faults};
use crate::can::{Bus, BusError, Frame, ManualClock, MemBus};

use super::scenario::{FaultKind, Scenario};

/// The tool's end of an in-process simulated bus with the scenario's link faults applied (the
/// bus itself when there are none). `clock` is the simulation's clock.
#[must_use]
pub fn tool_bus(bus: MemBus, clock: &ManualClock, scenario: &Scenario) -> Box<dyn Bus> {
    let mut out: Box<dyn Bus> = Box::new(bus);
    for f in &scenario.faults {
        out = match f.kind {
            FaultKind::AdapterUnplugged { after_ms } => Box::new(FaultBus::new(
                out,
                Faults::seeded(scenario.seed)
                    .fail_after(Duration::from_millis(after_ms), Failure::Gone),
            )),
            FaultKind::LaptopFreeze { after_ms, ms } => Box::new(Freeze {
                inner: out,
                clock: clock.clone(),
                at: Duration::from_millis(after_ms),
                length: Duration::from_millis(ms),
                done: false,
            }),
            _ => out,
        };
    }
    out
}

/// A bus whose user stops running once for `length`, at `at` on the bus clock.
struct Freeze {
    inner: Box<dyn Bus>,
    clock: ManualClock,
    at: Duration,
    length: Duration,
    done: bool,
}

impl Freeze {
    fn maybe_freeze(&mut self) {
        if !self.done && self.inner.now() >= self.at {
            self.done = true;
            self.clock.advance(self.length);
        }
    }
}

impl Bus for Freeze {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.maybe_freeze();
        self.inner.send(frame)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        self.maybe_freeze();
        self.inner.recv(timeout)
    }

    fn now(&self) -> Duration {
        self.inner.now()
    }

    fn name(&self) -> &str {
        self.inner.name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{SimSpec, in_process};

    fn scenario(text: &str) -> Scenario {
        Scenario::parse("t.toml", text).unwrap()
    }

    #[test]
    fn an_unplugged_adapter_fails_every_call_from_its_time_on() {
        let sc = scenario("[[fault]]\nkind = \"adapter_unplugged\"\nafter_ms = 100\n");
        let s = in_process(SimSpec::seed_robot(), &sc).unwrap();
        let mut bus = tool_bus(s.bus, &s.clock, &sc);
        assert!(bus.recv(Duration::from_millis(50)).unwrap().is_some());
        let err = loop {
            match bus.recv(Duration::from_millis(5)) {
                Ok(_) => assert!(bus.now() < Duration::from_millis(105), "still working"),
                Err(e) => break e,
            }
        };
        assert!(matches!(err, BusError::Gone { .. }), "{err}");
        assert!(
            bus.now() >= Duration::from_millis(100),
            "not before its time"
        );
        let f = Frame::extended(0x0205_0081, &[0; 8]).unwrap();
        assert!(matches!(bus.send(&f), Err(BusError::Gone { .. })));
    }

    #[test]
    fn a_freeze_jumps_the_clock_once() {
        let sc = scenario("[[fault]]\nkind = \"laptop_freeze\"\nafter_ms = 30\nms = 200\n");
        let s = in_process(SimSpec::seed_robot(), &sc).unwrap();
        let mut bus = tool_bus(s.bus, &s.clock, &sc);
        let mut last = bus.now();
        let mut jumps = Vec::new();
        while bus.now() < Duration::from_millis(400) {
            let _ = bus.recv(Duration::from_millis(5)).unwrap();
            let now = bus.now();
            if now.saturating_sub(last) >= Duration::from_millis(200) {
                jumps.push(last);
            }
            last = now;
        }
        assert_eq!(jumps.len(), 1, "{jumps:?}");
        assert!(jumps[0] >= Duration::from_millis(30) && jumps[0] < Duration::from_millis(36));
    }

    #[test]
    fn without_link_faults_the_bus_is_untouched() {
        let sc = scenario("seed = 3\n");
        let s = in_process(SimSpec::seed_robot(), &sc).unwrap();
        let bus = tool_bus(s.bus, &s.clock, &sc);
        assert_eq!(bus.name(), "sim");
    }
}
