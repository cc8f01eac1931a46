//! Serving an [`Emulator`] like the real crawler: over TCP (like `bridge-py`, one client at a
//! time) or over a pseudo-terminal (like the microcontroller's serial port).

use crate::emulator::{EmulatedRobot, Emulator};
use crate::framing::{Frame, LineReader};
use crate::protocol::{ErrorCode, Reply};
use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the servers look at their stop flag.
const POLL: Duration = Duration::from_millis(50);

/// Feeds received bytes through the emulator and returns the bytes to send back.
fn answer<R: EmulatedRobot>(reader: &mut LineReader, emulator: &mut Emulator<R>, data: &[u8]) -> Vec<u8> {
    reader.push(data);
    let mut out = Vec::new();
    while let Some(frame) = reader.next_frame() {
        match frame {
            Frame::Line(line) => {
                if let Some(reply) = emulator.handle_line(&line) {
                    out.extend_from_slice(reply.as_bytes());
                }
            }
            Frame::TooLong => {
                out.extend_from_slice(Reply::error(ErrorCode::LineTooLong, "line too long").to_line().as_bytes());
            }
        }
    }
    out
}

/// Reads what the client has sent without waiting and answers it; false if it hung up.
fn client_alive<R: EmulatedRobot>(stream: &mut TcpStream, reader: &mut LineReader, emulator: &mut Emulator<R>) -> bool {
    if stream.set_nonblocking(true).is_err() {
        return false;
    }
    let mut buf = [0u8; 512];
    let alive = loop {
        match stream.read(&mut buf) {
            Ok(0) => break false,
            Ok(n) => {
                let out = answer(reader, emulator, &buf[..n]);
                let _ = stream.set_nonblocking(false);
                if !out.is_empty() && stream.write_all(&out).is_err() {
                    break false;
                }
                if stream.set_nonblocking(true).is_err() {
                    break false;
                }
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => break true,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(_) => break false,
        }
    };
    alive && stream.set_nonblocking(false).is_ok()
}

/// Serves `emulator` on `listener` until `stop` is set, one client at a time: a second client
/// gets `ERR busy another client is connected` and is closed, as `bridge-py` does. Client
/// disconnects and errors end only that client. The emulator's state (handshake, last move)
/// outlives connections, as a firmware's does behind the bridge.
pub fn serve_tcp<R: EmulatedRobot>(
    listener: &TcpListener,
    emulator: &mut Emulator<R>,
    stop: &AtomicBool,
) -> io::Result<()> {
    listener.set_nonblocking(true)?;
    let mut client: Option<(TcpStream, LineReader)> = None;
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                // A client that hung up just before this one connected is gone, not busy.
                if let Some((old, reader)) = client.as_mut()
                    && !client_alive(old, reader, emulator)
                {
                    client = None;
                }
                if client.is_some() {
                    let mut s = stream;
                    let _ = s.set_nonblocking(false);
                    let _ = s.set_write_timeout(Some(Duration::from_millis(500)));
                    let _ = s.write_all(b"ERR busy another client is connected\n");
                    let _ = s.shutdown(std::net::Shutdown::Both);
                } else {
                    stream.set_nonblocking(false)?;
                    stream.set_read_timeout(Some(POLL))?;
                    stream.set_write_timeout(Some(Duration::from_secs(2)))?;
                    let _ = stream.set_nodelay(true);
                    client = Some((stream, LineReader::default()));
                }
                continue;
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
        let Some((stream, reader)) = client.as_mut() else {
            std::thread::sleep(POLL);
            continue;
        };
        let drop_client = match stream.read(&mut buf) {
            Ok(0) => true,
            Ok(n) => {
                let out = answer(reader, emulator, &buf[..n]);
                !out.is_empty() && stream.write_all(&out).is_err()
            }
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut) => false,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => false,
            Err(_) => true,
        };
        if drop_client {
            client = None;
        }
    }
    Ok(())
}

/// Serves `emulator` on a new pseudo-terminal (raw mode, no echo) until `stop` is set.
///
/// Returns the path of the slave side (open it like a serial port, e.g. with
/// [`crate::RemoteCrawler::connect_serial`]) and the thread serving the master side, which
/// gives the emulator back. The slave is kept open by the server, so clients may close and
/// reopen it.
pub fn serve_pty<R: EmulatedRobot + Send + 'static>(
    mut emulator: Emulator<R>,
    stop: Arc<AtomicBool>,
) -> io::Result<(PathBuf, JoinHandle<io::Result<Emulator<R>>>)> {
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
    use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
    use std::os::fd::AsFd;

    let pty = nix::pty::openpty(None, None).map_err(io::Error::from)?;
    let mut attrs = tcgetattr(&pty.slave).map_err(io::Error::from)?;
    cfmakeraw(&mut attrs);
    tcsetattr(&pty.slave, SetArg::TCSANOW, &attrs).map_err(io::Error::from)?;
    let path = nix::unistd::ttyname(&pty.slave).map_err(io::Error::from)?;
    let slave = pty.slave;
    let mut master = std::fs::File::from(pty.master);
    let handle = std::thread::Builder::new().name("crawler-pty".into()).spawn(move || {
        let _keep_open = slave;
        let mut reader = LineReader::default();
        let mut buf = [0u8; 512];
        while !stop.load(Ordering::Relaxed) {
            let ready = {
                let mut fds = [PollFd::new(master.as_fd(), PollFlags::POLLIN)];
                match poll(&mut fds, PollTimeout::from(POLL.as_millis() as u16)) {
                    Ok(n) => n > 0,
                    Err(nix::errno::Errno::EINTR) => false,
                    Err(e) => return Err(io::Error::from(e)),
                }
            };
            if !ready {
                continue;
            }
            match master.read(&mut buf) {
                Ok(0) => std::thread::sleep(POLL),
                Ok(n) => {
                    let out = answer(&mut reader, &mut emulator, &buf[..n]);
                    if !out.is_empty() {
                        master.write_all(&out)?;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                // EIO: no process has the slave open (cannot happen while we hold it).
                Err(e) if e.raw_os_error() == Some(5) => std::thread::sleep(POLL),
                Err(e) => return Err(e),
            }
        }
        Ok(emulator)
    })?;
    Ok((path, handle))
}
