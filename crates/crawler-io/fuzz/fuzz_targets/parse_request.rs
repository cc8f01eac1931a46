//! Arbitrary bytes into both parsers, the line framer and the emulator: nothing may panic, and
//! every line that parses must format back to a line that parses to the same value.
#![no_main]

use crawler_io::framing::{Frame, LineReader};
use crawler_io::{EmulatedRobot, Emulator, Reply, Request};
use libfuzzer_sys::fuzz_target;
use slam_core::{MotionCommand, SonarReading};

struct Still;

impl EmulatedRobot for Still {
    fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool) {
        (cmd, cmd.dx_m > 0.5)
    }
    fn sonars(&mut self) -> Vec<SonarReading> {
        vec![SonarReading::Echo { range_m: 1.0 }, SonarReading::NoEcho]
    }
    fn imu_absolute(&mut self) -> f64 {
        4.0
    }
    fn imu_delta(&mut self) -> f64 {
        -0.1
    }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(req) = Request::parse(data) {
        assert_eq!(Request::parse(req.to_line().as_bytes()).as_ref(), Ok(&req));
    }
    if let Ok(rep) = Reply::parse(data) {
        assert_eq!(Reply::parse(rep.to_line().as_bytes()).as_ref(), Ok(&rep));
    }
    let mut reader = LineReader::default();
    reader.push(data);
    let mut emulator = Emulator::new(Still, "fuzz");
    emulator.handle_line(b"HELLO 1\n");
    while let Some(frame) = reader.next_frame() {
        if let Frame::Line(line) = frame {
            if let Some(reply) = emulator.handle_line(&line) {
                assert!(reply.len() <= crawler_io::protocol::MAX_LINE_BYTES);
                assert!(Reply::parse(reply.as_bytes()).is_ok(), "{reply:?}");
            }
        }
    }
});
