//! CDR (XCDR1, little-endian), as ROS 2 serialises messages: the encapsulation header
//! `00 01 00 00`, then each primitive aligned to its size, counted from the end of the header;
//! a string is its length including the terminating NUL (u32), its bytes and the NUL; a
//! sequence is its element count (u32) and its elements.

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
}
