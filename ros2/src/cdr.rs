//! CDR (XCDR1, little-endian), as ROS 2 serialises messages: the encapsulation header
//! `00 01 00 00`, then each primitive aligned to its size, counted from the end of the header;
//! a string is its length including the terminating NUL (u32), its bytes and the NUL; a
//! sequence is its element count (u32) and its elements. [`Writer`] writes it, [`Reader`] reads it
//! back (a subscriber's payloads: `/joint_states`).

pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

impl Writer {
    pub fn new() -> Self {
        Self { buf: HEADER.to_vec() }
    }

    fn align(&mut self, n: usize) {
        let at = self.buf.len() - HEADER.len();
        self.buf.resize(self.buf.len() + (n - at % n) % n, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend(v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend(v.to_le_bytes());
    }
    /// A sequence's (or string's) length; longer than `u32::MAX` is not a ROS message.
    fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    pub fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend(s.as_bytes());
        self.buf.push(0);
    }
    pub fn strings(&mut self, v: &[String]) {
        self.len(v.len());
        for s in v {
            self.string(s);
        }
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        for x in v {
            self.f64(*x);
        }
    }
    pub fn seq<T>(&mut self, v: &[T], mut each: impl FnMut(&mut Self, &T)) {
        self.len(v.len());
        for x in v {
            each(self, x);
        }
    }

    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Why a payload is not the CDR message it should be (each names where it went wrong).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BadCdr {
    #[error("encapsulation {0:02x?}: only CDR little-endian (00 01) is read")]
    Encapsulation([u8; 2]),
    #[error("{what}: the payload ends at byte {len}, {need} more bytes were needed")]
    Short { what: &'static str, len: usize, need: usize },
    #[error("{what}: a sequence of {n} elements is longer than the {left} bytes left")]
    Length { what: &'static str, n: u32, left: usize },
    #[error("{what}: a string without its terminating NUL, or not UTF-8")]
    Text { what: &'static str },
}

/// Reads what [`Writer`] writes, each read naming the field it reads (for the error).
pub struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader after the encapsulation header, refusing anything but CDR little-endian.
    pub fn new(buf: &'a [u8]) -> Result<Self, BadCdr> {
        if buf.len() < HEADER.len() {
            return Err(BadCdr::Short { what: "header", len: buf.len(), need: HEADER.len() - buf.len() });
        }
        if buf[..2] != HEADER[..2] {
            return Err(BadCdr::Encapsulation([buf[0], buf[1]]));
        }
        Ok(Self { buf, at: HEADER.len() })
    }

    fn take(&mut self, what: &'static str, align: usize, n: usize) -> Result<&'a [u8], BadCdr> {
        let pad = (align - (self.at - HEADER.len()) % align) % align;
        let end = self.at + pad + n;
        if end > self.buf.len() {
            return Err(BadCdr::Short { what, len: self.buf.len(), need: end - self.buf.len() });
        }
        let b = &self.buf[self.at + pad..end];
        self.at = end;
        Ok(b)
    }

    pub fn u32(&mut self, what: &'static str) -> Result<u32, BadCdr> {
        Ok(u32::from_le_bytes(self.take(what, 4, 4)?.try_into().expect("4 bytes")))
    }
    pub fn i32(&mut self, what: &'static str) -> Result<i32, BadCdr> {
        Ok(i32::from_le_bytes(self.take(what, 4, 4)?.try_into().expect("4 bytes")))
    }
    pub fn f64(&mut self, what: &'static str) -> Result<f64, BadCdr> {
        Ok(f64::from_le_bytes(self.take(what, 8, 8)?.try_into().expect("8 bytes")))
    }
    /// A sequence's length, checked against the bytes left (`min` bytes per element).
    fn len(&mut self, what: &'static str, min: usize) -> Result<usize, BadCdr> {
        let n = self.u32(what)?;
        let left = self.buf.len() - self.at;
        if (n as usize).saturating_mul(min) > left {
            return Err(BadCdr::Length { what, n, left });
        }
        Ok(n as usize)
    }
    pub fn string(&mut self, what: &'static str) -> Result<String, BadCdr> {
        let n = self.len(what, 1)?;
        let b = self.take(what, 1, n)?;
        match b.split_last() {
            Some((0, text)) => std::str::from_utf8(text).map(str::to_string).map_err(|_| BadCdr::Text { what }),
            _ => Err(BadCdr::Text { what }),
        }
    }
    pub fn strings(&mut self, what: &'static str) -> Result<Vec<String>, BadCdr> {
        let n = self.len(what, 5)?;
        (0..n).map(|_| self.string(what)).collect()
    }
    pub fn f64s(&mut self, what: &'static str) -> Result<Vec<f64>, BadCdr> {
        let n = self.len(what, 8)?;
        (0..n).map(|_| self.f64(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_counts_from_the_end_of_the_header() {
        let mut w = Writer::new();
        w.u8(1);
        w.f64(1.0);
        let b = w.finish();
        // header, the byte, 7 bytes of padding, the double
        assert_eq!(b.len(), 4 + 8 + 8);
        assert_eq!(&b[..5], &[0, 1, 0, 0, 1]);
        assert!(b[5..12].iter().all(|&x| x == 0));
        let mut w = Writer::new();
        w.string("ab");
        assert_eq!(w.finish(), vec![0, 1, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
    }

    #[test]
    fn the_reader_reads_what_the_writer_wrote_and_names_what_is_wrong() {
        let mut w = Writer::new();
        w.u8(1);
        w.f64(2.5);
        w.strings(&["ab".into(), "c".into()]);
        w.f64s(&[1.0, -1.0]);
        let b = w.finish();
        let mut r = Reader::new(&b).unwrap();
        r.take("byte", 1, 1).unwrap();
        assert_eq!(r.f64("x"), Ok(2.5));
        assert_eq!(r.strings("names"), Ok(vec!["ab".to_string(), "c".to_string()]));
        assert_eq!(r.f64s("data"), Ok(vec![1.0, -1.0]));
        assert_eq!(r.f64("more"), Err(BadCdr::Short { what: "more", len: b.len(), need: 8 }));
        assert!(matches!(Reader::new(&[0, 0, 0, 0]), Err(BadCdr::Encapsulation([0, 0]))));
        // a length that promises more than is there is refused before anything is allocated
        let huge = [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff];
        assert!(matches!(Reader::new(&huge).unwrap().f64s("data"), Err(BadCdr::Length { what: "data", .. })));
        let unterminated = [0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b'];
        assert_eq!(Reader::new(&unterminated).unwrap().string("s"), Err(BadCdr::Text { what: "s" }));
    }
}
