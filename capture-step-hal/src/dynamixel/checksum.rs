//! Integrity checks of the two protocols: the CRC-16 of Protocol 2.0 and the one-byte
//! checksum of Protocol 1.0.

/// CRC-16 as Protocol 2.0 uses it: polynomial 0x8005, initial value 0, no reflection,
/// no final xor (CRC-16/BUYPASS, also called CRC-16/UMTS).
const POLY: u16 = 0x8005;

/// The byte-wise lookup table of [`crc16_update`], computed at compile time.
const TABLE: [u16; 256] = {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ POLY
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// Continues a Protocol 2.0 CRC-16 over `data`, starting from `crc` (0 for a new packet).
pub fn crc16_update(mut crc: u16, data: &[u8]) -> u16 {
    for &byte in data {
        let index = ((crc >> 8) as u8 ^ byte) as usize;
        crc = (crc << 8) ^ TABLE[index];
    }
    crc
}

/// The Protocol 2.0 CRC-16 of `data` (every byte from the first `FF` to the last
/// parameter, after stuffing).
pub fn crc16(data: &[u8]) -> u16 {
    crc16_update(0, data)
}

/// The Protocol 1.0 checksum of `data` (ID, LEN, INST/ERR and parameters):
/// `~(sum of the bytes) & 0xFF`.
pub fn checksum1(data: &[u8]) -> u8 {
    !data.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CRC-16/BUYPASS check value of "123456789" (dynamixel.md).
    #[test]
    fn crc16_check_value() {
        assert_eq!(crc16(b"123456789"), 0xFEE8);
    }

    /// The bitwise definition agrees with the table for every single byte and a
    /// split computation agrees with one pass.
    #[test]
    fn crc16_table_matches_bitwise_and_is_incremental() {
        fn bitwise(data: &[u8]) -> u16 {
            let mut crc = 0u16;
            for &b in data {
                crc ^= (b as u16) << 8;
                for _ in 0..8 {
                    crc = if crc & 0x8000 != 0 {
                        (crc << 1) ^ POLY
                    } else {
                        crc << 1
                    };
                }
            }
            crc
        }
        for b in 0..=255u8 {
            assert_eq!(crc16(&[b]), bitwise(&[b]));
        }
        let data = [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01];
        assert_eq!(crc16(&data), bitwise(&data));
        assert_eq!(crc16_update(crc16(&data[..3]), &data[3..]), crc16(&data));
    }

    /// The CRCs of the ping vectors of dynamixel.md.
    #[test]
    fn crc16_of_ping_vectors() {
        assert_eq!(
            crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]),
            0x4E19
        );
        assert_eq!(
            crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x03, 0x00, 0x01]),
            0x4231
        );
    }

    /// The Protocol 1.0 ping and read vectors of dynamixel.md.
    #[test]
    fn checksum1_vectors() {
        assert_eq!(checksum1(&[0x01, 0x02, 0x01]), 0xFB);
        assert_eq!(checksum1(&[0x01, 0x02, 0x00]), 0xFC);
        assert_eq!(checksum1(&[0x01, 0x04, 0x02, 0x2B, 0x01]), 0xCC);
        assert_eq!(checksum1(&[0x01, 0x03, 0x00, 0x20]), 0xDB);
    }
}
