//! `rpl-tools firmware-size`: flash and RAM use of a firmware ELF (32-bit little-endian, as thumbv7m
//! produces), from its section headers: flash holds every allocated section with contents (code, read-only
//! data, and the initial values of .data); RAM holds every allocated writable section (.data, .bss).

/// Bytes of flash and of static RAM.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Usage {
    pub flash: u64,
    pub ram: u64,
}

const SHT_PROGBITS: u32 = 1;
const SHF_WRITE: u32 = 0x1;
const SHF_ALLOC: u32 = 0x2;

/// Reads the usage, or says why the file is not a 32-bit little-endian ELF.
pub fn usage(elf: &[u8]) -> Result<Usage, String> {
    if elf.len() < 52 || &elf[..4] != b"\x7fELF" {
        return Err("not an ELF file".into());
    }
    if elf[4] != 1 || elf[5] != 1 {
        return Err("not a 32-bit little-endian ELF (thumbv7m firmware is)".into());
    }
    let u16_at = |o: usize| elf.get(o..o + 2).map(|b| u16::from_le_bytes([b[0], b[1]]) as usize);
    let u32_at = |o: usize| elf.get(o..o + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    let bad = || "truncated ELF header or section table".to_string();
    let shoff = u32_at(32).ok_or_else(bad)? as usize;
    let shentsize = u16_at(46).ok_or_else(bad)?;
    let shnum = u16_at(48).ok_or_else(bad)?;
    if shentsize < 40 {
        return Err("section header entries too small".into());
    }
    let mut u = Usage { flash: 0, ram: 0 };
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let (kind, flags, size) = (
            u32_at(h + 4).ok_or_else(bad)?,
            u32_at(h + 8).ok_or_else(bad)?,
            u32_at(h + 20).ok_or_else(bad)? as u64,
        );
        if flags & SHF_ALLOC == 0 {
            continue;
        }
        if kind == SHT_PROGBITS {
            u.flash += size;
        }
        if flags & SHF_WRITE != 0 {
            u.ram += size;
        }
    }
    Ok(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_what_is_not_a_32_bit_elf() {
        assert!(usage(b"").is_err());
        assert!(usage(&[0u8; 64]).is_err());
        let mut e = vec![0u8; 64];
        e[..4].copy_from_slice(b"\x7fELF");
        e[4] = 2;
        assert!(usage(&e).unwrap_err().contains("32-bit"));
        e[4] = 1;
        e[5] = 1;
        e[32] = 200; // section table beyond the file
        e[46] = 40;
        e[48] = 1;
        assert!(usage(&e).is_err());
    }
}
