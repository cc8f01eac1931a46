//! Round trips, error messages and property tests of the wire format.

use super::*;
use proptest::prelude::*;
use slam_core::{MotionCommand, SonarReading};

fn motion() -> impl Strategy<Value = WireMotion> {
    (
        -MAX_TRANSLATION_MM..=MAX_TRANSLATION_MM,
        -MAX_TRANSLATION_MM..=MAX_TRANSLATION_MM,
        -MAX_ROTATION_CDEG..=MAX_ROTATION_CDEG,
    )
        .prop_map(|(x, y, r)| WireMotion::new(x, y, r))
}

fn request() -> impl Strategy<Value = Request> {
    prop_oneof![
        (1u16..=999).prop_map(|version| Request::Hello { version }),
        "[ -~]{1,100}".prop_map(|token| Request::Auth { token }),
        (any::<u16>(), motion()).prop_map(|(seq, motion)| Request::Move { seq, motion }),
        Just(Request::Sonar),
        Just(Request::Imu),
        Just(Request::ImuDelta),
        Just(Request::Status),
        Just(Request::Ping),
    ]
}

fn error_code() -> impl Strategy<Value = ErrorCode> {
    (0u16..=1000).prop_map(|n| if n == 1000 { ErrorCode::Busy } else { ErrorCode::from_wire(&n.to_string()).unwrap() })
}

fn reply() -> impl Strategy<Value = Reply> {
    prop_oneof![
        (1u16..=999, "[!-~]{1,32}").prop_map(|(version, firmware)| Reply::Hello { version, firmware }),
        Just(Reply::Auth),
        Just(Reply::Pong),
        (any::<u16>(), motion()).prop_map(|(seq, executed)| Reply::Moved { seq, executed }),
        (any::<u16>(), motion()).prop_map(|(seq, executed)| Reply::Blocked { seq, executed }),
        proptest::collection::vec(proptest::option::of(any::<u16>()), 1..=MAX_SONARS)
            .prop_map(|ranges_mm| Reply::Sonar { ranges_mm }),
        (-MAX_ROTATION_CDEG..=MAX_ROTATION_CDEG).prop_map(|yaw_cdeg| Reply::Imu { yaw_cdeg }),
        (-MAX_ROTATION_CDEG..=MAX_ROTATION_CDEG).prop_map(|dyaw_cdeg| Reply::ImuDelta { dyaw_cdeg }),
        (proptest::option::of(any::<u32>()), any::<u32>(), any::<u32>(), proptest::option::of(any::<u16>())).prop_map(
            |(battery_mv, uptime_s, steps, last_seq)| Reply::Status(StatusReport {
                battery_mv,
                uptime_s,
                steps,
                last_seq
            })
        ),
        (error_code(), "([ -~]{0,100})?")
            .prop_filter("code 20 is Blocked", |(c, _)| *c != ErrorCode::Blocked)
            .prop_map(|(code, text)| Reply::Error { code, text }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn request_format_then_parse_is_identity(req in request()) {
        let line = req.to_line();
        prop_assert!(line.len() <= MAX_LINE_BYTES, "{line:?}");
        prop_assert_eq!(Request::parse(line.as_bytes()).unwrap(), req.clone());
        // `\r\n` and no terminator are accepted too.
        let crlf = format!("{req}\r\n");
        prop_assert_eq!(Request::parse(crlf.as_bytes()).unwrap(), req.clone());
        prop_assert_eq!(Request::parse(req.to_string().as_bytes()).unwrap(), req);
    }

    #[test]
    fn reply_format_then_parse_is_identity(rep in reply()) {
        let line = rep.to_line();
        prop_assert!(line.len() <= MAX_LINE_BYTES, "{line:?}");
        prop_assert_eq!(Reply::parse(line.as_bytes()).unwrap(), rep);
    }

    #[test]
    fn parsers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = Request::parse(&bytes);
        let _ = Reply::parse(&bytes);
    }

    #[test]
    fn parsers_never_panic_on_near_miss_text(s in "(OK |ERR |MOVE |IMU |HELLO |AUTH )?[-0-9A-Za-z ]{0,140}") {
        let _ = Request::parse(s.as_bytes());
        let _ = Reply::parse(s.as_bytes());
    }

    #[test]
    fn over_long_lines_are_rejected(extra in 0usize..200, crlf in any::<bool>()) {
        // MOVE followed by padding: 128 bytes with the newline would be the limit.
        let body = format!("STATUS{}", " ".repeat(MAX_LINE_BYTES - 6 + extra));
        let line = if crlf { format!("{body}\r\n") } else { format!("{body}\n") };
        prop_assert!(line.len() > MAX_LINE_BYTES);
        let too_long = matches!(Request::parse(line.as_bytes()), Err(ParseError::TooLong { .. }));
        prop_assert!(too_long);
        let too_long = matches!(Reply::parse(line.as_bytes()), Err(ParseError::TooLong { .. }));
        prop_assert!(too_long);
    }

    #[test]
    fn motion_conversion_rounds_to_half_a_unit(dx in -1.0f64..1.0, dy in -1.0f64..1.0, dyaw in -3.1f64..3.1) {
        let wire = WireMotion::from_command(&MotionCommand::new(dx, dy, dyaw)).unwrap();
        let back = wire.to_command();
        prop_assert!((back.dx_m - dx).abs() <= 0.0005 + 1e-12);
        prop_assert!((back.dy_m - dy).abs() <= 0.0005 + 1e-12);
        prop_assert!((back.dyaw_rad - dyaw).abs() <= 0.005f64.to_radians() + 1e-12);
        // The wire form is a fixed point of the conversion.
        prop_assert_eq!(WireMotion::from_command(&back).unwrap(), wire);
    }
}

#[test]
fn line_of_exactly_128_bytes_is_accepted() {
    let mut text = "ERR 40 ".to_string();
    text.push_str(&"x".repeat(MAX_LINE_BYTES - 1 - text.len()));
    let line = format!("{text}\n");
    assert_eq!(line.len(), MAX_LINE_BYTES);
    assert!(Reply::parse(line.as_bytes()).is_ok());
    // With `\r\n` the same text is one byte too long (the bridge counts the `\r`).
    let line = format!("{text}\r\n");
    assert!(matches!(Reply::parse(line.as_bytes()), Err(ParseError::TooLong { len: 129, .. })));
}

#[test]
fn wire_examples() {
    let m = Request::Move { seq: 7, motion: WireMotion::new(50, -20, 1500) };
    assert_eq!(m.to_line(), "MOVE 7 50 -20 1500\n");
    assert_eq!(
        Reply::parse(b"OK SONAR 512 - 2987 530\r\n").unwrap(),
        Reply::Sonar { ranges_mm: vec![Some(512), None, Some(2987), Some(530)] }
    );
    assert_eq!(
        Reply::parse(b"ERR 20 blocked 7 31 -12 0").unwrap(),
        Reply::Blocked { seq: 7, executed: WireMotion::new(31, -12, 0) }
    );
    assert_eq!(
        Reply::parse(b"ERR busy another client is connected\n").unwrap(),
        Reply::Error { code: ErrorCode::Busy, text: "another client is connected".into() }
    );
    assert_eq!(
        Reply::parse(b"ERR 5 timeout no reply from microcontroller").unwrap(),
        Reply::Error { code: ErrorCode::Timeout, text: "timeout no reply from microcontroller".into() }
    );
    assert_eq!(
        Reply::parse(b"OK HELLO 1 crawler isas-crawler-0.3").unwrap(),
        Reply::Hello { version: 1, firmware: "isas-crawler-0.3".into() }
    );
    assert_eq!(Request::parse(b"IMU DELTA\n").unwrap(), Request::ImuDelta);
    assert_eq!(Reply::parse(b"OK STATUS - 12 3 -").unwrap().to_string(), "OK STATUS - 12 3 -");
}

#[test]
fn error_messages_name_the_bytes_and_what_was_expected() {
    let e = Request::parse(b"MOVE 1 2 x3 4\n").unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("dy_mm") && msg.contains("\"x3\"") && msg.contains("decimal integer"), "{msg}");
    assert!(msg.contains("\"MOVE 1 2 x3 4\\n\""), "{msg}");
    assert_eq!(e.error_code(), ErrorCode::BadArguments);

    let e = Request::parse(b"MOVE 1 2000 0 0\n").unwrap_err();
    assert!(e.to_string().contains("-1000..=1000"), "{e}");
    assert_eq!(e.error_code(), ErrorCode::OutOfRange);

    let e = Request::parse(b"SON\xffAR\n").unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("\\xff") && msg.contains("offset 3") && msg.contains("printable ASCII"), "{msg}");
    assert_eq!(e.error_code(), ErrorCode::BadBytes);

    let e = Request::parse(b"JUMP 3\n").unwrap_err();
    assert!(e.to_string().contains("\"JUMP\"") && e.to_string().contains("MOVE"), "{e}");
    assert_eq!(e.error_code(), ErrorCode::UnknownCommand);

    let e = Request::parse(b"MOVE  1 2 3 4").unwrap_err();
    assert!(e.to_string().contains("single spaces"), "{e}");

    let e = Request::parse(b"SONAR 1").unwrap_err();
    assert!(e.to_string().contains("expected none"), "{e}");

    let e = Reply::parse(b"OK IMU 18001").unwrap_err();
    assert!(e.to_string().contains("yaw_cdeg") && e.to_string().contains("-18000..=18000"), "{e}");

    let e = Reply::parse(&[b'x'; 300]).unwrap_err();
    assert!(e.to_string().contains("(300 bytes)"), "{e}");

    assert!(matches!(Request::parse(b"\r\n"), Err(ParseError::Empty { .. })));
    assert!(matches!(Request::parse(b"AUTH \n"), Err(ParseError::FieldCount { .. })));
}

#[test]
fn unit_conversions() {
    assert_eq!(rad_to_cdeg(std::f64::consts::PI), -18000);
    assert_eq!(rad_to_cdeg(-std::f64::consts::PI), -18000);
    assert_eq!(rad_to_cdeg(3.0 * std::f64::consts::PI / 2.0), -9000);
    assert_eq!(rad_to_cdeg(0.000_001), 0);
    assert_eq!(rad_to_cdeg(f64::NAN), 0);
    // Halves round away from zero: 0.0005 m is 0.5 mm -> 1 mm.
    assert_eq!(WireMotion::from_command(&MotionCommand::new(0.0005, -0.0005, 0.0)).unwrap(), WireMotion::new(1, -1, 0));
    assert!(WireMotion::from_command(&MotionCommand::new(1.2, 0.0, 0.0)).is_err());
    assert!(WireMotion::from_command(&MotionCommand::new(f64::NAN, 0.0, 0.0)).is_err());
    assert_eq!(WireMotion::from_command_clamped(&MotionCommand::new(1.2, -3.0, 0.0)), WireMotion::new(1000, -1000, 0));
    assert_eq!(sonar_to_mm(&SonarReading::Echo { range_m: 0.5123 }), Some(512));
    assert_eq!(sonar_to_mm(&SonarReading::Echo { range_m: 100.0 }), Some(u16::MAX));
    assert_eq!(sonar_to_mm(&SonarReading::NoEcho), None);
    assert_eq!(mm_to_sonar(Some(512)), SonarReading::Echo { range_m: 0.512 });
    assert_eq!(wrap_cdeg(18000), -18000);
    assert_eq!(wrap_cdeg(-18001), 17999);
}

#[test]
fn error_helper_fits_the_line() {
    let r = Reply::error(ErrorCode::Internal, &"\u{e9}".repeat(500));
    assert!(r.to_line().len() <= MAX_LINE_BYTES);
    assert!(Reply::parse(r.to_line().as_bytes()).is_ok());
}
