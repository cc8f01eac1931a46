//! A firmware emulator: the crawler's side of the protocol over any [`EmulatedRobot`].
//!
//! [`Emulator::handle_line`] turns one request line into the reply line a conforming firmware
//! sends: the handshake, sequence numbers (a repeated `MOVE` is answered from memory, not run
//! again), and `ERR` replies for malformed lines. [`crate::serve`] puts it on TCP or a pty.

use crate::protocol::{
    ErrorCode, MAX_FIRMWARE_NAME, MAX_SONARS, PROTOCOL_VERSION, Reply, Request, StatusReport, WireMotion, rad_to_cdeg,
    sonar_to_mm,
};
use slam_core::{MotionCommand, SonarReading};
use std::time::Instant;

/// The robot behind an [`Emulator`] (the app implements it for the simulator).
pub trait EmulatedRobot {
    /// Executes a body-frame command; returns what was executed and whether the move was
    /// stopped by an obstacle.
    fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool);
    /// Reads every sonar once, in mount order.
    fn sonars(&mut self) -> Vec<SonarReading>;
    /// The IMU's absolute yaw in radians (any value; wrapped to -180..180 degrees on the wire).
    fn imu_absolute(&mut self) -> f64;
    /// The IMU's change of yaw over the last move, in radians.
    fn imu_delta(&mut self) -> f64;
    /// Battery voltage in millivolts, if known (default: unknown).
    fn battery_mv(&mut self) -> Option<u32> {
        None
    }
}

/// The firmware's protocol state machine over a robot.
#[derive(Debug)]
pub struct Emulator<R> {
    robot: R,
    firmware: String,
    handshaken: bool,
    last_move: Option<(u16, WireMotion, Reply)>,
    steps: u32,
    booted: Instant,
}

impl<R: EmulatedRobot> Emulator<R> {
    /// An emulator named `firmware` (reported in `OK HELLO`; spaces and bytes outside
    /// printable ASCII become `_`, cut at 32 bytes, `emulator` if empty).
    pub fn new(robot: R, firmware: &str) -> Self {
        let mut name: String =
            firmware.chars().map(|c| if ('!'..='~').contains(&c) { c } else { '_' }).take(MAX_FIRMWARE_NAME).collect();
        if name.is_empty() {
            name = "emulator".into();
        }
        Self { robot, firmware: name, handshaken: false, last_move: None, steps: 0, booted: Instant::now() }
    }

    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The robot, mutably.
    pub fn robot_mut(&mut self) -> &mut R {
        &mut self.robot
    }

    /// Gives the robot back.
    pub fn into_robot(self) -> R {
        self.robot
    }

    /// Moves executed so far (duplicates not counted).
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Forgets the handshake and the last move, as a power cycle would.
    pub fn reset(&mut self) {
        self.handshaken = false;
        self.last_move = None;
        self.steps = 0;
        self.booted = Instant::now();
    }

    /// The reply line (with its `\n`) to one request line (with or without its terminator);
    /// `None` for a blank line, which gets no reply.
    pub fn handle_line(&mut self, line: &[u8]) -> Option<String> {
        let body = line.strip_suffix(b"\n").unwrap_or(line);
        let body = body.strip_suffix(b"\r").unwrap_or(body);
        if body.is_empty() {
            return None;
        }
        let reply = match Request::parse(line) {
            Ok(req) => self.handle_request(&req),
            Err(e) => Reply::error(e.error_code(), &e.to_string()),
        };
        Some(reply.to_line())
    }

    /// The reply to a parsed request.
    pub fn handle_request(&mut self, req: &Request) -> Reply {
        match req {
            Request::Hello { version } => {
                // Versions 1..=PROTOCOL_VERSION are spoken; answer the highest common one.
                if *version < 1 {
                    return Reply::error(ErrorCode::UnsupportedVersion, "unsupported version");
                }
                self.handshaken = true;
                Reply::Hello { version: (*version).min(PROTOCOL_VERSION), firmware: self.firmware.clone() }
            }
            Request::Ping => Reply::Pong,
            Request::Auth { .. } => Reply::error(
                ErrorCode::UnknownCommand,
                "unknown command AUTH (the bridge handles AUTH, the firmware does not)",
            ),
            _ if !self.handshaken => Reply::error(ErrorCode::NoHandshake, "no handshake: send HELLO 1 first"),
            Request::Move { seq, motion } => self.handle_move(*seq, *motion),
            Request::Sonar => {
                let mut ranges_mm: Vec<Option<u16>> = self.robot.sonars().iter().map(sonar_to_mm).collect();
                if ranges_mm.is_empty() {
                    return Reply::error(ErrorCode::Sensor, "sensor failure: no sonar");
                }
                ranges_mm.truncate(MAX_SONARS);
                Reply::Sonar { ranges_mm }
            }
            Request::Imu => Reply::Imu { yaw_cdeg: rad_to_cdeg(self.robot.imu_absolute()) },
            Request::ImuDelta => Reply::ImuDelta { dyaw_cdeg: rad_to_cdeg(self.robot.imu_delta()) },
            Request::Status => Reply::Status(StatusReport {
                battery_mv: self.robot.battery_mv(),
                uptime_s: self.booted.elapsed().as_secs().min(u64::from(u32::MAX)) as u32,
                steps: self.steps,
                last_seq: self.last_move.as_ref().map(|m| m.0),
            }),
        }
    }

    fn handle_move(&mut self, seq: u16, motion: WireMotion) -> Reply {
        if let Some((last, last_motion, reply)) = &self.last_move
            && *last == seq
        {
            return if *last_motion == motion {
                reply.clone() // a retry: answer from memory, do not walk again
            } else {
                Reply::error(
                    ErrorCode::SequenceReused,
                    &format!("sequence {seq} reused with another move (last was {last_motion})"),
                )
            };
        }
        let (executed, collided) = self.robot.execute(motion.to_command());
        let executed = WireMotion::from_command_clamped(&executed);
        self.steps = self.steps.wrapping_add(1);
        let reply = if collided { Reply::Blocked { seq, executed } } else { Reply::Moved { seq, executed } };
        self.last_move = Some((seq, motion, reply.clone()));
        reply
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot in free space whose walls stop any forward step longer than 0.1 m.
    #[derive(Default)]
    struct Toy {
        yaw: f64,
        last_dyaw: f64,
        moves: usize,
    }

    impl EmulatedRobot for Toy {
        fn execute(&mut self, cmd: MotionCommand) -> (MotionCommand, bool) {
            self.moves += 1;
            self.yaw += cmd.dyaw_rad;
            self.last_dyaw = cmd.dyaw_rad;
            if cmd.dx_m > 0.1 { (MotionCommand::new(0.1, cmd.dy_m, 0.0), true) } else { (cmd, false) }
        }
        fn sonars(&mut self) -> Vec<SonarReading> {
            vec![
                SonarReading::Echo { range_m: 0.5 },
                SonarReading::NoEcho,
                SonarReading::Echo { range_m: 2.25 },
                SonarReading::Echo { range_m: 0.0304 },
            ]
        }
        fn imu_absolute(&mut self) -> f64 {
            self.yaw
        }
        fn imu_delta(&mut self) -> f64 {
            self.last_dyaw
        }
    }

    fn reply(e: &mut Emulator<Toy>, line: &str) -> String {
        e.handle_line(line.as_bytes()).unwrap()
    }

    #[test]
    fn a_session() {
        let mut e = Emulator::new(Toy::default(), "toy fw");
        assert_eq!(reply(&mut e, "SONAR\n"), "ERR 14 no handshake: send HELLO 1 first\n");
        assert_eq!(reply(&mut e, "PING\n"), "OK PONG\n");
        assert_eq!(reply(&mut e, "HELLO 3\r\n"), "OK HELLO 1 crawler toy_fw\n");
        assert_eq!(e.handle_line(b"\r\n"), None);
        assert_eq!(reply(&mut e, "SONAR\n"), "OK SONAR 500 - 2250 30\n");
        assert_eq!(reply(&mut e, "STATUS\n"), "OK STATUS - 0 0 -\n");
        assert_eq!(reply(&mut e, "MOVE 5 50 0 9000\n"), "OK MOVE 5 50 0 9000\n");
        assert_eq!(reply(&mut e, "IMU\n"), "OK IMU 9000\n");
        assert_eq!(reply(&mut e, "IMU DELTA\n"), "OK IMU DELTA 9000\n");
        // A retried MOVE with the same sequence number is answered from memory.
        assert_eq!(reply(&mut e, "MOVE 5 50 0 9000\n"), "OK MOVE 5 50 0 9000\n");
        assert_eq!(e.robot().moves, 1);
        assert!(reply(&mut e, "MOVE 5 10 0 0\n").starts_with("ERR 21 "));
        assert_eq!(reply(&mut e, "MOVE 6 300 0 9000\n"), "ERR 20 blocked 6 100 0 0\n");
        assert_eq!(reply(&mut e, "IMU\n"), "OK IMU -18000\n");
        assert_eq!(reply(&mut e, "STATUS\n"), "OK STATUS - 0 2 6\n");
        assert_eq!(e.steps(), 2);
    }

    #[test]
    fn malformed_lines_get_errors() {
        let mut e = Emulator::new(Toy::default(), "toy");
        reply(&mut e, "HELLO 1\n");
        let r = reply(&mut e, "MOVE 1 2 3\n");
        assert!(r.starts_with("ERR 12 "), "{r}");
        assert!(reply(&mut e, "MOVE 1 2000 0 0\n").starts_with("ERR 13 "));
        assert!(reply(&mut e, "FLY\n").starts_with("ERR 11 "));
        assert!(reply(&mut e, "SO\x01NAR\n").starts_with("ERR 4 "));
        assert!(reply(&mut e, &format!("{}\n", "X".repeat(200))).starts_with("ERR 3 "));
        assert_eq!(reply(&mut e, "HELLO 0\n"), "ERR 10 unsupported version\n");
        for line in ["MOVE 1 2 3\n", "FLY\n", "SO\x01NAR\n"] {
            assert!(reply(&mut e, line).len() <= crate::protocol::MAX_LINE_BYTES);
        }
        assert!(reply(&mut e, "AUTH x\n").starts_with("ERR 11 "));
    }
}
