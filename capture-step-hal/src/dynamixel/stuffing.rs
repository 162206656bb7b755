//! Protocol 2.0 byte stuffing.
//!
//! From the instruction byte to the last parameter, every `FF FF FD` gets an extra `FD`
//! (`FF FF FD FD`) so that the header `FF FF FD 00` can never appear inside a packet. The
//! length field counts the stuffed bytes and the CRC is taken over them; a receiver
//! checks the CRC first and then removes the extra bytes.

/// Tracks the last bytes of a stream to tell where an extra `FD` goes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stuffer {
    /// How many `FF` ended the stream so far (0, 1 or 2).
    run: u8,
}

impl Stuffer {
    /// A stuffer at the start of a region (the instruction byte).
    pub const fn new() -> Self {
        Self { run: 0 }
    }

    /// Feeds one byte of the unstuffed stream; `true` when an extra `FD` must follow it.
    pub fn push(&mut self, byte: u8) -> bool {
        match (self.run, byte) {
            (2, 0xFD) => {
                self.run = 0;
                true
            }
            (2, 0xFF) => false,
            (_, 0xFF) => {
                self.run += 1;
                false
            }
            _ => {
                self.run = 0;
                false
            }
        }
    }
}

/// The number of bytes `data` takes once stuffed.
pub fn stuffed_len(data: &[u8]) -> usize {
    let mut stuffer = Stuffer::new();
    data.iter()
        .map(|&b| if stuffer.push(b) { 2 } else { 1 })
        .sum()
}

/// Stuffs `src` into `dst`; the stuffed length, or `None` when `dst` is too short.
pub fn stuff(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut stuffer = Stuffer::new();
    let mut n = 0;
    for &b in src {
        *dst.get_mut(n)? = b;
        n += 1;
        if stuffer.push(b) {
            *dst.get_mut(n)? = 0xFD;
            n += 1;
        }
    }
    Some(n)
}

/// Removes the stuffing from `buf` in place; the length of the unstuffed bytes, which
/// are `buf[..len]`.
pub fn unstuff_in_place(buf: &mut [u8]) -> usize {
    let mut run = 0u8;
    let mut read = 0;
    let mut write = 0;
    while read < buf.len() {
        let b = buf[read];
        buf[write] = b;
        write += 1;
        read += 1;
        match (run, b) {
            (2, 0xFD) => {
                if buf.get(read) == Some(&0xFD) {
                    read += 1;
                }
                run = 0;
            }
            (2, 0xFF) => {}
            (_, 0xFF) => run += 1,
            _ => run = 0,
        }
    }
    write
}

/// Whether `stuffed` could have come out of [`stuff`]: every `FF FF FD` in it is followed
/// by the extra `FD`. A header inside a packet's body (a packet that began inside a
/// truncated one) fails this check.
pub fn is_validly_stuffed(stuffed: &[u8]) -> bool {
    let mut run = 0u8;
    let mut i = 0;
    while i < stuffed.len() {
        let b = stuffed[i];
        i += 1;
        match (run, b) {
            (2, 0xFD) => {
                if stuffed.get(i) != Some(&0xFD) {
                    return false;
                }
                i += 1;
                run = 0;
            }
            (2, 0xFF) => {}
            (_, 0xFF) => run += 1,
            _ => run = 0,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stuffed(src: &[u8]) -> ([u8; 64], usize) {
        let mut out = [0u8; 64];
        let n = stuff(src, &mut out).unwrap();
        assert_eq!(n, stuffed_len(src));
        (out, n)
    }

    #[test]
    fn header_pattern_gets_an_extra_fd() {
        let (out, n) = stuffed(&[0x03, 0xFF, 0xFF, 0xFD, 0x01]);
        assert_eq!(&out[..n], &[0x03, 0xFF, 0xFF, 0xFD, 0xFD, 0x01]);
    }

    #[test]
    fn repeated_and_overlapping_patterns() {
        let (out, n) = stuffed(&[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD]);
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD]);
        // Three FF then FD: the last two FF and the FD form the pattern.
        let (out, n) = stuffed(&[0xFF, 0xFF, 0xFF, 0xFD]);
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFF, 0xFD, 0xFD]);
        // An FD already following the pattern is stuffed again.
        let (out, n) = stuffed(&[0xFF, 0xFF, 0xFD, 0xFD]);
        assert_eq!(&out[..n], &[0xFF, 0xFF, 0xFD, 0xFD, 0xFD]);
    }

    #[test]
    fn near_misses_are_left_alone() {
        for src in [
            &[0xFF, 0xFD, 0xFD][..],
            &[0xFF, 0xFE, 0xFD],
            &[0xFF, 0xFF, 0xFC],
            &[0xFD, 0xFF, 0xFF],
        ] {
            let (out, n) = stuffed(src);
            assert_eq!(&out[..n], src);
        }
    }

    #[test]
    fn unstuff_reverses_stuff() {
        for src in [
            &[0x55, 0x00, 0xFF, 0xFF, 0xFD, 0x00][..],
            &[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD],
            &[0xFF, 0xFF, 0xFF, 0xFD, 0xFD],
            &[0xFF, 0xFF, 0xFD, 0xFD],
            &[],
        ] {
            let (mut out, n) = stuffed(src);
            let m = unstuff_in_place(&mut out[..n]);
            assert_eq!(&out[..m], src);
        }
    }

    #[test]
    fn stuffing_validity() {
        assert!(is_validly_stuffed(&[0x55, 0xFF, 0xFF, 0xFD, 0xFD, 0x01]));
        assert!(!is_validly_stuffed(&[0x55, 0xFF, 0xFF, 0xFD, 0x00, 0x01]));
        assert!(!is_validly_stuffed(&[0xFF, 0xFF, 0xFD]));
        assert!(is_validly_stuffed(&[0xFF, 0xFF, 0xFC, 0xFD]));
        let (out, n) = stuffed(&[0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD]);
        assert!(is_validly_stuffed(&out[..n]));
    }

    #[test]
    fn too_short_destination() {
        let mut out = [0u8; 3];
        assert_eq!(stuff(&[0xFF, 0xFF, 0xFD], &mut out), None);
        assert_eq!(stuff(&[0xFF, 0xFF], &mut out), Some(2));
    }
}
