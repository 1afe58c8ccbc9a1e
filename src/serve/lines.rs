//! Lines from a socket or a pipe with a bound on their length: a line longer than the limit
//! is an error as soon as its first `limit` bytes have arrived, so a peer that never sends a
//! newline costs at most `limit` bytes, not what it chooses to send.

use std::io::{ErrorKind, Read};

/// What reading the next line gave.
#[derive(Debug)]
pub enum Next<'a> {
    /// A whole line, without its line ending (a last line without one, at the end).
    Line(&'a str),
    /// Nothing more for now (the read timed out): the line so far is kept.
    Pending,
    /// The source ended.
    End,
    /// The line reached the limit without a newline: the stream cannot be followed any more.
    TooLong,
    /// The source failed.
    Failed(std::io::Error),
}

/// A line reader holding at most `limit` bytes of a line.
pub struct BoundedLines<R> {
    inner: R,
    limit: usize,
    /// Bytes read but not yet given out: `chunk[at..filled]`.
    chunk: Box<[u8]>,
    at: usize,
    filled: usize,
    line: Vec<u8>,
    text: String,
    /// Whether the last call gave a whole line (the next starts a new one).
    done: bool,
    ended: bool,
}

impl<R: Read> BoundedLines<R> {
    /// Lines of `inner`, each at most `limit` bytes (its ending not counted).
    pub fn new(inner: R, limit: usize) -> Self {
        BoundedLines {
            inner,
            limit: limit.max(1),
            chunk: vec![0; 8192].into_boxed_slice(),
            at: 0,
            filled: 0,
            line: Vec::new(),
            text: String::new(),
            done: false,
            ended: false,
        }
    }

    /// Bytes of the current line held so far.
    pub fn pending_bytes(&self) -> usize {
        self.line.len()
    }

    /// The next line, or why there is none now.
    pub fn next_line(&mut self) -> Next<'_> {
        if self.done {
            self.line.clear();
            self.done = false;
        }
        loop {
            if self.at == self.filled {
                if self.ended {
                    return Next::End;
                }
                match self.inner.read(&mut self.chunk) {
                    Ok(0) => {
                        self.ended = true;
                        if self.line.is_empty() {
                            return Next::End;
                        }
                        return self.give();
                    }
                    Ok(n) => {
                        self.at = 0;
                        self.filled = n;
                    }
                    Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                    Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => return Next::Pending,
                    Err(e) => return Next::Failed(e),
                }
            }
            let rest = &self.chunk[self.at..self.filled];
            let (piece, newline) = match rest.iter().position(|&b| b == b'\n') {
                Some(k) => (&rest[..k], true),
                None => (rest, false),
            };
            if self.line.len() + piece.len() > self.limit {
                return Next::TooLong;
            }
            self.line.extend_from_slice(piece);
            self.at += piece.len() + usize::from(newline);
            if newline {
                return self.give();
            }
        }
    }

    fn give(&mut self) -> Next<'_> {
        self.done = true;
        if self.line.last() == Some(&b'\r') {
            self.line.pop();
        }
        self.text.clear();
        self.text.push_str(&String::from_utf8_lossy(&self.line));
        Next::Line(&self.text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(input: &[u8], limit: usize) -> (Vec<String>, bool) {
        let mut r = BoundedLines::new(input, limit);
        let mut out = Vec::new();
        loop {
            match r.next_line() {
                Next::Line(l) => out.push(l.to_string()),
                Next::End => return (out, false),
                Next::TooLong => return (out, true),
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn lines_split_across_reads_come_whole_and_a_long_one_is_refused_at_the_limit() {
        let (lines, long) = all(b"a,b\r\n\n1,2\nlast", 8);
        assert_eq!(lines, ["a,b", "", "1,2", "last"]);
        assert!(!long);
        // a line of exactly the limit passes, one byte more does not
        let (lines, long) = all(b"12345678\n123456789\nnext\n", 8);
        assert_eq!(lines, ["12345678"]);
        assert!(long);
        // a line longer than one read (8 KiB) is put together
        let big = format!("{}\n", "x".repeat(20_000));
        let (lines, _) = all(big.as_bytes(), 1 << 16);
        assert_eq!(lines[0].len(), 20_000);
    }

    /// A source that gives a few bytes, then times out, then the rest.
    struct Slow(Vec<&'static [u8]>);
    impl Read for Slow {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            match self.0.first() {
                None => Ok(0),
                Some([]) => {
                    self.0.remove(0);
                    Err(ErrorKind::WouldBlock.into())
                }
                Some(b) => {
                    let n = b.len().min(buf.len());
                    buf[..n].copy_from_slice(&b[..n]);
                    self.0.remove(0);
                    Ok(n)
                }
            }
        }
    }

    #[test]
    fn a_timeout_mid_line_keeps_the_part_read() {
        let mut r = BoundedLines::new(Slow(vec![b"12", b"", b"3\n4"]), 100);
        assert!(matches!(r.next_line(), Next::Pending));
        assert_eq!(r.pending_bytes(), 2);
        assert!(matches!(r.next_line(), Next::Line("123")));
        assert!(matches!(r.next_line(), Next::Line("4")));
        assert!(matches!(r.next_line(), Next::End));
    }
}
