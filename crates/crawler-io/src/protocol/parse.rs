//! Parsing request and reply lines. Strict: ASCII words separated by exactly one space,
//! upper-case command words, decimal integers; never panics (fuzzed).

use super::{
    ErrorCode, MAX_FIRMWARE_NAME, MAX_LINE_BYTES, MAX_ROTATION_CDEG, MAX_SONARS, MAX_TRANSLATION_MM, Reply, Request,
    StatusReport, WireMotion,
};

/// How much of an offending line an error message shows, in input bytes.
const SHOWN_BYTES: usize = 96;

/// A line that is not a valid request or reply. Every variant names the offending bytes
/// (escaped, quoted, cut after 96 bytes) and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// Longer than [`MAX_LINE_BYTES`] including the newline.
    #[error("line of {len} bytes (with its newline) is longer than the limit of {max}: {line}")]
    TooLong {
        /// Length in bytes including the newline.
        len: usize,
        /// The limit.
        max: usize,
        /// The line, escaped.
        line: String,
    },
    /// A byte outside printable ASCII 0x20..=0x7e (a newline inside the line included).
    #[error("byte {byte} at offset {offset} is not printable ASCII (expected 0x20..0x7e): {line}")]
    BadByte {
        /// The byte, escaped.
        byte: String,
        /// Its offset in the line.
        offset: usize,
        /// The line, escaped.
        line: String,
    },
    /// Nothing but the line terminator.
    #[error("empty line: expected a {expected}")]
    Empty {
        /// `request` or `reply`.
        expected: &'static str,
    },
    /// Two spaces in a row, or a leading or trailing space.
    #[error(
        "empty field {index} (two spaces in a row, or a leading/trailing space) in {line}: expected words separated by single spaces"
    )]
    EmptyField {
        /// 0-based field index.
        index: usize,
        /// The line, escaped.
        line: String,
    },
    /// The command (or reply kind) word is unknown.
    #[error("unknown {what} `{word}` in {line}: expected {expected}")]
    Unknown {
        /// `command`, `reply` or `error code`.
        what: &'static str,
        /// The word, escaped.
        word: String,
        /// The line, escaped.
        line: String,
        /// The words that are known.
        expected: &'static str,
    },
    /// Too few or too many fields for the command.
    #[error("`{command}` has {got} fields in {line}: expected {expected}")]
    FieldCount {
        /// The command or reply kind.
        command: &'static str,
        /// Fields after the command word(s).
        got: usize,
        /// What the command takes.
        expected: &'static str,
        /// The line, escaped.
        line: String,
    },
    /// A field is not of the expected form, or out of its range.
    #[error("field `{field}` of `{command}` is `{got}` in {line}: expected {expected}")]
    BadField {
        /// The command or reply kind.
        command: &'static str,
        /// The field's name.
        field: &'static str,
        /// The field, escaped.
        got: String,
        /// What it must be.
        expected: String,
        /// The line, escaped.
        line: String,
        /// True if the field is a number outside its range (`ERR 13`), false if malformed
        /// (`ERR 12`).
        out_of_range: bool,
    },
}

impl ParseError {
    /// The error code a firmware answers a request with this error: 3 too long, 4 bad bytes,
    /// 11 unknown command, 13 out of range, 12 anything else malformed.
    pub fn error_code(&self) -> ErrorCode {
        match self {
            ParseError::TooLong { .. } => ErrorCode::LineTooLong,
            ParseError::BadByte { .. } => ErrorCode::BadBytes,
            ParseError::Unknown { .. } => ErrorCode::UnknownCommand,
            ParseError::BadField { out_of_range: true, .. } => ErrorCode::OutOfRange,
            _ => ErrorCode::BadArguments,
        }
    }
}

/// Quotes and escapes bytes for an error message (`\n`, `\xff`, ...), cut after 96 bytes.
pub fn escape_bytes(bytes: &[u8]) -> String {
    let shown = &bytes[..bytes.len().min(SHOWN_BYTES)];
    let more = if bytes.len() > SHOWN_BYTES { format!("... ({} bytes)", bytes.len()) } else { String::new() };
    format!("\"{}\"{more}", shown.escape_ascii())
}

/// Splits off the terminator and checks length and bytes.
fn checked<'a>(raw: &'a [u8], expected: &'static str) -> Result<Line<'a>, ParseError> {
    let (body, terminated) = match raw.strip_suffix(b"\n") {
        Some(b) => (b, true),
        None => (raw, false),
    };
    let body = body.strip_suffix(b"\r").unwrap_or(body);
    let len = if terminated { raw.len() } else { raw.len() + 1 };
    if len > MAX_LINE_BYTES {
        return Err(ParseError::TooLong { len, max: MAX_LINE_BYTES, line: escape_bytes(raw) });
    }
    if let Some(offset) = body.iter().position(|b| !(0x20..=0x7e).contains(b)) {
        return Err(ParseError::BadByte {
            byte: escape_bytes(&body[offset..offset + 1]),
            offset,
            line: escape_bytes(raw),
        });
    }
    if body.is_empty() {
        return Err(ParseError::Empty { expected });
    }
    let text = std::str::from_utf8(body).map_err(|e| ParseError::BadByte {
        byte: escape_bytes(&body[e.valid_up_to()..(e.valid_up_to() + 1).min(body.len())]),
        offset: e.valid_up_to(),
        line: escape_bytes(raw),
    })?;
    Ok(Line { raw, text })
}

/// Splits a checked line into words separated by single spaces.
fn words<'a>(line: Line<'a>) -> Result<Vec<&'a str>, ParseError> {
    let words: Vec<&str> = line.text.split(' ').collect();
    if let Some(index) = words.iter().position(|w| w.is_empty()) {
        return Err(ParseError::EmptyField { index, line: line.shown() });
    }
    Ok(words)
}

/// The line being parsed, for error messages.
#[derive(Clone, Copy)]
struct Line<'a> {
    raw: &'a [u8],
    text: &'a str,
}

impl Line<'_> {
    fn shown(&self) -> String {
        escape_bytes(self.raw)
    }

    fn count(&self, command: &'static str, got: usize, expected: &'static str) -> ParseError {
        ParseError::FieldCount { command, got, expected, line: self.shown() }
    }

    fn field(
        &self,
        command: &'static str,
        field: &'static str,
        got: &str,
        expected: String,
        out_of_range: bool,
    ) -> ParseError {
        ParseError::BadField {
            command,
            field,
            got: escape_bytes(got.as_bytes()),
            expected,
            line: self.shown(),
            out_of_range,
        }
    }

    /// A decimal integer (optional leading `-`, at most 10 digits) within `min..=max`.
    fn int(
        &self,
        command: &'static str,
        field: &'static str,
        word: &str,
        min: i64,
        max: i64,
    ) -> Result<i64, ParseError> {
        let digits = word.strip_prefix('-').unwrap_or(word);
        if digits.is_empty() || digits.len() > 10 || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(self.field(command, field, word, format!("a decimal integer in {min}..={max}"), false));
        }
        let mut v: i64 = 0;
        for b in digits.bytes() {
            v = v * 10 + i64::from(b - b'0');
        }
        if word.starts_with('-') {
            v = -v;
        }
        if v < min || v > max {
            return Err(self.field(command, field, word, format!("an integer in {min}..={max}"), true));
        }
        Ok(v)
    }

    /// An integer or `-` (none).
    fn opt_int(
        &self,
        command: &'static str,
        field: &'static str,
        word: &str,
        min: i64,
        max: i64,
    ) -> Result<Option<i64>, ParseError> {
        if word == "-" { Ok(None) } else { self.int(command, field, word, min, max).map(Some) }
    }

    fn motion(&self, command: &'static str, w: &[&str]) -> Result<(u16, WireMotion), ParseError> {
        let t = i64::from(MAX_TRANSLATION_MM);
        let r = i64::from(MAX_ROTATION_CDEG);
        Ok((
            self.int(command, "seq", w[0], 0, i64::from(u16::MAX))? as u16,
            WireMotion {
                dx_mm: self.int(command, "dx_mm", w[1], -t, t)? as i32,
                dy_mm: self.int(command, "dy_mm", w[2], -t, t)? as i32,
                dyaw_cdeg: self.int(command, "dyaw_cdeg", w[3], -r, r)? as i32,
            },
        ))
    }
}

const REQUESTS: &str = "HELLO, AUTH, MOVE, SONAR, IMU, IMU DELTA, STATUS or PING";

/// Parses a request line; see [`Request::parse`].
pub(crate) fn parse_request(raw: &[u8]) -> Result<Request, ParseError> {
    let line = checked(raw, "request")?;
    if let Some(token) = line.text.strip_prefix("AUTH ") {
        // The token is everything after `AUTH `, verbatim, as the bridge compares it.
        if token.is_empty() {
            return Err(line.count("AUTH", 0, "1 (the token)"));
        }
        return Ok(Request::Auth { token: token.to_string() });
    }
    let w = words(line)?;
    let args = &w[1..];
    let n = args.len();
    match w[0] {
        "HELLO" => {
            if n != 1 {
                return Err(line.count("HELLO", n, "1 (the version)"));
            }
            Ok(Request::Hello { version: line.int("HELLO", "version", args[0], 0, 999)? as u16 })
        }
        "MOVE" => {
            if n != 4 {
                return Err(line.count("MOVE", n, "4 (seq dx_mm dy_mm dyaw_cdeg)"));
            }
            let (seq, motion) = line.motion("MOVE", args)?;
            Ok(Request::Move { seq, motion })
        }
        "SONAR" if n == 0 => Ok(Request::Sonar),
        "SONAR" => Err(line.count("SONAR", n, "none")),
        "IMU" if n == 0 => Ok(Request::Imu),
        "IMU" if n == 1 && args[0] == "DELTA" => Ok(Request::ImuDelta),
        "IMU" if n == 1 => Err(line.field("IMU", "mode", args[0], "`DELTA` or nothing".into(), false)),
        "IMU" => Err(line.count("IMU", n, "none or 1 (`DELTA`)")),
        "STATUS" if n == 0 => Ok(Request::Status),
        "STATUS" => Err(line.count("STATUS", n, "none")),
        "PING" if n == 0 => Ok(Request::Ping),
        "PING" => Err(line.count("PING", n, "none")),
        "AUTH" => Err(line.count("AUTH", n, "1 (the token)")),
        word => Err(ParseError::Unknown {
            what: "command",
            word: escape_bytes(word.as_bytes()),
            line: line.shown(),
            expected: REQUESTS,
        }),
    }
}

const REPLIES: &str = "OK HELLO, OK auth, OK PONG, OK MOVE, OK SONAR, OK IMU, OK IMU DELTA, OK STATUS or ERR";

/// Parses a reply line; see [`Reply::parse`].
pub(crate) fn parse_reply(raw: &[u8]) -> Result<Reply, ParseError> {
    let line = checked(raw, "reply")?;
    if line.text == "ERR" {
        return Err(line.count("ERR", 0, "a code (number or `busy`) and a text"));
    }
    if let Some(rest) = line.text.strip_prefix("ERR ") {
        return parse_err(rest, line);
    }
    let w = words(line)?;
    match w[0] {
        "OK" => parse_ok(&w[1..], line),
        word => Err(ParseError::Unknown {
            what: "reply",
            word: escape_bytes(word.as_bytes()),
            line: line.shown(),
            expected: REPLIES,
        }),
    }
}

fn parse_ok(w: &[&str], line: Line<'_>) -> Result<Reply, ParseError> {
    let Some(kind) = w.first() else {
        return Err(line.count("OK", 0, "a reply kind after OK"));
    };
    let args = &w[1..];
    let n = args.len();
    let r = i64::from(MAX_ROTATION_CDEG);
    match *kind {
        "HELLO" => {
            if n != 3 {
                return Err(line.count("OK HELLO", n, "3 (version `crawler` firmware)"));
            }
            let version = line.int("OK HELLO", "version", args[0], 1, 999)? as u16;
            if args[1] != "crawler" {
                return Err(line.field("OK HELLO", "device", args[1], "`crawler`".into(), false));
            }
            if args[2].len() > MAX_FIRMWARE_NAME {
                return Err(line.field(
                    "OK HELLO",
                    "firmware",
                    args[2],
                    format!("a name of at most {MAX_FIRMWARE_NAME} bytes"),
                    false,
                ));
            }
            Ok(Reply::Hello { version, firmware: args[2].to_string() })
        }
        "auth" if n == 0 => Ok(Reply::Auth),
        "auth" => Err(line.count("OK auth", n, "none")),
        "PONG" if n == 0 => Ok(Reply::Pong),
        "PONG" => Err(line.count("OK PONG", n, "none")),
        "MOVE" => {
            if n != 4 {
                return Err(line.count("OK MOVE", n, "4 (seq dx_mm dy_mm dyaw_cdeg)"));
            }
            let (seq, executed) = line.motion("OK MOVE", args)?;
            Ok(Reply::Moved { seq, executed })
        }
        "SONAR" => {
            if n == 0 || n > MAX_SONARS {
                return Err(line.count("OK SONAR", n, "1..=8 ranges (mm or `-`)"));
            }
            let ranges_mm = args
                .iter()
                .map(|a| line.opt_int("OK SONAR", "range_mm", a, 0, i64::from(u16::MAX)).map(|v| v.map(|v| v as u16)))
                .collect::<Result<_, _>>()?;
            Ok(Reply::Sonar { ranges_mm })
        }
        "IMU" => match args {
            [v] => Ok(Reply::Imu { yaw_cdeg: line.int("OK IMU", "yaw_cdeg", v, -r, r)? as i32 }),
            ["DELTA", v] => Ok(Reply::ImuDelta { dyaw_cdeg: line.int("OK IMU DELTA", "dyaw_cdeg", v, -r, r)? as i32 }),
            _ => Err(line.count("OK IMU", n, "1 (yaw_cdeg) or `DELTA dyaw_cdeg`")),
        },
        "STATUS" => {
            if n != 4 {
                return Err(line.count("OK STATUS", n, "4 (battery_mv uptime_s steps last_seq)"));
            }
            let u32max = i64::from(u32::MAX);
            Ok(Reply::Status(StatusReport {
                battery_mv: line.opt_int("OK STATUS", "battery_mv", args[0], 0, u32max)?.map(|v| v as u32),
                uptime_s: line.int("OK STATUS", "uptime_s", args[1], 0, u32max)? as u32,
                steps: line.int("OK STATUS", "steps", args[2], 0, u32max)? as u32,
                last_seq: line.opt_int("OK STATUS", "last_seq", args[3], 0, i64::from(u16::MAX))?.map(|v| v as u16),
            }))
        }
        word => Err(ParseError::Unknown {
            what: "reply",
            word: escape_bytes(format!("OK {word}").as_bytes()),
            line: line.shown(),
            expected: REPLIES,
        }),
    }
}

fn parse_err(rest: &str, line: Line<'_>) -> Result<Reply, ParseError> {
    // `ERR <code>` or `ERR <code> <text>`; the text is verbatim (any printable bytes).
    let (code_word, text) = rest.split_once(' ').unwrap_or((rest, ""));
    let Some(code) = ErrorCode::from_wire(code_word) else {
        return Err(line.field("ERR", "code", code_word, "a number 0..=999 or `busy`".into(), false));
    };
    if code == ErrorCode::Blocked {
        let args = words(Line { raw: line.raw, text })?;
        if args.len() != 5 || args[0] != "blocked" {
            return Err(line.count("ERR 20", args.len(), "5 (`blocked` seq dx_mm dy_mm dyaw_cdeg)"));
        }
        let (seq, executed) = line.motion("ERR 20 blocked", &args[1..])?;
        return Ok(Reply::Blocked { seq, executed });
    }
    Ok(Reply::Error { code, text: text.to_string() })
}
