//! Little-endian CDR, as ROS 2 writes its messages: each primitive aligned to its own size,
//! counted from the end of the 4-byte encapsulation header.
//!
//! The writer knows its absolute position in the message, so a message can be written in
//! pieces (a trajectory's points go to a spool file while the plan streams) and still come
//! out aligned exactly as if it had been written in one go.

/// The encapsulation header of a little-endian plain CDR payload.
pub const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes into a buffer that starts at a known position of the message.
#[derive(Debug)]
pub struct CdrWriter {
    /// The bytes not yet drained.
    pub buf: Vec<u8>,
    /// Position in the message (after the encapsulation) of `buf[header]`.
    start: u64,
    /// Bytes at the front of `buf` before the payload: the encapsulation of a whole message.
    header: u64,
}

impl CdrWriter {
    /// A writer whose first byte lands at `position` of the message.
    pub fn at(position: u64) -> CdrWriter {
        CdrWriter {
            buf: Vec::with_capacity(256),
            start: position,
            header: 0,
        }
    }

    /// A writer of a whole message: `buf` starts with the encapsulation.
    pub fn message() -> CdrWriter {
        let mut w = CdrWriter::at(0);
        w.restart_message();
        w
    }

    /// Empties a [`CdrWriter::message`] for the next message, keeping its buffer.
    pub fn restart_message(&mut self) {
        self.buf.clear();
        self.buf.extend_from_slice(&ENCAPSULATION);
        (self.start, self.header) = (0, ENCAPSULATION.len() as u64);
    }

    /// Position in the message of the next byte.
    pub fn position(&self) -> u64 {
        self.start + self.buf.len() as u64 - self.header
    }

    /// Hands the bytes written so far to `out`, keeping the position.
    pub fn drain(&mut self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        out.write_all(&self.buf)?;
        self.start = self.position();
        self.header = 0;
        self.buf.clear();
        Ok(())
    }

    fn align(&mut self, size: u64) {
        let pad = (size - self.position() % size) % size;
        self.buf.extend(std::iter::repeat_n(0, pad as usize));
    }

    /// A `uint32` (also a sequence's or a string's length).
    pub fn u32(&mut self, x: u32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, x: i32) {
        self.align(4);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, x: f64) {
        self.align(8);
        self.buf.extend_from_slice(&x.to_le_bytes());
    }

    /// A `bool`.
    pub fn bool(&mut self, x: bool) {
        self.buf.push(u8::from(x));
    }

    /// A `string`: its length counts the terminating NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// A `float64[]`.
    pub fn f64s(&mut self, xs: &[f64]) {
        self.u32(xs.len() as u32);
        for &x in xs {
            self.f64(x);
        }
    }

    /// A `string[]`.
    pub fn strings<S: AsRef<str>>(&mut self, xs: &[S]) {
        self.u32(xs.len() as u32);
        for s in xs {
            self.string(s.as_ref());
        }
    }
}

/// Decodes a payload (after its encapsulation header), every length checked against what is
/// left, so a broken file is an error and never a huge allocation.
#[derive(Debug)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Reads a whole message: its little-endian CDR encapsulation, then the payload.
    pub fn new(message: &'a [u8]) -> Result<CdrReader<'a>, String> {
        match message {
            [0x00, 0x01, _, _, rest @ ..] => Ok(CdrReader { data: rest, pos: 0 }),
            [a, b, _, _, ..] => Err(format!(
                "encapsulation {a:#04x} {b:#04x} is not little-endian plain CDR"
            )),
            _ => Err("the message is shorter than its encapsulation header".into()),
        }
    }

    fn take(&mut self, align: usize, n: usize) -> Result<&'a [u8], String> {
        let start = self.pos.next_multiple_of(align);
        let end = start
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| format!("the message ends at byte {} of {n} wanted", self.data.len()))?;
        self.pos = end;
        Ok(&self.data[start..end])
    }

    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4, 4)?.try_into().unwrap()))
    }

    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.take(4, 4)?.try_into().unwrap()))
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8, 8)?.try_into().unwrap()))
    }

    /// A `bool`.
    pub fn bool(&mut self) -> Result<bool, String> {
        match self.take(1, 1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("a bool is {b}")),
        }
    }

    /// A sequence's length, refused when even one-byte elements would not fit.
    pub fn len(&mut self) -> Result<usize, String> {
        let n = self.u32()? as usize;
        if n > self.data.len() - self.pos {
            return Err(format!(
                "a sequence of {n} elements is longer than the message"
            ));
        }
        Ok(n)
    }

    /// A `string`.
    pub fn string(&mut self) -> Result<String, String> {
        let n = self.len()?;
        let bytes = self.take(1, n)?;
        match bytes.split_last() {
            Some((0, text)) => String::from_utf8(text.to_vec()).map_err(|e| e.to_string()),
            _ => Err("a string is not NUL-terminated".into()),
        }
    }

    /// A `float64[]`.
    pub fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len()?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// A `string[]`.
    pub fn strings(&mut self) -> Result<Vec<String>, String> {
        let n = self.len()?;
        (0..n).map(|_| self.string()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_written_apart_are_the_bytes_written_in_one_go() {
        let write = |w: &mut CdrWriter| {
            w.string("abc");
            w.f64s(&[1.5, -2.0]);
            w.bool(true);
            w.f64(3.25);
        };
        let mut whole = CdrWriter::at(0);
        write(&mut whole);
        write(&mut whole);
        let mut pieces = Vec::new();
        let mut w = CdrWriter::at(0);
        write(&mut w);
        w.drain(&mut pieces).unwrap();
        write(&mut w);
        w.drain(&mut pieces).unwrap();
        assert_eq!(pieces, whole.buf);
        // "abc\0" after its length is 8 bytes; the sequence's length at 8, its floats at 16.
        assert_eq!(&whole.buf[0..8], &[4, 0, 0, 0, b'a', b'b', b'c', 0]);
        assert_eq!(&whole.buf[8..12], &[2, 0, 0, 0]);
        assert_eq!(&whole.buf[16..24], &1.5f64.to_le_bytes());
        let mut message = CdrWriter::message();
        write(&mut message);
        write(&mut message);
        assert_eq!(&message.buf[4..], &whole.buf[..]);
        let mut r = CdrReader::new(&message.buf).unwrap();
        for _ in 0..2 {
            assert_eq!(r.string().unwrap(), "abc");
            assert_eq!(r.f64s().unwrap(), vec![1.5, -2.0]);
            assert!(r.bool().unwrap());
            assert_eq!(r.f64().unwrap(), 3.25);
        }
        assert!(r.u32().is_err());
    }

    #[test]
    fn a_length_beyond_the_message_is_an_error() {
        let mut message = ENCAPSULATION.to_vec();
        message.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(CdrReader::new(&message).unwrap().f64s().is_err());
        assert!(CdrReader::new(&[0, 0, 0, 0, 1]).is_err());
    }
}
