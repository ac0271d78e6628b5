//! What the adapter checks in a firmware file before simavr sees it: that it is a complete
//! 32-bit little-endian ELF for the AVR, built for the MCU's architecture. simavr's own reader
//! loads any ELF's sections (an x86 program's `.text` included) and does not compare the
//! architecture, so without these checks a wrong file would run as garbage instead of failing
//! with a reason.

/// `e_machine` of an AVR ELF (`EM_AVR`).
pub const EM_AVR: u16 = 83;
/// Mask of the architecture in an AVR ELF's `e_flags` (`EF_AVR_MACH`).
pub const EF_AVR_MACH: u32 = 0x7f;

/// Why a file cannot be AVR firmware for the MCU.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ElfError {
    /// Not an ELF file at all.
    #[error("not an ELF file (no \\x7fELF magic)")]
    NotElf,
    /// Shorter than its own headers say.
    #[error("truncated: {len} bytes, but its {what} reach byte {needed}")]
    Truncated {
        /// What did not fit.
        what: &'static str,
        /// The file's length.
        len: usize,
        /// Where they end.
        needed: u64,
    },
    /// An ELF, but not for the AVR.
    #[error("an ELF for machine {machine} ({name}), not for the AVR (EM_AVR = 83)")]
    NotAvr {
        /// `e_machine`.
        machine: u16,
        /// Its usual name.
        name: &'static str,
    },
    /// An AVR ELF for another architecture than the MCU's.
    #[error(
        "built for avr{found} (e_flags 0x{flags:x}), but the {mcu} is avr{expected}: \
         rebuild with avr-gcc -mmcu={mcu}"
    )]
    WrongArch {
        /// Architecture in the file.
        found: u32,
        /// The MCU's.
        expected: u32,
        /// The raw flags.
        flags: u32,
        /// The MCU.
        mcu: &'static str,
    },
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn machine_name(m: u16) -> &'static str {
    match m {
        3 => "x86",
        40 => "ARM",
        62 => "x86-64",
        183 => "AArch64",
        243 => "RISC-V",
        _ => "unknown",
    }
}

/// Checks `bytes` is a whole AVR ELF built for architecture `arch` (`avr5` → 5, …) of `mcu`.
pub fn check(bytes: &[u8], mcu: &'static str, arch: u32) -> Result<(), ElfError> {
    const EHDR: usize = 52;
    if bytes.len() < 4 || &bytes[..4] != b"\x7fELF" {
        return Err(ElfError::NotElf);
    }
    if bytes.len() < 20 {
        return Err(ElfError::Truncated {
            what: "ELF header",
            len: bytes.len(),
            needed: EHDR as u64,
        });
    }
    let machine = u16_at(bytes, 18);
    // EI_CLASS 1 (32-bit) and EI_DATA 1 (little-endian) are what avr-gcc writes; a 64-bit or
    // big-endian file is some other machine's, which e_machine then names.
    if bytes[4] != 1 || bytes[5] != 1 || machine != EM_AVR {
        let machine = if bytes[5] == 2 {
            u16::from_be_bytes([bytes[18], bytes[19]])
        } else {
            machine
        };
        return Err(ElfError::NotAvr {
            machine,
            name: machine_name(machine),
        });
    }
    if bytes.len() < EHDR {
        return Err(ElfError::Truncated {
            what: "ELF header",
            len: bytes.len(),
            needed: EHDR as u64,
        });
    }
    let flags = u32_at(bytes, 36);
    let found = flags & EF_AVR_MACH;
    if found != arch {
        return Err(ElfError::WrongArch {
            found,
            expected: arch,
            flags,
            mcu,
        });
    }
    let tables = [
        (
            "program headers",
            u32_at(bytes, 28),
            u16_at(bytes, 42),
            u16_at(bytes, 44),
        ),
        (
            "section headers",
            u32_at(bytes, 32),
            u16_at(bytes, 46),
            u16_at(bytes, 48),
        ),
    ];
    for (what, off, entsize, num) in tables {
        let end = u64::from(off) + u64::from(entsize) * u64::from(num);
        if end > bytes.len() as u64 {
            return Err(ElfError::Truncated {
                what,
                len: bytes.len(),
                needed: end,
            });
        }
    }
    // Every program segment's bytes must be in the file too: a cut in the code itself.
    let (phoff, phentsize, phnum) = (u32_at(bytes, 28), u16_at(bytes, 42), u16_at(bytes, 44));
    for i in 0..usize::from(phnum) {
        let at = phoff as usize + i * usize::from(phentsize);
        if phentsize < 32 {
            break;
        }
        let (off, filesz) = (u32_at(bytes, at + 4), u32_at(bytes, at + 16));
        let end = u64::from(off) + u64::from(filesz);
        if end > bytes.len() as u64 {
            return Err(ElfError::Truncated {
                what: "program segments",
                len: bytes.len(),
                needed: end,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal AVR ELF header (no program or section headers) with `flags`.
    fn header(flags: u32) -> Vec<u8> {
        let mut b = vec![0u8; 52];
        b[..4].copy_from_slice(b"\x7fELF");
        b[4] = 1;
        b[5] = 1;
        b[18..20].copy_from_slice(&EM_AVR.to_le_bytes());
        b[36..40].copy_from_slice(&flags.to_le_bytes());
        b
    }

    #[test]
    fn the_architecture_must_match() {
        assert_eq!(check(&header(6), "atmega2560", 6), Ok(()));
        let e = check(&header(5), "atmega2560", 6).expect_err("avr5 on a 2560");
        assert!(e.to_string().contains("-mmcu=atmega2560"), "{e}");
    }

    #[test]
    fn other_files_are_named() {
        assert_eq!(check(b"hello", "atmega2560", 6), Err(ElfError::NotElf));
        let mut x86 = header(0);
        x86[4] = 2;
        x86[18..20].copy_from_slice(&62u16.to_le_bytes());
        let e = check(&x86, "atmega2560", 6).expect_err("x86-64");
        assert!(e.to_string().contains("x86-64"), "{e}");
        let e = check(&header(6)[..30], "atmega2560", 6).expect_err("short");
        assert!(matches!(e, ElfError::Truncated { .. }), "{e}");
        // Section headers said to lie past the end.
        let mut h = header(6);
        h[32..36].copy_from_slice(&1000u32.to_le_bytes());
        h[46..48].copy_from_slice(&40u16.to_le_bytes());
        h[48..50].copy_from_slice(&3u16.to_le_bytes());
        let e = check(&h, "atmega2560", 6).expect_err("cut");
        assert!(e.to_string().contains("section headers"), "{e}");
    }
}
