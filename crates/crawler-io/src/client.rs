//! A blocking client for the crawler over TCP (through `bridge-py`) or a serial port.
//!
//! Plain blocking sockets with per-read deadlines: the protocol is one request, one reply, so
//! a runtime would add nothing. Every call has a deadline ([`Timeouts`]); late replies to an
//! earlier request are recognised (replies name their kind, a `MOVE` reply its sequence number)
//! and skipped.

use crate::framing::{Frame, LineReader};
use crate::protocol::{
    ErrorCode, PROTOCOL_VERSION, ParseError, Reply, Request, StatusReport, UnitError, WireMotion, cdeg_to_rad,
    mm_to_sonar,
};
use serialport::SerialPort;
use slam_core::{ImuReading, MotionCommand, SonarReading};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// Deadlines and retries of a [`RemoteCrawler`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// Opening the TCP connection (default 3 s).
    pub connect: Duration,
    /// Waiting for the reply to anything but `MOVE` (default 1 s, the protocol's limit).
    pub reply: Duration,
    /// Waiting for the reply to `MOVE` (default 5 s, the protocol's limit).
    pub move_reply: Duration,
    /// How often a request is sent again after a timeout or `ERR 5` (default 1). Reads are
    /// idempotent; a `MOVE` is resent with the same sequence number, so it never runs twice.
    pub retries: u32,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            connect: Duration::from_secs(3),
            reply: Duration::from_secs(1),
            move_reply: Duration::from_secs(5),
            retries: 1,
        }
    }
}

/// What can go wrong talking to the crawler.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// An I/O error other than a disconnect.
    #[error("I/O error talking to the crawler: {0}")]
    Io(#[from] io::Error),
    /// No reply within the deadline (after the retries).
    #[error("no reply to `{request}` within {timeout:?}")]
    Timeout {
        /// The request line.
        request: String,
        /// The deadline of one attempt.
        timeout: Duration,
    },
    /// The connection was closed (by the peer, the bridge, or the device vanishing).
    #[error("the crawler disconnected ({0})")]
    Disconnected(String),
    /// A reply line that is not valid protocol.
    #[error("malformed reply: {0}")]
    Protocol(#[from] ParseError),
    /// A valid reply that does not answer the request.
    #[error("reply `{reply}` does not answer `{request}`")]
    UnexpectedReply {
        /// The request line.
        request: String,
        /// The reply line.
        reply: String,
    },
    /// The crawler (or the bridge) answered `ERR <code> <text>`.
    #[error("the crawler answered ERR {code} {text} to `{request}`")]
    Remote {
        /// The request line.
        request: String,
        /// The code.
        code: ErrorCode,
        /// The text.
        text: String,
    },
    /// `AUTH` or `HELLO` failed.
    #[error("handshake failed: {0}")]
    Handshake(String),
    /// The command cannot be put on the wire.
    #[error("invalid command: {0}")]
    InvalidCommand(#[from] UnitError),
}

/// Convenience alias.
pub type Result<T, E = ClientError> = std::result::Result<T, E>;

/// The crawler's answer to a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveReply {
    /// The sequence number it was sent with.
    pub seq: u16,
    /// What was asked for, as sent (rounded to millimetres and centidegrees).
    pub requested: MotionCommand,
    /// What the crawler reports it executed.
    pub executed: MotionCommand,
    /// True if the move stopped early at an obstacle (`ERR 20 blocked`).
    pub collided: bool,
}

trait Link: Read + Write + Send {
    fn set_deadline(&mut self, timeout: Duration) -> io::Result<()>;
}

impl Link for TcpStream {
    fn set_deadline(&mut self, timeout: Duration) -> io::Result<()> {
        self.set_read_timeout(Some(timeout.max(Duration::from_millis(1))))
    }
}

/// What a [`RemoteCrawler`] holds between closing its link and opening the next one: every
/// read and write fails as not connected, so a failed reconnect leaves a clear error behind.
struct ClosedLink;

impl Read for ClosedLink {
    fn read(&mut self, _: &mut [u8]) -> io::Result<usize> {
        Err(io::ErrorKind::NotConnected.into())
    }
}

impl Write for ClosedLink {
    fn write(&mut self, _: &[u8]) -> io::Result<usize> {
        Err(io::ErrorKind::NotConnected.into())
    }
    fn flush(&mut self) -> io::Result<()> {
        Err(io::ErrorKind::NotConnected.into())
    }
}

impl Link for ClosedLink {
    fn set_deadline(&mut self, _: Duration) -> io::Result<()> {
        Ok(())
    }
}

impl Link for Box<dyn SerialPort> {
    fn set_deadline(&mut self, timeout: Duration) -> io::Result<()> {
        self.set_timeout(timeout.max(Duration::from_millis(1))).map_err(io::Error::from)
    }
}

#[derive(Clone)]
enum Endpoint {
    Tcp { addrs: Vec<SocketAddr>, token: Option<String> },
    Serial { path: String, baud: u32 },
}

/// A crawler at the other end of a TCP connection (usually `bridge-py`) or a serial port.
///
/// On connect it sends `AUTH <token>` (TCP with a token), `HELLO 1`, and `STATUS` to continue the
/// firmware's sequence numbers. All calls block until the reply or the deadline.
pub struct RemoteCrawler {
    link: Box<dyn Link>,
    reader: LineReader,
    endpoint: Endpoint,
    timeouts: Timeouts,
    version: u16,
    firmware: String,
    next_seq: u16,
    /// A move sent whose reply never came (timeout or disconnect).
    pending_move: Option<(u16, WireMotion)>,
    /// After a timeout a late reply may still arrive: drain before the next request.
    stale: bool,
}

fn is_disconnect(e: &io::Error) -> bool {
    use io::ErrorKind::*;
    matches!(e.kind(), BrokenPipe | ConnectionReset | ConnectionAborted | UnexpectedEof | NotConnected)
        || e.raw_os_error() == Some(5) // EIO: the pty's other side closed
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut)
}

fn open(endpoint: &Endpoint, timeouts: &Timeouts) -> Result<Box<dyn Link>> {
    match endpoint {
        Endpoint::Tcp { addrs, .. } => {
            let mut last = None;
            for addr in addrs {
                match TcpStream::connect_timeout(addr, timeouts.connect) {
                    Ok(s) => {
                        s.set_nodelay(true)?;
                        s.set_write_timeout(Some(timeouts.reply.max(Duration::from_millis(1))))?;
                        return Ok(Box::new(s));
                    }
                    Err(e) => last = Some(e),
                }
            }
            Err(ClientError::Io(
                last.unwrap_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no address to connect to")),
            ))
        }
        Endpoint::Serial { path, baud } => {
            let port = serialport::new(path, *baud)
                .timeout(timeouts.reply)
                .open()
                .map_err(|e| ClientError::Io(io::Error::other(format!("{path}: {e}"))))?;
            let _ = port.clear(serialport::ClearBuffer::All);
            Ok(Box::new(port))
        }
    }
}

impl RemoteCrawler {
    /// Connects over TCP (to `bridge-py` or `crawler-slam emulate --listen`), authenticates with
    /// `token` if given, and performs the handshake.
    pub fn connect_tcp(addr: impl ToSocketAddrs, token: Option<&str>, timeouts: Timeouts) -> Result<RemoteCrawler> {
        let addrs: Vec<SocketAddr> = addr.to_socket_addrs()?.collect();
        Self::connect(Endpoint::Tcp { addrs, token: token.map(str::to_string) }, timeouts)
    }

    /// Opens a serial port (8N1, no flow control; a pty from `emulate --pty` works too) and
    /// performs the handshake.
    pub fn connect_serial(path: &str, baud: u32, timeouts: Timeouts) -> Result<RemoteCrawler> {
        Self::connect(Endpoint::Serial { path: path.to_string(), baud }, timeouts)
    }

    fn connect(endpoint: Endpoint, timeouts: Timeouts) -> Result<RemoteCrawler> {
        let link = open(&endpoint, &timeouts)?;
        let mut c = RemoteCrawler {
            link,
            reader: LineReader::default(),
            endpoint,
            timeouts,
            version: 0,
            firmware: String::new(),
            next_seq: 0,
            pending_move: None,
            stale: false,
        };
        c.handshake()?;
        let status = c.status()?;
        c.next_seq = status.last_seq.map_or(0, |s| s.wrapping_add(1));
        Ok(c)
    }

    fn handshake(&mut self) -> Result<()> {
        if let Endpoint::Tcp { token: Some(token), .. } = &self.endpoint {
            let req = Request::Auth { token: token.clone() };
            match self.exchange(&req, self.timeouts.reply) {
                Ok(Reply::Auth) => {}
                Ok(Reply::Error { code, text }) => {
                    return Err(ClientError::Handshake(format!("the bridge refused AUTH: ERR {code} {text}")));
                }
                Ok(other) => {
                    return Err(ClientError::Handshake(format!("expected `OK auth`, got `{other}`")));
                }
                Err(ClientError::Timeout { .. }) => {
                    return Err(ClientError::Handshake("no answer to AUTH (is this the bridge?)".into()));
                }
                Err(e) => return Err(e),
            }
        }
        let req = Request::Hello { version: PROTOCOL_VERSION };
        match self.exchange(&req, self.timeouts.reply)? {
            Reply::Hello { version, firmware } if (1..=PROTOCOL_VERSION).contains(&version) => {
                self.version = version;
                self.firmware = firmware;
                Ok(())
            }
            Reply::Hello { version, .. } => Err(ClientError::Handshake(format!(
                "the crawler chose version {version}, this client speaks 1..={PROTOCOL_VERSION}"
            ))),
            Reply::Error { code, text } => {
                Err(ClientError::Handshake(format!("HELLO {PROTOCOL_VERSION} was answered ERR {code} {text}")))
            }
            other => Err(ClientError::Handshake(format!("expected `OK HELLO`, got `{other}`"))),
        }
    }

    /// Closes the link and opens it again with the same handshake. The sequence counter and a
    /// move still pending are kept, so [`RemoteCrawler::resume_move`] can finish that move.
    ///
    /// The old link is closed before the new one is opened: the bridge (and `emulate --listen`)
    /// serve one client at a time and answer `ERR busy` to a second one, and a serial port is
    /// opened exclusively.
    pub fn reconnect(&mut self) -> Result<()> {
        self.link = Box::new(ClosedLink);
        self.link = open(&self.endpoint, &self.timeouts)?;
        self.reader.clear();
        self.stale = false;
        self.handshake()
    }

    /// The protocol version agreed in the handshake.
    pub fn protocol_version(&self) -> u16 {
        self.version
    }

    /// The firmware's name from `OK HELLO`.
    pub fn firmware(&self) -> &str {
        &self.firmware
    }

    /// The move whose reply never came (after a timeout or disconnect), if any.
    pub fn pending_move(&self) -> Option<(u16, WireMotion)> {
        self.pending_move
    }

    /// Moves in the body frame: translate by (`dx_m`, `dy_m`), then rotate by `dyaw_rad`.
    /// Rounded to millimetres and centidegrees; translations beyond 1 m per axis are an error.
    /// A blocked move is not an error: it returns `collided: true` and what was executed.
    pub fn move_by(&mut self, cmd: &MotionCommand) -> Result<MoveReply> {
        let motion = WireMotion::from_command(cmd)?;
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        self.send_move(seq, motion)
    }

    /// Sends the pending move again with its own sequence number (after a timeout or a
    /// [`RemoteCrawler::reconnect`]): the firmware runs it if it never got it, or repeats its
    /// stored reply if it did. `None` if no move is pending.
    pub fn resume_move(&mut self) -> Option<Result<MoveReply>> {
        let (seq, motion) = self.pending_move?;
        Some(self.send_move(seq, motion))
    }

    fn send_move(&mut self, seq: u16, motion: WireMotion) -> Result<MoveReply> {
        self.pending_move = Some((seq, motion));
        let req = Request::Move { seq, motion };
        let reply = self.request(&req, self.timeouts.move_reply)?;
        self.pending_move = None;
        let (executed, collided) = match reply {
            Reply::Moved { executed, .. } => (executed, false),
            Reply::Blocked { executed, .. } => (executed, true),
            other => return Err(self.unexpected(&req, &other)),
        };
        Ok(MoveReply { seq, requested: motion.to_command(), executed: executed.to_command(), collided })
    }

    /// Reads every sonar once, in mount order (metres; no echo as [`SonarReading::NoEcho`]).
    pub fn read_sonars(&mut self) -> Result<Vec<SonarReading>> {
        match self.request(&Request::Sonar, self.timeouts.reply)? {
            Reply::Sonar { ranges_mm } => Ok(ranges_mm.into_iter().map(mm_to_sonar).collect()),
            other => Err(self.unexpected(&Request::Sonar, &other)),
        }
    }

    /// Reads the absolute yaw (radians in [-pi, pi), the IMU's own frame).
    pub fn read_imu(&mut self) -> Result<ImuReading> {
        match self.request(&Request::Imu, self.timeouts.reply)? {
            Reply::Imu { yaw_cdeg } => Ok(ImuReading::AbsoluteYaw { yaw_rad: cdeg_to_rad(yaw_cdeg) }),
            other => Err(self.unexpected(&Request::Imu, &other)),
        }
    }

    /// Reads the change of yaw over the last move (radians).
    pub fn read_imu_delta(&mut self) -> Result<ImuReading> {
        match self.request(&Request::ImuDelta, self.timeouts.reply)? {
            Reply::ImuDelta { dyaw_cdeg } => Ok(ImuReading::DeltaYaw { dyaw_rad: cdeg_to_rad(dyaw_cdeg) }),
            other => Err(self.unexpected(&Request::ImuDelta, &other)),
        }
    }

    /// Reads battery, uptime, step counter and the last sequence number.
    pub fn status(&mut self) -> Result<StatusReport> {
        match self.request(&Request::Status, self.timeouts.reply)? {
            Reply::Status(s) => Ok(s),
            other => Err(self.unexpected(&Request::Status, &other)),
        }
    }

    /// Sends `PING` and waits for `OK PONG`; returns the round-trip time.
    pub fn ping(&mut self) -> Result<Duration> {
        let t = Instant::now();
        match self.request(&Request::Ping, self.timeouts.reply)? {
            Reply::Pong => Ok(t.elapsed()),
            other => Err(self.unexpected(&Request::Ping, &other)),
        }
    }

    /// Closes the connection.
    pub fn close(mut self) -> Result<()> {
        self.link.flush().or_else(|e| if is_disconnect(&e) { Ok(()) } else { Err(e) })?;
        Ok(())
    }

    fn unexpected(&self, req: &Request, reply: &Reply) -> ClientError {
        ClientError::UnexpectedReply { request: req.to_string(), reply: reply.to_string() }
    }

    /// One request with retries on timeout and `ERR 5`; `ERR` replies become
    /// [`ClientError::Remote`] (except `ERR 20 blocked`, a [`Reply::Blocked`]).
    fn request(&mut self, req: &Request, timeout: Duration) -> Result<Reply> {
        let mut attempt = 0;
        loop {
            let result = self.exchange(req, timeout);
            let retry =
                matches!(&result, Err(ClientError::Timeout { .. }) | Ok(Reply::Error { code: ErrorCode::Timeout, .. }));
            if retry && attempt < self.timeouts.retries {
                attempt += 1;
                continue;
            }
            return match result? {
                Reply::Error { code, text } => Err(ClientError::Remote { request: req.to_string(), code, text }),
                reply => Ok(reply),
            };
        }
    }

    /// Writes one request and reads lines until one answers it.
    fn exchange(&mut self, req: &Request, timeout: Duration) -> Result<Reply> {
        if self.stale {
            self.drain()?;
        }
        let line = req.to_line();
        if let Err(e) = self.link.write_all(line.as_bytes()).and_then(|_| self.link.flush()) {
            return Err(if is_disconnect(&e) {
                ClientError::Disconnected(format!("writing `{req}`: {e}"))
            } else if is_timeout(&e) {
                self.stale = true;
                ClientError::Timeout { request: req.to_string(), timeout }
            } else {
                ClientError::Io(e)
            });
        }
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(frame) = self.reader.next_frame() {
                let bytes = match frame {
                    Frame::Line(bytes) => bytes,
                    Frame::TooLong => {
                        return Err(ClientError::Protocol(ParseError::TooLong {
                            len: crate::protocol::MAX_LINE_BYTES + 1,
                            max: crate::protocol::MAX_LINE_BYTES,
                            line: "(dropped)".into(),
                        }));
                    }
                };
                if bytes.iter().all(|b| matches!(b, b'\r' | b'\n')) {
                    continue; // blank lines carry nothing
                }
                let reply = Reply::parse(&bytes)?;
                if reply.answers(req) {
                    return Ok(reply);
                }
                // A late reply to an earlier request: skip it.
            }
            let now = Instant::now();
            if now >= deadline {
                self.stale = true;
                return Err(ClientError::Timeout { request: req.to_string(), timeout });
            }
            self.link.set_deadline(deadline - now)?;
            let mut buf = [0u8; 256];
            match self.link.read(&mut buf) {
                Ok(0) => {
                    return Err(ClientError::Disconnected(format!(
                        "connection closed while waiting for the reply to `{req}`"
                    )));
                }
                Ok(n) => self.reader.push(&buf[..n]),
                Err(e) if is_timeout(&e) || e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if is_disconnect(&e) => {
                    return Err(ClientError::Disconnected(format!("waiting for the reply to `{req}`: {e}")));
                }
                Err(e) => return Err(ClientError::Io(e)),
            }
        }
    }

    /// Discards whatever arrives within 20 ms (late replies after a timeout).
    fn drain(&mut self) -> Result<()> {
        self.reader.clear();
        let deadline = Instant::now() + Duration::from_millis(20);
        let mut buf = [0u8; 256];
        while Instant::now() < deadline {
            self.link.set_deadline(deadline - Instant::now())?;
            match self.link.read(&mut buf) {
                Ok(0) => {
                    return Err(ClientError::Disconnected("connection closed after a timeout".into()));
                }
                Ok(_) => {}
                Err(e) if is_timeout(&e) || e.kind() == io::ErrorKind::Interrupted => break,
                Err(e) if is_disconnect(&e) => {
                    return Err(ClientError::Disconnected(e.to_string()));
                }
                Err(e) => return Err(ClientError::Io(e)),
            }
        }
        self.stale = false;
        Ok(())
    }
}

impl std::fmt::Debug for Endpoint {
    /// Never prints the token.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Tcp { addrs, token } => {
                write!(f, "tcp {addrs:?}{}", if token.is_some() { " (with token)" } else { "" })
            }
            Endpoint::Serial { path, baud } => write!(f, "serial {path} at {baud} baud"),
        }
    }
}

impl std::fmt::Debug for RemoteCrawler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemoteCrawler")
            .field("endpoint", &self.endpoint)
            .field("version", &self.version)
            .field("firmware", &self.firmware)
            .field("next_seq", &self.next_seq)
            .finish()
    }
}
