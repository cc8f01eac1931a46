//! Splitting a byte stream into lines with a length limit, as the bridge does.

use crate::protocol::MAX_LINE_BYTES;
use std::collections::VecDeque;

/// One framed line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Frame {
    /// A complete line, with its `\n` (and a `\r` before it, if one was sent).
    Line(Vec<u8>),
    /// A line longer than the limit; its bytes were dropped up to and including its `\n`.
    TooLong,
}

/// Splits bytes into [`Frame`]s. The buffer never holds more than the limit: an over-long line
/// is dropped as it arrives and reported once its newline is seen (the bridge's `LineReader`).
#[derive(Debug, Clone)]
pub struct LineReader {
    max: usize,
    buf: Vec<u8>,
    discarding: bool,
    frames: VecDeque<Frame>,
}

impl Default for LineReader {
    fn default() -> Self {
        Self::new(MAX_LINE_BYTES)
    }
}

impl LineReader {
    /// A reader for lines of at most `max` bytes including the newline.
    pub fn new(max: usize) -> Self {
        Self { max: max.max(1), buf: Vec::with_capacity(max), discarding: false, frames: VecDeque::new() }
    }

    /// Adds received bytes.
    pub fn push(&mut self, mut data: &[u8]) {
        while !data.is_empty() {
            match data.iter().position(|&b| b == b'\n') {
                Some(i) => {
                    let (head, tail) = data.split_at(i + 1);
                    data = tail;
                    if self.discarding || self.buf.len() + head.len() > self.max {
                        self.frames.push_back(Frame::TooLong);
                    } else {
                        let mut line = std::mem::take(&mut self.buf);
                        line.extend_from_slice(head);
                        self.frames.push_back(Frame::Line(line));
                    }
                    self.buf.clear();
                    self.discarding = false;
                }
                None => {
                    if !self.discarding {
                        if self.buf.len() + data.len() >= self.max {
                            // No newline within the limit: this line cannot fit any more.
                            self.buf.clear();
                            self.discarding = true;
                        } else {
                            self.buf.extend_from_slice(data);
                        }
                    }
                    data = &[];
                }
            }
        }
    }

    /// The oldest complete frame, if any.
    pub fn next_frame(&mut self) -> Option<Frame> {
        self.frames.pop_front()
    }

    /// Forgets a partial line and all pending frames.
    pub fn clear(&mut self) {
        self.buf.clear();
        self.discarding = false;
        self.frames.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_and_limits() {
        let mut r = LineReader::new(8);
        r.push(b"ab\ncd");
        assert_eq!(r.next_frame(), Some(Frame::Line(b"ab\n".to_vec())));
        assert_eq!(r.next_frame(), None);
        r.push(b"efg\n1234567\n12345678");
        assert_eq!(r.next_frame(), Some(Frame::Line(b"cdefg\n".to_vec())));
        assert_eq!(r.next_frame(), Some(Frame::Line(b"1234567\n".to_vec())));
        assert_eq!(r.next_frame(), None);
        r.push(b"9999\nok\n");
        assert_eq!(r.next_frame(), Some(Frame::TooLong));
        assert_eq!(r.next_frame(), Some(Frame::Line(b"ok\n".to_vec())));
        // Exactly the limit with the newline is fine; one more byte is not.
        r.push(b"1234567\n12345678\n");
        assert_eq!(r.next_frame(), Some(Frame::Line(b"1234567\n".to_vec())));
        assert_eq!(r.next_frame(), Some(Frame::TooLong));
    }
}
