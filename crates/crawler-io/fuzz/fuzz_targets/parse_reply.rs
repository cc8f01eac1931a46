//! Arbitrary bytes into the reply parser (the client's side of the wire).
#![no_main]

use crawler_io::Reply;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(rep) = Reply::parse(data) {
        assert_eq!(Reply::parse(rep.to_line().as_bytes()).as_ref(), Ok(&rep));
    }
});
