//! The crawler's line protocol (`docs/protocol.md`): typed requests and replies, their wire
//! form, and the integer units on the wire.
//!
//! Both sides use this module: the client formats [`Request`]s and parses [`Reply`]s, the
//! firmware (and [`crate::emulator::Emulator`]) parses requests and formats replies. Formatting
//! never fails for values inside the documented ranges, and [`Request::parse`] /
//! [`Reply::parse`] of a formatted line give the value back (property-tested).

mod parse;
mod units;

pub use parse::{ParseError, escape_bytes};
pub use units::{UnitError, cdeg_to_rad, mm_to_sonar, rad_to_cdeg, round_half_away, sonar_to_mm, wrap_cdeg};

use std::fmt;

/// The protocol version this crate speaks (the highest and the only one so far).
pub const PROTOCOL_VERSION: u16 = 1;
/// Longest line in bytes, **including** its `\n` (and a `\r` before it), in both directions.
pub const MAX_LINE_BYTES: usize = 128;
/// Largest translation per `MOVE`, per axis, in millimetres.
pub const MAX_TRANSLATION_MM: i32 = 1000;
/// Largest rotation per `MOVE` and the IMU's range, in centidegrees (180 degrees).
pub const MAX_ROTATION_CDEG: i32 = 18000;
/// Most sonar ranges in one `OK SONAR` reply.
pub const MAX_SONARS: usize = 8;
/// Longest firmware name in `OK HELLO`, in bytes.
pub const MAX_FIRMWARE_NAME: usize = 32;

/// A motion on the wire: body frame, translate by (`dx_mm`, `dy_mm`) then rotate by `dyaw_cdeg`.
///
/// Ranges: `|dx_mm|, |dy_mm| <= MAX_TRANSLATION_MM`, `|dyaw_cdeg| <= MAX_ROTATION_CDEG`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct WireMotion {
    /// Forward translation in millimetres.
    pub dx_mm: i32,
    /// Leftward translation in millimetres.
    pub dy_mm: i32,
    /// Counter-clockwise rotation in centidegrees (1/100 degree), after the translation.
    pub dyaw_cdeg: i32,
}

/// The `OK STATUS` report of the firmware.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct StatusReport {
    /// Battery voltage in millivolts, `None` (`-`) if the firmware cannot measure it.
    pub battery_mv: Option<u32>,
    /// Seconds since the microcontroller booted (a smaller value than before means a reboot).
    pub uptime_s: u32,
    /// Moves executed since boot (duplicates of a sequence number are not counted).
    pub steps: u32,
    /// The sequence number of the last executed `MOVE`, `None` (`-`) if none since boot.
    pub last_seq: Option<u16>,
}

/// A request line (client -> crawler).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Request {
    /// `HELLO <version>`: the handshake, with the highest version the client speaks.
    Hello {
        /// Highest protocol version the client speaks (0..=999; 0 is never supported).
        version: u16,
    },
    /// `AUTH <token>`: the bridge's optional handshake; never reaches the firmware.
    Auth {
        /// The shared token: printable ASCII, may not be empty.
        token: String,
    },
    /// `MOVE <seq> <dx_mm> <dy_mm> <dyaw_cdeg>`: walk, body frame.
    Move {
        /// Sequence number (0..=65535, wraps); a repeated `seq` is not executed twice.
        seq: u16,
        /// The motion asked for.
        motion: WireMotion,
    },
    /// `SONAR`: read every sonar once.
    Sonar,
    /// `IMU`: absolute yaw.
    Imu,
    /// `IMU DELTA`: change of yaw over the last move.
    ImuDelta,
    /// `STATUS`: battery, uptime, step counter, last sequence number.
    Status,
    /// `PING`: liveness check, `OK PONG`.
    Ping,
}

/// The error codes of `ERR <code> <text>` replies (table in `docs/protocol.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// `busy` (the bridge): another client is connected.
    Busy,
    /// 3 (the bridge): line too long.
    LineTooLong,
    /// 4 (the bridge): bytes outside printable ASCII.
    BadBytes,
    /// 5 (the bridge): no reply from the microcontroller in time.
    Timeout,
    /// 6 (the bridge): `AUTH` missing or wrong.
    Unauthorized,
    /// 7 (the bridge): the serial port failed.
    Serial,
    /// 10: no common protocol version.
    UnsupportedVersion,
    /// 11: unknown command word.
    UnknownCommand,
    /// 12: wrong number of fields or a field that is not a number.
    BadArguments,
    /// 13: a number outside its range.
    OutOfRange,
    /// 14: a command before a successful `HELLO`.
    NoHandshake,
    /// 20: the move was blocked (only in [`Reply::Blocked`]).
    Blocked,
    /// 21: a `MOVE` reused the last sequence number with other values.
    SequenceReused,
    /// 30: a sensor failed (text says which).
    Sensor,
    /// 40: an internal firmware error.
    Internal,
    /// Any other numeric code (0..=999), for forward compatibility.
    Other(u16),
}

impl ErrorCode {
    /// The code from its wire token (`busy` or a number 0..=999), `None` if it is neither.
    pub fn from_wire(token: &str) -> Option<ErrorCode> {
        if token == "busy" {
            return Some(ErrorCode::Busy);
        }
        if token.is_empty() || token.len() > 3 || !token.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let n: u16 = token.parse().ok()?;
        Some(match n {
            3 => ErrorCode::LineTooLong,
            4 => ErrorCode::BadBytes,
            5 => ErrorCode::Timeout,
            6 => ErrorCode::Unauthorized,
            7 => ErrorCode::Serial,
            10 => ErrorCode::UnsupportedVersion,
            11 => ErrorCode::UnknownCommand,
            12 => ErrorCode::BadArguments,
            13 => ErrorCode::OutOfRange,
            14 => ErrorCode::NoHandshake,
            20 => ErrorCode::Blocked,
            21 => ErrorCode::SequenceReused,
            30 => ErrorCode::Sensor,
            40 => ErrorCode::Internal,
            n => ErrorCode::Other(n),
        })
    }

    /// The numeric code, `None` for `busy`.
    pub fn number(self) -> Option<u16> {
        Some(match self {
            ErrorCode::Busy => return None,
            ErrorCode::LineTooLong => 3,
            ErrorCode::BadBytes => 4,
            ErrorCode::Timeout => 5,
            ErrorCode::Unauthorized => 6,
            ErrorCode::Serial => 7,
            ErrorCode::UnsupportedVersion => 10,
            ErrorCode::UnknownCommand => 11,
            ErrorCode::BadArguments => 12,
            ErrorCode::OutOfRange => 13,
            ErrorCode::NoHandshake => 14,
            ErrorCode::Blocked => 20,
            ErrorCode::SequenceReused => 21,
            ErrorCode::Sensor => 30,
            ErrorCode::Internal => 40,
            ErrorCode::Other(n) => n,
        })
    }

    /// True for the codes the bridge itself produces (`busy`, 3..=7).
    pub fn is_bridge(self) -> bool {
        matches!(self.number(), None | Some(3..=7))
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.number() {
            None => f.write_str("busy"),
            Some(n) => write!(f, "{n}"),
        }
    }
}

/// A reply line (crawler -> client).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Reply {
    /// `OK HELLO <version> crawler <firmware>`: the version both speak and the firmware's name.
    Hello {
        /// The highest common protocol version.
        version: u16,
        /// Firmware name: 1..=32 printable bytes, no space.
        firmware: String,
    },
    /// `OK auth` (the bridge): the token was accepted.
    Auth,
    /// `OK PONG`.
    Pong,
    /// `OK MOVE <seq> <dx_mm> <dy_mm> <dyaw_cdeg>`: the move ran; the motion it executed.
    Moved {
        /// The request's sequence number.
        seq: u16,
        /// What the legs executed (the firmware's own estimate, or the request echoed).
        executed: WireMotion,
    },
    /// `ERR 20 blocked <seq> <dx_mm> <dy_mm> <dyaw_cdeg>`: the move stopped early at an obstacle,
    /// after executing the motion given.
    Blocked {
        /// The request's sequence number.
        seq: u16,
        /// What was executed before the move stopped.
        executed: WireMotion,
    },
    /// `OK SONAR <r0> ... <rN-1>`: ranges in millimetres in mount order, `None` (`-`) for no echo.
    Sonar {
        /// 1..=8 ranges (the ISAS crawler sends 4: front, left, back, right).
        ranges_mm: Vec<Option<u16>>,
    },
    /// `OK IMU <yaw_cdeg>`: absolute yaw in centidegrees, -18000..=18000 (sent as -18000..17999).
    Imu {
        /// Absolute yaw in the IMU's frame, centidegrees, counter-clockwise positive.
        yaw_cdeg: i32,
    },
    /// `OK IMU DELTA <dyaw_cdeg>`: the yaw change over the last move, centidegrees.
    ImuDelta {
        /// Change of yaw over the last `MOVE`, centidegrees, -18000..=18000.
        dyaw_cdeg: i32,
    },
    /// `OK STATUS <battery_mv|-> <uptime_s> <steps> <last_seq|->`.
    Status(StatusReport),
    /// `ERR <code> <text>` (code never 20: that is [`Reply::Blocked`]).
    Error {
        /// The code.
        code: ErrorCode,
        /// Free printable text, possibly empty.
        text: String,
    },
}

fn opt<T: fmt::Display>(v: &Option<T>) -> String {
    match v {
        Some(v) => v.to_string(),
        None => "-".to_string(),
    }
}

impl fmt::Display for WireMotion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {}", self.dx_mm, self.dy_mm, self.dyaw_cdeg)
    }
}

impl fmt::Display for Request {
    /// The request line without its `\n`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Request::Hello { version } => write!(f, "HELLO {version}"),
            Request::Auth { token } => write!(f, "AUTH {token}"),
            Request::Move { seq, motion } => write!(f, "MOVE {seq} {motion}"),
            Request::Sonar => f.write_str("SONAR"),
            Request::Imu => f.write_str("IMU"),
            Request::ImuDelta => f.write_str("IMU DELTA"),
            Request::Status => f.write_str("STATUS"),
            Request::Ping => f.write_str("PING"),
        }
    }
}

impl fmt::Display for Reply {
    /// The reply line without its `\n`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reply::Hello { version, firmware } => write!(f, "OK HELLO {version} crawler {firmware}"),
            Reply::Auth => f.write_str("OK auth"),
            Reply::Pong => f.write_str("OK PONG"),
            Reply::Moved { seq, executed } => write!(f, "OK MOVE {seq} {executed}"),
            Reply::Blocked { seq, executed } => write!(f, "ERR 20 blocked {seq} {executed}"),
            Reply::Sonar { ranges_mm } => {
                f.write_str("OK SONAR")?;
                for r in ranges_mm {
                    write!(f, " {}", opt(r))?;
                }
                Ok(())
            }
            Reply::Imu { yaw_cdeg } => write!(f, "OK IMU {yaw_cdeg}"),
            Reply::ImuDelta { dyaw_cdeg } => write!(f, "OK IMU DELTA {dyaw_cdeg}"),
            Reply::Status(s) => {
                write!(f, "OK STATUS {} {} {} {}", opt(&s.battery_mv), s.uptime_s, s.steps, opt(&s.last_seq))
            }
            Reply::Error { code, text } if text.is_empty() => write!(f, "ERR {code}"),
            Reply::Error { code, text } => write!(f, "ERR {code} {text}"),
        }
    }
}

impl Request {
    /// The request line with its terminating `\n`.
    pub fn to_line(&self) -> String {
        format!("{self}\n")
    }

    /// Parses one request line (with or without its `\n` / `\r\n`); see [`ParseError`].
    pub fn parse(line: &[u8]) -> Result<Request, ParseError> {
        parse::parse_request(line)
    }

    /// True for requests that may be repeated without effect on the robot (everything but a
    /// `MOVE`; a `MOVE` is safe to repeat only with the same sequence number).
    pub fn is_idempotent(&self) -> bool {
        !matches!(self, Request::Move { .. })
    }
}

impl Reply {
    /// The reply line with its terminating `\n`.
    pub fn to_line(&self) -> String {
        format!("{self}\n")
    }

    /// Parses one reply line (with or without its `\n` / `\r\n`); see [`ParseError`].
    pub fn parse(line: &[u8]) -> Result<Reply, ParseError> {
        parse::parse_reply(line)
    }

    /// An `ERR` reply whose text is cut so that the whole line (with `\n`) fits
    /// [`MAX_LINE_BYTES`], and whose bytes outside printable ASCII are replaced by `?`.
    pub fn error(code: ErrorCode, text: &str) -> Reply {
        let room = MAX_LINE_BYTES - 1 - format!("ERR {code} ").len();
        let text: String = text.chars().map(|c| if (' '..='~').contains(&c) { c } else { '?' }).take(room).collect();
        Reply::Error { code, text }
    }

    /// True if this reply can be the answer to `request`: the same kind (and for a `MOVE` the
    /// same sequence number), or any `ERR`. A client skips replies that cannot: they are late
    /// answers to an earlier request.
    pub fn answers(&self, request: &Request) -> bool {
        match (request, self) {
            (_, Reply::Error { .. }) => true,
            (Request::Hello { .. }, Reply::Hello { .. }) => true,
            (Request::Auth { .. }, Reply::Auth) => true,
            (Request::Ping, Reply::Pong) => true,
            (Request::Move { seq, .. }, Reply::Moved { seq: s, .. }) => seq == s,
            (Request::Move { seq, .. }, Reply::Blocked { seq: s, .. }) => seq == s,
            (Request::Sonar, Reply::Sonar { .. }) => true,
            (Request::Imu, Reply::Imu { .. }) => true,
            (Request::ImuDelta, Reply::ImuDelta { .. }) => true,
            (Request::Status, Reply::Status(_)) => true,
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests;
