//! The client against the emulator over real loopback TCP and a pty, and against misbehaving
//! servers: silence (timeout), a disconnect mid-session, a bridge-like token handshake.

mod common;

use common::Corridor;
use crawler_io::{ClientError, Emulator, ErrorCode, RemoteCrawler, Timeouts, serve_pty, serve_tcp};
use slam_core::{ImuReading, MotionCommand, SonarReading};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread;
use std::time::{Duration, Instant};

fn fast() -> Timeouts {
    Timeouts {
        connect: Duration::from_secs(2),
        reply: Duration::from_millis(300),
        move_reply: Duration::from_millis(600),
        retries: 1,
    }
}

/// Runs the emulator on 127.0.0.1:0 in a thread; returns its address and stop flag.
fn emulator_on_tcp() -> (std::net::SocketAddr, Arc<AtomicBool>, thread::JoinHandle<Emulator<Corridor>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let h = thread::spawn(move || {
        let mut e = Emulator::new(Corridor::default(), "test-fw");
        serve_tcp(&listener, &mut e, &s).unwrap();
        e
    });
    (addr, stop, h)
}

fn drive(c: &mut RemoteCrawler) {
    assert_eq!(c.protocol_version(), 1);
    assert_eq!(c.firmware(), "test-fw");
    let r = c.move_by(&MotionCommand::new(0.1, 0.0, 0.5)).unwrap();
    assert!(!r.collided);
    assert!((r.executed.dx_m - 0.1).abs() < 1e-9);
    assert!((r.executed.dyaw_rad - 0.5).abs() < 1e-4);
    let s = c.read_sonars().unwrap();
    assert_eq!(s.len(), 4);
    assert_eq!(s[0], SonarReading::NoEcho);
    match c.read_imu().unwrap() {
        ImuReading::AbsoluteYaw { yaw_rad } => assert!((yaw_rad - 0.5).abs() < 1e-4),
        other => panic!("{other:?}"),
    }
    match c.read_imu_delta().unwrap() {
        ImuReading::DeltaYaw { dyaw_rad } => assert!((dyaw_rad - 0.5).abs() < 1e-4),
        other => panic!("{other:?}"),
    }
    // Sideways into the wall: blocked, not an error.
    let r = c.move_by(&MotionCommand::new(0.0, 0.9, 0.0)).unwrap();
    assert!(r.collided);
    assert_eq!(r.executed, MotionCommand::new(0.0, 0.0, 0.0));
    let st = c.status().unwrap();
    assert_eq!(st.steps, 2);
    assert_eq!(st.battery_mv, Some(7400));
    assert_eq!(st.last_seq, Some(r.seq));
    assert!(c.ping().unwrap() < Duration::from_secs(1));
    assert!(matches!(c.move_by(&MotionCommand::new(2.0, 0.0, 0.0)), Err(ClientError::InvalidCommand(_))));
}

#[test]
fn tcp_session_against_the_emulator() {
    let (addr, stop, h) = emulator_on_tcp();
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    drive(&mut c);
    c.close().unwrap();
    // A second session continues the firmware's sequence numbers (no move is skipped as a
    // duplicate of the last one).
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    let r = c.move_by(&MotionCommand::new(0.05, 0.0, 0.0)).unwrap();
    assert!(!r.collided);
    assert_eq!(c.status().unwrap().steps, 3);
    // A second concurrent client is refused with `ERR busy` like the bridge does.
    let second = RemoteCrawler::connect_tcp(addr, None, fast());
    match second {
        Err(ClientError::Handshake(msg)) => assert!(msg.contains("busy"), "{msg}"),
        other => panic!("expected busy, got {other:?}"),
    }
    drop(c);
    stop.store(true, Ordering::Relaxed);
    let e = h.join().unwrap();
    assert_eq!(e.robot().moves, 3);
}

#[test]
fn pty_session_against_the_emulator() {
    let stop = Arc::new(AtomicBool::new(false));
    let (path, h) = serve_pty(Emulator::new(Corridor::default(), "test-fw"), stop.clone()).unwrap();
    let path = path.to_str().unwrap().to_string();
    let mut c = RemoteCrawler::connect_serial(&path, 115_200, fast()).unwrap();
    drive(&mut c);
    c.close().unwrap();
    // The pty can be reopened.
    let mut c = RemoteCrawler::connect_serial(&path, 115_200, fast()).unwrap();
    assert_eq!(c.status().unwrap().steps, 2);
    // A reconnect closes the port before opening it again: serialport opens it exclusively, so
    // opening first fails every time.
    c.reconnect().unwrap();
    assert_eq!(c.status().unwrap().steps, 2);
    drop(c);
    stop.store(true, Ordering::Relaxed);
    let e = h.join().unwrap().unwrap();
    assert_eq!(e.steps(), 2);
}

/// A server that answers the handshake and then runs `then` on the connection.
fn scripted(then: impl FnOnce(&mut BufReader<std::net::TcpStream>) + Send + 'static) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    thread::spawn(move || {
        let (s, _) = listener.accept().unwrap();
        let mut r = BufReader::new(s);
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        assert_eq!(line, "HELLO 1\n");
        r.get_mut().write_all(b"OK HELLO 1 crawler scripted\n").unwrap();
        line.clear();
        r.read_line(&mut line).unwrap();
        assert_eq!(line, "STATUS\n");
        r.get_mut().write_all(b"OK STATUS - 5 41 41\n").unwrap();
        then(&mut r);
    });
    addr
}

#[test]
fn silence_gives_a_timeout_after_the_retry() {
    let addr = scripted(|r| {
        let mut line = String::new();
        // Read both attempts, answer neither; hold the connection open.
        for _ in 0..2 {
            line.clear();
            r.read_line(&mut line).unwrap();
            assert_eq!(line, "SONAR\n");
        }
        thread::sleep(Duration::from_secs(2));
    });
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    let t = Instant::now();
    match c.read_sonars() {
        Err(ClientError::Timeout { request, .. }) => assert_eq!(request, "SONAR"),
        other => panic!("expected a timeout, got {other:?}"),
    }
    let took = t.elapsed();
    assert!(took >= Duration::from_millis(600) && took < Duration::from_millis(1500), "{took:?}");
}

#[test]
fn a_move_retried_after_a_timeout_keeps_its_sequence_number_and_late_replies_are_skipped() {
    let addr = scripted(|r| {
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        assert_eq!(line, "MOVE 42 100 0 0\n"); // continues after last_seq 41
        line.clear();
        r.read_line(&mut line).unwrap();
        assert_eq!(line, "MOVE 42 100 0 0\n", "the retry reuses the sequence number");
        // A stale reply to something else, then the answer.
        r.get_mut().write_all(b"OK SONAR 1 2 3 4\nOK MOVE 41 0 0 0\nOK MOVE 42 98 1 -3\n").unwrap();
        thread::sleep(Duration::from_millis(500));
    });
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    let r = c.move_by(&MotionCommand::new(0.1, 0.0, 0.0)).unwrap();
    assert_eq!(r.seq, 42);
    assert!((r.executed.dx_m - 0.098).abs() < 1e-12);
    assert!(c.pending_move().is_none());
}

#[test]
fn disconnect_mid_session_is_reported_as_disconnected() {
    let addr = scripted(|r| {
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        r.get_mut().write_all(b"OK SONAR 1 2 3 4\n").unwrap();
        line.clear();
        r.read_line(&mut line).unwrap(); // the MOVE: hang up without answering
    });
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    assert_eq!(c.read_sonars().unwrap().len(), 4);
    match c.move_by(&MotionCommand::new(0.05, 0.0, 0.0)) {
        Err(ClientError::Disconnected(why)) => assert!(why.contains("MOVE 42"), "{why}"),
        other => panic!("expected Disconnected, got {other:?}"),
    }
    assert_eq!(c.pending_move().map(|m| m.0), Some(42));
    // Later requests fail the same way instead of hanging.
    assert!(matches!(c.read_imu(), Err(ClientError::Disconnected(_) | ClientError::Io(_))));
}

#[test]
fn garbage_and_remote_errors_are_clear() {
    let addr = scripted(|r| {
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        r.get_mut().write_all(b"OK SONAR 1 x 3 4\n").unwrap();
        line.clear();
        r.read_line(&mut line).unwrap();
        r.get_mut().write_all(b"ERR 30 sensor failure imu\n").unwrap();
        thread::sleep(Duration::from_millis(300));
    });
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    let e = c.read_sonars().unwrap_err();
    assert!(matches!(e, ClientError::Protocol(_)), "{e:?}");
    assert!(e.to_string().contains("\"x\""), "{e}");
    match c.read_imu() {
        Err(ClientError::Remote { code, text, request }) => {
            assert_eq!(code, ErrorCode::Sensor);
            assert_eq!(text, "sensor failure imu");
            assert_eq!(request, "IMU");
        }
        other => panic!("{other:?}"),
    }
}

/// A bridge-like server: `AUTH <token>` first, then forwards to an emulator.
fn fake_bridge(token: &'static str) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    thread::spawn(move || {
        let mut e = Emulator::new(Corridor::default(), "test-fw");
        for stream in listener.incoming() {
            let s = stream.unwrap();
            let mut r = BufReader::new(s);
            let mut line = String::new();
            if r.read_line(&mut line).unwrap() == 0 {
                continue;
            }
            if line.trim_end() != format!("AUTH {token}") {
                let _ = r.get_mut().write_all(b"ERR 6 unauthorized\n");
                continue;
            }
            r.get_mut().write_all(b"OK auth\n").unwrap();
            loop {
                line.clear();
                if r.read_line(&mut line).unwrap_or(0) == 0 {
                    break;
                }
                if let Some(reply) = e.handle_line(line.as_bytes()) {
                    r.get_mut().write_all(reply.as_bytes()).unwrap();
                }
            }
        }
    });
    addr
}

#[test]
fn token_handshake_with_a_bridge_like_server() {
    let addr = fake_bridge("s3cret");
    let mut c = RemoteCrawler::connect_tcp(addr, Some("s3cret"), fast()).unwrap();
    assert_eq!(c.firmware(), "test-fw");
    assert!(!c.move_by(&MotionCommand::new(0.1, 0.0, 0.0)).unwrap().collided);
    drop(c);
    match RemoteCrawler::connect_tcp(addr, Some("wrong"), fast()) {
        Err(ClientError::Handshake(msg)) => assert!(msg.contains("ERR 6"), "{msg}"),
        other => panic!("{other:?}"),
    }
    // Without a token the bridge takes HELLO for a wrong AUTH.
    assert!(matches!(RemoteCrawler::connect_tcp(addr, None, fast()), Err(ClientError::Handshake(_))));
}

/// A one-client server like the bridge, strict about overlap: when a connection arrives while
/// the previous one is still open, the newcomer gets `ERR busy` and is closed. Each connection is
/// served by its own thread, so the check runs the moment a connection is accepted. The check
/// peeks at the previous connection without blocking, which makes its socket non-blocking for a
/// moment: the serving thread retries what that interrupts.
fn strict_one_client_server() -> std::net::SocketAddr {
    use std::io::ErrorKind::WouldBlock;
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let emulator = Arc::new(std::sync::Mutex::new(Emulator::new(Corridor::default(), "test-fw")));
    thread::spawn(move || {
        let mut previous: Option<std::net::TcpStream> = None;
        for stream in listener.incoming() {
            let Ok(mut s) = stream else { return };
            let old_open = previous.as_ref().is_some_and(|old| {
                old.set_nonblocking(true).unwrap();
                // Open: nothing to read yet, or unread bytes; closed: end of file or an error.
                let open = match old.peek(&mut [0u8; 1]) {
                    Ok(n) => n > 0,
                    Err(e) => e.kind() == WouldBlock,
                };
                old.set_nonblocking(false).unwrap();
                open
            });
            if old_open {
                let _ = s.write_all(b"ERR busy another client is connected\n");
                continue;
            }
            previous = Some(s.try_clone().unwrap());
            let e = emulator.clone();
            thread::spawn(move || {
                let mut r = BufReader::new(s);
                let mut line = Vec::new();
                loop {
                    // A read cut short keeps what it read in `line`.
                    match r.read_until(b'\n', &mut line) {
                        Ok(0) => return,
                        Ok(_) if line.ends_with(b"\n") => {}
                        Ok(_) => continue,
                        Err(err) if err.kind() == WouldBlock => {
                            thread::sleep(Duration::from_millis(1));
                            continue;
                        }
                        Err(_) => return,
                    }
                    let reply = e.lock().unwrap().handle_line(&line);
                    line.clear();
                    let mut out = reply.unwrap_or_default().into_bytes();
                    while !out.is_empty() {
                        match r.get_mut().write(&out) {
                            Ok(n) => drop(out.drain(..n)),
                            Err(err) if err.kind() == WouldBlock => thread::sleep(Duration::from_millis(1)),
                            Err(_) => return,
                        }
                    }
                }
            });
        }
    });
    addr
}

#[test]
fn reconnect_closes_the_old_link_before_opening_the_new_one() {
    // Opening the new link first raced the server's accept against the old link's close and got
    // `ERR busy` from time to time (once in CI). The strict server sees an overlap whenever its
    // check runs before the old close: with the old order, 5 of 6 runs of this test failed. Over
    // the pty the old order fails every time (`pty_session_against_the_emulator`).
    let addr = strict_one_client_server();
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    for i in 0..300 {
        if let Err(e) = c.reconnect() {
            panic!("reconnect {i}: {e}");
        }
        assert!(!c.move_by(&MotionCommand::new(0.01, 0.0, 0.0)).unwrap().collided);
    }
}

#[test]
fn reconnect_and_resume_a_move_without_running_it_twice() {
    let (addr, stop, h) = emulator_on_tcp();
    let mut c = RemoteCrawler::connect_tcp(addr, None, fast()).unwrap();
    c.move_by(&MotionCommand::new(0.1, 0.0, 0.0)).unwrap();
    // Nothing is pending after an answered move, also across a reconnect.
    c.reconnect().unwrap();
    assert!(c.resume_move().is_none());
    drop(c);
    // A MOVE resent with the last sequence number (a retry) is answered from memory.
    let mut raw = std::net::TcpStream::connect(addr).unwrap();
    raw.write_all(b"MOVE 0 100 0 0\nSTATUS\n").unwrap();
    let mut r = BufReader::new(raw);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert_eq!(line, "OK MOVE 0 100 0 0\n");
    line.clear();
    r.read_line(&mut line).unwrap();
    assert!(line.starts_with("OK STATUS 7400 ") && line.ends_with(" 1 0\n"), "{line}");
    drop(r);
    stop.store(true, Ordering::Relaxed);
    assert_eq!(h.join().unwrap().robot().moves, 1);
}
