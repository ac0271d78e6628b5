//! The socketcand raw-mode protocol, without any I/O: splitting a byte stream into `< … >`
//! elements, parsing the commands a client sends, and formatting what the server sends back.
//!
//! The protocol is the one the `socketcand` daemon (linux-can/socketcand, `state_raw.c`) speaks
//! and python-can 4.6's `socketcand` interface expects:
//!
//! ```text
//! server → client   < hi >                                   on connect, alone in its segment
//! client → server   < open vcan0 >          server → < ok >   (< error could not open bus >)
//! client → server   < rawmode >             server → < ok >
//! client → server   < send 123 4 de ad be ef >               id %03X / %08X, DLC and bytes hex
//! server → client   < frame 123 1.005000 DEADBEEF >          SEC.USEC, contiguous upper hex
//! ```
//!
//! Elements are delimited by `<` and `>` only; python-can sends no newline between them. The
//! daemon does not check ids; this module does: a standard id is at most 0x7FF, an extended one
//! (8 hex digits) at most 0x1FFF_FFFF, the DLC at most 8 and equal to the number of data bytes.
//!
//! ```
//! use hilbench_dut::external::socketcand::{parse_command, format_frame, Command, Stamp};
//! use hilbench_core::CanFrame;
//! let Ok(Command::Send(f)) = parse_command("< send 123 2 de ad >") else { panic!() };
//! assert_eq!(f, CanFrame::standard(0x123, &[0xde, 0xad]).unwrap());
//! let mut line = String::new();
//! format_frame(&f, Stamp { sec: 1, usec: 5000 }, &mut line);
//! assert_eq!(line, "< frame 123 1.005000 DEAD >");
//! ```

use hilbench_core::can::id_from_raw;
use hilbench_core::{CanFrame, ExtendedId, Frame, Id, SimTime, StandardId};
use std::fmt::Write as _;
use std::time::{SystemTime, UNIX_EPOCH};

/// The default TCP port of socketcand.
pub const DEFAULT_PORT: u16 = 29536;

/// The greeting the server sends on connect (no newline: python-can compares it exactly).
pub const HI: &str = "< hi >";
/// The positive answer to `< open … >` and `< rawmode >`.
pub const OK: &str = "< ok >";
/// The answer to `< echo >`.
pub const ECHO: &str = "< echo >";

/// A frame's timestamp as socketcand prints it: whole seconds and microseconds.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct Stamp {
    /// Whole seconds.
    pub sec: u64,
    /// Microseconds, 0..=999_999.
    pub usec: u32,
}

impl Stamp {
    /// Virtual time, truncated to the microsecond.
    pub fn from_sim(t: SimTime) -> Self {
        let ns = t.as_nanos();
        Stamp {
            sec: ns / 1_000_000_000,
            usec: ((ns % 1_000_000_000) / 1_000) as u32,
        }
    }

    /// The wall clock (Unix time); the epoch if the clock is before it.
    pub fn now() -> Self {
        let d = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        Stamp {
            sec: d.as_secs(),
            usec: d.subsec_micros(),
        }
    }

    /// As virtual time.
    pub fn to_sim(self) -> SimTime {
        SimTime::from_nanos(
            self.sec
                .saturating_mul(1_000_000_000)
                .saturating_add(u64::from(self.usec) * 1_000),
        )
    }
}

/// A command a client sends.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Command {
    /// `< open CHANNEL >`.
    Open(String),
    /// `< rawmode >`.
    RawMode,
    /// `< bcmmode >`, `< controlmode >`, `< isotpmode >`: modes of the daemon this server does
    /// not offer.
    OtherMode(String),
    /// `< echo >`.
    Echo,
    /// `< send ID DLC b0 … >`.
    Send(CanFrame),
    /// Any other verb (the daemon answers `< error unknown command >`).
    Unknown(String),
}

/// Why an element is not a valid command.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// The element does not start with `<` and end with `>`.
    #[error("not a `< … >` element")]
    NotElement,
    /// A command with the wrong number of words.
    #[error("`{verb}` takes {expected}")]
    Arity {
        /// The command.
        verb: &'static str,
        /// What it takes.
        expected: &'static str,
    },
    /// The id is not 1-8 hex digits.
    #[error("id `{0}` is not 1 to 8 hex digits")]
    BadId(String),
    /// The id does not fit its kind.
    #[error("id 0x{id:X} out of range: a {kind} id is at most 0x{max:X}")]
    IdOutOfRange {
        /// The id.
        id: u32,
        /// `standard` (up to 7 hex digits) or `extended` (8 hex digits).
        kind: &'static str,
        /// Its largest value.
        max: u32,
    },
    /// The DLC is not a number 0-8.
    #[error("DLC `{0}` is not 0..=8")]
    BadDlc(String),
    /// The DLC and the number of data bytes differ.
    #[error("DLC {dlc} but {bytes} data bytes")]
    ByteCount {
        /// The DLC given.
        dlc: usize,
        /// The bytes given.
        bytes: usize,
    },
    /// A data byte is not 1-2 hex digits.
    #[error("data byte `{0}` is not 1 or 2 hex digits")]
    BadByte(String),
    /// A frame line's timestamp is not `SEC.USEC`.
    #[error("timestamp `{0}` is not SEC.USEC")]
    BadStamp(String),
    /// A frame line's data is not an even number of hex digits, at most 16.
    #[error("data `{0}` is not 0 to 8 bytes of contiguous hex")]
    BadData(String),
}

/// The words between `<` and `>`.
fn words(element: &str) -> Result<std::str::SplitAsciiWhitespace<'_>, ParseError> {
    let inner = element
        .trim()
        .strip_prefix('<')
        .and_then(|s| s.strip_suffix('>'))
        .ok_or(ParseError::NotElement)?;
    Ok(inner.split_ascii_whitespace())
}

/// Parses a CAN id as the daemon does: 8 hex digits are an extended id, fewer a standard one.
/// Checked (the daemon does not check): standard ≤ 0x7FF, extended ≤ 0x1FFF_FFFF.
pub fn parse_id(token: &str) -> Result<Id, ParseError> {
    if token.is_empty() || token.len() > 8 || !token.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(ParseError::BadId(truncate(token, 16)));
    }
    let raw = u32::from_str_radix(token, 16).map_err(|_| ParseError::BadId(token.into()))?;
    let extended = token.len() == 8;
    id_from_raw(raw, extended).map_err(|_| {
        if extended {
            ParseError::IdOutOfRange {
                id: raw,
                kind: "extended",
                max: ExtendedId::MAX.as_raw(),
            }
        } else {
            ParseError::IdOutOfRange {
                id: raw,
                kind: "standard",
                max: u32::from(StandardId::MAX.as_raw()),
            }
        }
    })
}

/// Parses one element a client sent.
pub fn parse_command(element: &str) -> Result<Command, ParseError> {
    let mut w = words(element)?;
    let verb = w.next().unwrap_or("");
    match verb {
        "open" => match (w.next(), w.next()) {
            (Some(ch), None) => Ok(Command::Open(ch.into())),
            _ => Err(ParseError::Arity {
                verb: "open",
                expected: "one channel name",
            }),
        },
        "rawmode" | "echo" => {
            if w.next().is_some() {
                return Err(ParseError::Arity {
                    verb: if verb == "echo" { "echo" } else { "rawmode" },
                    expected: "no arguments",
                });
            }
            Ok(if verb == "echo" {
                Command::Echo
            } else {
                Command::RawMode
            })
        }
        "bcmmode" | "controlmode" | "isotpmode" => Ok(Command::OtherMode(verb.into())),
        "send" => {
            let (Some(id), Some(dlc)) = (w.next(), w.next()) else {
                return Err(ParseError::Arity {
                    verb: "send",
                    expected: "an id, a DLC and DLC data bytes",
                });
            };
            let id = parse_id(id)?;
            // The daemon reads the DLC as decimal, python-can writes it as hex: for 0..=8 they
            // agree.
            let dlc = match dlc.as_bytes() {
                [d @ b'0'..=b'8'] => usize::from(d - b'0'),
                _ => return Err(ParseError::BadDlc(truncate(dlc, 16))),
            };
            let mut data = [0u8; 8];
            let mut n = 0;
            for tok in w {
                if tok.is_empty() || tok.len() > 2 || !tok.bytes().all(|b| b.is_ascii_hexdigit()) {
                    return Err(ParseError::BadByte(truncate(tok, 16)));
                }
                if n < 8 {
                    data[n] =
                        u8::from_str_radix(tok, 16).map_err(|_| ParseError::BadByte(tok.into()))?;
                }
                n += 1;
            }
            if n != dlc {
                return Err(ParseError::ByteCount { dlc, bytes: n });
            }
            // n ≤ 8 here, so from_parts cannot fail.
            CanFrame::from_parts(id, data, dlc as u8)
                .map(Command::Send)
                .ok_or(ParseError::BadDlc(dlc.to_string()))
        }
        other => Ok(Command::Unknown(truncate(other, 32))),
    }
}

/// Appends `< frame ID SEC.USEC HEX >` to `out`: the id as `%03X` (standard) or `%08X`
/// (extended), the data as contiguous upper-case hex (empty data leaves two spaces).
pub fn format_frame(frame: &CanFrame, stamp: Stamp, out: &mut String) {
    // Writing into a String cannot fail.
    let _ = match frame.id() {
        Id::Standard(id) => write!(out, "< frame {:03X} ", id.as_raw()),
        Id::Extended(id) => write!(out, "< frame {:08X} ", id.as_raw()),
    };
    let _ = write!(out, "{}.{:06} ", stamp.sec, stamp.usec);
    for b in frame.bytes() {
        let _ = write!(out, "{b:02X}");
    }
    out.push_str(" >");
}

/// Appends `< send ID DLC b0 … >` as python-can writes it (unpadded lower-case hex bytes).
pub fn format_send(frame: &CanFrame, out: &mut String) {
    let _ = match frame.id() {
        Id::Standard(id) => write!(out, "< send {:03X} {:X} ", id.as_raw(), frame.dlc()),
        Id::Extended(id) => write!(out, "< send {:08X} {:X} ", id.as_raw(), frame.dlc()),
    };
    let bytes: Vec<String> = frame.bytes().iter().map(|b| format!("{b:x}")).collect();
    out.push_str(&bytes.join(" "));
    out.push_str(" >");
}

/// Parses `< frame ID SEC.USEC HEX >` as python-can does, with checks: the id is extended iff
/// its text is not 3 characters long.
pub fn parse_frame(element: &str) -> Result<(CanFrame, Stamp), ParseError> {
    let mut w = words(element)?;
    let (Some("frame"), Some(id), Some(ts)) = (w.next(), w.next(), w.next()) else {
        return Err(ParseError::Arity {
            verb: "frame",
            expected: "an id, a timestamp and data",
        });
    };
    let data = w.next().unwrap_or("");
    if w.next().is_some() {
        return Err(ParseError::BadData(truncate(element, 40)));
    }
    if id.is_empty() || id.len() > 8 || !id.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(ParseError::BadId(truncate(id, 16)));
    }
    let raw = u32::from_str_radix(id, 16).map_err(|_| ParseError::BadId(id.into()))?;
    let id = id_from_raw(raw, id.len() != 3).map_err(|_| ParseError::BadId(id.into()))?;
    let stamp = ts
        .split_once('.')
        .filter(|(s, u)| {
            !s.is_empty()
                && u.len() == 6
                && s.bytes().all(|b| b.is_ascii_digit())
                && u.bytes().all(|b| b.is_ascii_digit())
        })
        .and_then(|(s, u)| Some((s.parse().ok()?, u.parse().ok()?)))
        .map(|(sec, usec)| Stamp { sec, usec })
        .ok_or_else(|| ParseError::BadStamp(truncate(ts, 24)))?;
    let bytes = hex_bytes(data).ok_or_else(|| ParseError::BadData(truncate(data, 24)))?;
    let (buf, len) = bytes;
    let frame = CanFrame::from_parts(id, buf, len).ok_or(ParseError::BadData(data.into()))?;
    Ok((frame, stamp))
}

/// Contiguous hex, 0-8 bytes, into a buffer and a length.
pub fn hex_bytes(hex: &str) -> Option<([u8; 8], u8)> {
    let b = hex.as_bytes();
    if b.len() % 2 != 0 || b.len() > 16 || !b.iter().all(u8::is_ascii_hexdigit) {
        return None;
    }
    let mut buf = [0u8; 8];
    for (i, pair) in b.chunks(2).enumerate() {
        let s = std::str::from_utf8(pair).ok()?;
        buf[i] = u8::from_str_radix(s, 16).ok()?;
    }
    Some((buf, (b.len() / 2) as u8))
}

/// `< error TEXT >`, with `<` and `>` in `text` replaced so that the element stays one element.
pub fn error_element(text: &str) -> String {
    let clean: String = text
        .chars()
        .map(|c| match c {
            '<' | '>' => '\'',
            c if c.is_ascii_graphic() || c == ' ' => c,
            _ => '?',
        })
        .collect();
    format!("< error {clean} >")
}

/// At most `max` characters of `s` (ASCII-safe), with `…` when cut.
pub fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.into()
    } else {
        let mut t: String = s.chars().take(max).collect();
        t.push('…');
        t
    }
}

/// What the byte stream from a client holds, element by element.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Chunk {
    /// A complete `< … >` element (printable ASCII).
    Element(String),
    /// Something that is not a valid element, described for the error reply.
    Bad(String),
}

/// Splits a client's byte stream into `< … >` elements, however the bytes arrive. Elements are
/// bounded: one longer than `max_len` bytes is reported once and skipped up to its `>`.
/// Whitespace between elements is ignored; anything else there is reported (at the next `<`,
/// newline, or when it reaches `max_len`).
#[derive(Clone, Debug)]
pub struct Framer {
    max_len: usize,
    buf: Vec<u8>,
    in_element: bool,
    skipping: bool,
    garbage: Vec<u8>,
}

impl Framer {
    /// A framer for elements of at most `max_len` bytes (at least 16).
    pub fn new(max_len: usize) -> Self {
        let max_len = max_len.max(16);
        Framer {
            max_len,
            buf: Vec::with_capacity(64),
            in_element: false,
            skipping: false,
            garbage: Vec::new(),
        }
    }

    fn flush_garbage(&mut self, out: &mut Vec<Chunk>) {
        if !self.garbage.is_empty() {
            let text = String::from_utf8_lossy(&self.garbage).into_owned();
            out.push(Chunk::Bad(format!(
                "text outside an element: `{}`",
                truncate(text.trim(), 40)
            )));
            self.garbage.clear();
        }
    }

    /// Feeds `bytes`; complete elements and errors are appended to `out` in stream order.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Chunk>) {
        for &b in bytes {
            if !self.in_element {
                match b {
                    b'<' => {
                        self.flush_garbage(out);
                        self.in_element = true;
                        self.buf.clear();
                        self.buf.push(b);
                    }
                    b'\n' | b'\r' => self.flush_garbage(out),
                    b if b.is_ascii_whitespace() && self.garbage.is_empty() => {}
                    b => {
                        self.garbage.push(b);
                        if self.garbage.len() >= self.max_len {
                            self.flush_garbage(out);
                        }
                    }
                }
                continue;
            }
            if self.skipping {
                if b == b'>' {
                    self.in_element = false;
                    self.skipping = false;
                }
                continue;
            }
            match b {
                b'>' => {
                    self.buf.push(b);
                    self.in_element = false;
                    let ok = self
                        .buf
                        .iter()
                        .all(|&c| c == b' ' || c == b'\t' || c.is_ascii_graphic());
                    let text = String::from_utf8_lossy(&self.buf).into_owned();
                    out.push(if ok {
                        Chunk::Element(text)
                    } else {
                        Chunk::Bad(format!(
                            "element with non-printable bytes: `{}`",
                            truncate(&text, 40)
                        ))
                    });
                }
                b'<' => {
                    let text = String::from_utf8_lossy(&self.buf).into_owned();
                    out.push(Chunk::Bad(format!(
                        "element not closed before the next one opens: `{}`",
                        truncate(&text, 40)
                    )));
                    self.buf.clear();
                    self.buf.push(b);
                }
                b => {
                    self.buf.push(b);
                    if self.buf.len() > self.max_len {
                        let text = String::from_utf8_lossy(&self.buf).into_owned();
                        out.push(Chunk::Bad(format!(
                            "element longer than {} bytes: `{}`",
                            self.max_len,
                            truncate(&text, 40)
                        )));
                        self.buf.clear();
                        self.skipping = true;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn std_frame(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::standard(id, data).expect("frame")
    }

    fn ext_frame(id: u32, data: &[u8]) -> CanFrame {
        CanFrame::new(ExtendedId::new(id).expect("id"), data).expect("frame")
    }

    /// The examples of the notes, byte for byte.
    #[test]
    fn python_can_send_lines_parse() {
        assert_eq!(
            parse_command("< send 123 4 de ad be ef >"),
            Ok(Command::Send(std_frame(0x123, &[0xde, 0xad, 0xbe, 0xef])))
        );
        assert_eq!(
            parse_command("< send 123 0  >"),
            Ok(Command::Send(std_frame(0x123, &[])))
        );
        assert_eq!(
            parse_command("< send 1FFFFFFF 8 1 2 3 4 5 6 7 ff >"),
            Ok(Command::Send(ext_frame(
                0x1FFF_FFFF,
                &[1, 2, 3, 4, 5, 6, 7, 0xff]
            )))
        );
        // An 8-digit id is extended even when small.
        assert_eq!(
            parse_command("< send 00000123 1 0 >"),
            Ok(Command::Send(ext_frame(0x123, &[0])))
        );
        assert_eq!(
            parse_command("< open vcan0 >"),
            Ok(Command::Open("vcan0".into()))
        );
        assert_eq!(parse_command("< rawmode >"), Ok(Command::RawMode));
        assert_eq!(parse_command("< echo >"), Ok(Command::Echo));
        assert_eq!(
            parse_command("< bcmmode >"),
            Ok(Command::OtherMode("bcmmode".into()))
        );
        assert_eq!(
            parse_command("< statistics 100 >"),
            Ok(Command::Unknown("statistics".into()))
        );
    }

    #[test]
    fn frame_lines_are_formatted_as_the_daemon_does() {
        let mut s = String::new();
        format_frame(
            &std_frame(0x123, &[0xde, 0xad, 0xbe, 0xef]),
            Stamp {
                sec: 1_436_509_052,
                usec: 249_713,
            },
            &mut s,
        );
        assert_eq!(s, "< frame 123 1436509052.249713 DEADBEEF >");
        s.clear();
        format_frame(&std_frame(0x123, &[]), Stamp { sec: 1, usec: 0 }, &mut s);
        assert_eq!(s, "< frame 123 1.000000  >");
        s.clear();
        format_frame(
            &ext_frame(0xABC, &[0x0f]),
            Stamp { sec: 0, usec: 7 },
            &mut s,
        );
        assert_eq!(s, "< frame 00000ABC 0.000007 0F >");
        s.clear();
        format_frame(&std_frame(0x7, &[1]), Stamp { sec: 0, usec: 0 }, &mut s);
        assert_eq!(s, "< frame 007 0.000000 01 >");
    }

    #[test]
    fn send_lines_are_formatted_as_python_can_does() {
        let mut s = String::new();
        format_send(&std_frame(0x123, &[0xde, 0xad, 0xbe, 0xef]), &mut s);
        assert_eq!(s, "< send 123 4 de ad be ef >");
        s.clear();
        format_send(&std_frame(0x123, &[]), &mut s);
        assert_eq!(s, "< send 123 0  >");
        s.clear();
        format_send(&ext_frame(0x1ABC_DEF0, &[0x0a, 0]), &mut s);
        assert_eq!(s, "< send 1ABCDEF0 2 a 0 >");
    }

    #[test]
    fn ids_are_checked() {
        assert_eq!(
            parse_command("< send 800 0  >"),
            Err(ParseError::IdOutOfRange {
                id: 0x800,
                kind: "standard",
                max: 0x7FF
            })
        );
        assert_eq!(
            parse_command("< send 20000000 0  >"),
            Err(ParseError::IdOutOfRange {
                id: 0x2000_0000,
                kind: "extended",
                max: 0x1FFF_FFFF
            })
        );
        assert!(matches!(
            parse_command("< send 1FFFFFFFF 0  >"),
            Err(ParseError::BadId(_))
        ));
        assert!(matches!(
            parse_command("< send 12g 0  >"),
            Err(ParseError::BadId(_))
        ));
        // 0x7FF is the largest standard id, 4-7 digits are still standard.
        assert!(parse_command("< send 7FF 0  >").is_ok());
        assert!(parse_command("< send 07FF 0  >").is_ok());
    }

    #[test]
    fn dlc_and_bytes_are_checked() {
        assert_eq!(
            parse_command("< send 123 9 1 2 3 4 5 6 7 8 9 >"),
            Err(ParseError::BadDlc("9".into()))
        );
        assert_eq!(
            parse_command("< send 123 2 1 >"),
            Err(ParseError::ByteCount { dlc: 2, bytes: 1 })
        );
        assert_eq!(
            parse_command("< send 123 1 1 2 >"),
            Err(ParseError::ByteCount { dlc: 1, bytes: 2 })
        );
        assert_eq!(
            parse_command("< send 123 1 100 >"),
            Err(ParseError::BadByte("100".into()))
        );
        assert_eq!(
            parse_command("< send 123 1 zz >"),
            Err(ParseError::BadByte("zz".into()))
        );
        assert!(matches!(
            parse_command("< send 123 >"),
            Err(ParseError::Arity { verb: "send", .. })
        ));
        assert_eq!(parse_command("send 123 0"), Err(ParseError::NotElement));
    }

    #[test]
    fn error_elements_stay_one_element() {
        assert_eq!(error_element("bad <x>"), "< error bad 'x' >");
        assert_eq!(error_element("tab\there"), "< error tab?here >");
    }

    #[test]
    fn stamps_truncate_to_microseconds() {
        let s = Stamp::from_sim(SimTime::from_nanos(1_005_000_999));
        assert_eq!(s, Stamp { sec: 1, usec: 5000 });
        assert_eq!(s.to_sim(), SimTime::from_micros(1_005_000));
    }

    fn frame_all(max: usize, bytes: &[u8]) -> Vec<Chunk> {
        let mut f = Framer::new(max);
        let mut out = Vec::new();
        f.push(bytes, &mut out);
        out
    }

    #[test]
    fn framer_splits_elements_without_newlines() {
        let out = frame_all(256, b"< open vcan0 >< rawmode >\n< send 123 0  >");
        assert_eq!(
            out,
            vec![
                Chunk::Element("< open vcan0 >".into()),
                Chunk::Element("< rawmode >".into()),
                Chunk::Element("< send 123 0  >".into()),
            ]
        );
    }

    #[test]
    fn framer_reports_garbage_long_and_unclosed_elements() {
        let out = frame_all(16, b"hello\n< a <b> < 0123456789abcdefXYZ > < ok >");
        assert_eq!(out.len(), 5, "{out:?}");
        assert!(
            matches!(&out[0], Chunk::Bad(m) if m.contains("hello")),
            "{out:?}"
        );
        assert!(matches!(&out[1], Chunk::Bad(m) if m.contains("not closed")));
        assert_eq!(out[2], Chunk::Element("<b>".into()));
        assert!(matches!(&out[3], Chunk::Bad(m) if m.contains("longer than 16")));
        assert_eq!(out[4], Chunk::Element("< ok >".into()));
        let out = frame_all(256, b"<\x01\xff>");
        assert!(matches!(&out[0], Chunk::Bad(m) if m.contains("non-printable")));
    }

    proptest! {
        /// Every valid frame survives format → parse, both directions.
        #[test]
        fn frame_and_send_round_trip(
            raw in 0u32..=0x1FFF_FFFF,
            extended in any::<bool>(),
            data in proptest::collection::vec(any::<u8>(), 0..=8),
            sec in 0u64..=4_000_000_000,
            usec in 0u32..1_000_000,
        ) {
            let frame = if extended {
                ext_frame(raw, &data)
            } else {
                std_frame((raw & 0x7FF) as u16, &data)
            };
            let mut s = String::new();
            format_frame(&frame, Stamp { sec, usec }, &mut s);
            prop_assert_eq!(parse_frame(&s), Ok((frame, Stamp { sec, usec })));
            s.clear();
            format_send(&frame, &mut s);
            prop_assert_eq!(parse_command(&s), Ok(Command::Send(frame)));
        }

        /// However the stream is cut into reads, the framer gives the same elements.
        #[test]
        fn framer_is_independent_of_chunking(
            elements in proptest::collection::vec("[a-z0-9 ]{0,20}", 0..8),
            cuts in proptest::collection::vec(0usize..200, 0..10),
        ) {
            let stream: String = elements.iter().map(|e| format!("<{e}>")).collect();
            let whole = frame_all(64, stream.as_bytes());
            let mut cuts = cuts;
            cuts.retain(|c| *c <= stream.len());
            cuts.sort_unstable();
            let mut f = Framer::new(64);
            let mut parts = Vec::new();
            let mut last = 0;
            for c in cuts.into_iter().chain([stream.len()]) {
                f.push(&stream.as_bytes()[last..c], &mut parts);
                last = c;
            }
            prop_assert_eq!(&whole, &parts);
            prop_assert_eq!(whole.len(), elements.len());
        }

        /// Arbitrary bytes never panic, and nothing emitted is longer than the bound allows.
        #[test]
        fn framer_and_parser_survive_any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let out = frame_all(64, &bytes);
            for c in out {
                match c {
                    Chunk::Element(e) => {
                        prop_assert!(e.len() <= 65);
                        let _ = parse_command(&e);
                        let _ = parse_frame(&e);
                    }
                    Chunk::Bad(m) => prop_assert!(m.len() < 200),
                }
            }
        }
    }
}
